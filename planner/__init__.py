"""spm-planner: optimal trajectory planning for the 2-DOF spherical parallel manipulator.

SI units throughout: angles [rad], rates [rad/s], [rad/s^2], torques [N m], time [s].
Arrays of poses have shape (N, 2): ``phi = (phi_y, phi_x)``, ``theta = (theta1, theta2)``.

``plan(PlanInput(waypoints, limits, ...))`` plans a ``Trajectory``; the model's functions
(kinematics, Jacobians, dynamics) work on many poses at once.
"""

from planner.duty import Duty
from planner.errors import (
    Infeasible,
    InvalidInput,
    PlannerError,
    SolverFailed,
    SolverTimeout,
    Unreachable,
)
from planner.model.drive import Drive
from planner.model.dynamics import (
    MODEL_NAMES,
    PathTorqueCoefficients,
    actuator_torque,
    dynamics_model,
    path_torque_coefficients,
)
from planner.model.kinematics import (
    KinematicState,
    actuator_path,
    condition_number,
    differential_kinematics,
    forward_kinematics,
    inverse_jacobian,
    inverse_kinematics,
    jacobian,
    reachable,
)
from planner.model.mechanism import DEFAULT_WORKING_MODE, Mechanism, WorkingMode
from planner.planning import plan
from planner.problem import PlanInput
from planner.trajectory import Limits, Trajectory

__all__ = [
    "DEFAULT_WORKING_MODE",
    "MODEL_NAMES",
    "Drive",
    "Duty",
    "Infeasible",
    "InvalidInput",
    "KinematicState",
    "Limits",
    "Mechanism",
    "PathTorqueCoefficients",
    "PlanInput",
    "PlannerError",
    "SolverFailed",
    "SolverTimeout",
    "Trajectory",
    "Unreachable",
    "WorkingMode",
    "actuator_path",
    "actuator_torque",
    "condition_number",
    "differential_kinematics",
    "dynamics_model",
    "forward_kinematics",
    "inverse_jacobian",
    "inverse_kinematics",
    "jacobian",
    "path_torque_coefficients",
    "plan",
    "reachable",
]
