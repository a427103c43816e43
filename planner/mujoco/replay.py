"""A motion replayed in MuJoCo: the three checks of planner.mujoco.simulation's model.

1. kinematics: MuJoCo assembles the loops with the actuators at our inverse-kinematics angles;
   the platform frame it reaches is compared with the requested orientation;
2. inverse dynamics: the actuator torques for which MuJoCo's forward dynamics (rigid limit)
   reproduces the planned actuator accelerations at the planned state, against the model's;
3. tracking: the motion executed by a PD controller on the actuator angles, with and without
   the model's torques as feedforward (same gains), and open loop (torques only).

A reference is a ``TrajectorySample`` on a uniform grid whose period is the simulation's time
step (``reference``, ``motion_reference``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.dynamics import actuator_torque
from planner.model.kinematics import actuator_rates, differential_kinematics
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.mujoco.simulation import Simulation, orientation_error
from planner.trajectory import Trajectory, TrajectorySample

__all__ = [
    "DEFAULT_GAINS",
    "InverseDynamicsCheck",
    "PdGains",
    "TrackingRun",
    "check_inverse_dynamics",
    "check_kinematics",
    "motion_reference",
    "reference",
    "track",
]

FloatArray = NDArray[np.float64]
MotionFunction = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]

GRID_SLACK = 1e-9  # [s] a grid time this close past the duration is the duration


@dataclass(frozen=True)
class PdGains:
    """``tau = tau_ff + kp (theta_ref - theta) + kd (theta_dot_ref - theta_dot)`` per actuator:
    kp [N m/rad], kd [N m s/rad]."""

    kp: tuple[float, float] = (100.0, 100.0)
    kd: tuple[float, float] = (10.0, 10.0)


DEFAULT_GAINS = PdGains()  # about 10 rad/s and damping ratio 0.5 on the Table 1 platform


def reference(trajectory: Trajectory, period: float) -> TrajectorySample:
    """``trajectory`` sampled every ``period`` [s] from 0 up to its duration (the last sample at
    or before it), its own model's torques."""
    count = int(np.floor(trajectory.duration / period + GRID_SLACK)) + 1
    return trajectory.at(np.arange(count) * period)


def motion_reference(
    motion: MotionFunction,
    duration: float,
    period: float,
    model: str = "rigid_body",
    mech: Mechanism = TABLE1,
    mode: WorkingMode = DEFAULT_WORKING_MODE,
) -> TrajectorySample:
    """An analytic motion ``phi, phi_dot, phi_ddot = motion(t)`` (paper_motions.eq29, eq30)
    sampled every ``period`` [s] on ``[0, duration]``, with the torques of ``model``."""
    t = np.arange(int(np.floor(duration / period + GRID_SLACK)) + 1, dtype=float) * period
    phi, phi_dot, phi_ddot = motion(t)
    state = differential_kinematics(phi, mech, mode, field="motion")
    theta_dot, theta_ddot = actuator_rates(state, phi_dot, phi_ddot)
    torque = actuator_torque(phi, phi_dot, phi_ddot, model, mech, mode)
    return TrajectorySample(t, phi, phi_dot, phi_ddot, state.theta, theta_dot, theta_ddot, torque)


def check_kinematics(sim: Simulation, ref: TrajectorySample) -> FloatArray:
    """|phi_MuJoCo - phi| [rad] per sample (N, 2): MuJoCo assembles at the reference's actuator
    angles, each assembly starting from the previous one (the first from the home pose)."""
    out = np.empty_like(ref.phi)
    guess = None
    for k in range(len(ref.time)):
        out[k] = np.abs(sim.assemble(ref.theta[k], guess) - ref.phi[k])
        guess = np.array(sim.data.qpos)
    return out


@dataclass(frozen=True)
class InverseDynamicsCheck:
    """MuJoCo's actuator torques (N, 2) [N m] for the reference's accelerations: ``rigid``, the
    rigid limit of its forward dynamics, and ``soft``, the soft engine as it steps."""

    rigid: FloatArray
    soft: FloatArray


def check_inverse_dynamics(sim: Simulation, ref: TrajectorySample) -> InverseDynamicsCheck:
    """The torques that make MuJoCo's forward dynamics reproduce ``ref.theta_ddot`` at each
    reference state (``Simulation.inverse_dynamics``)."""
    rigid, soft = np.empty_like(ref.theta), np.empty_like(ref.theta)
    guess = None
    for k in range(len(ref.time)):
        sim.set_state(ref.theta[k], ref.theta_dot[k], guess)
        guess = np.array(sim.data.qpos)
        rigid[k], soft[k] = sim.inverse_dynamics(ref.theta_ddot[k])
    return InverseDynamicsCheck(rigid, soft)


@dataclass(frozen=True)
class TrackingRun:
    """A simulated run, one row per reference sample: time (N,) [s]; orientation_error (N,)
    [rad], the angle between MuJoCo's platform frame and the reference's; theta, theta_dot,
    theta_ddot (N, 2) of the simulation [rad, rad/s, rad/s^2]; torque (N, 2) [N m] applied
    from that sample on (the last row repeats the one before)."""

    time: FloatArray
    orientation_error: FloatArray
    theta: FloatArray
    theta_dot: FloatArray
    theta_ddot: FloatArray
    torque: FloatArray


def track(
    sim: Simulation,
    ref: TrajectorySample,
    gains: PdGains = DEFAULT_GAINS,
    feedforward: bool = True,
    feedback: bool = True,
    moment: FloatArray | None = None,
) -> TrackingRun:
    """Run ``ref`` in MuJoCo from its first state: each step holds ``tau = tau_ff + PD`` with
    ``tau_ff`` the mean of the reference torques at the step's two ends (when ``feedforward``)
    and the PD terms (when ``feedback``). ``moment`` (3,) [N m], constant in base coordinates,
    acts on the platform throughout. ``ref``'s period must be the simulation's time step."""
    dt = sim.options.timestep
    steps = np.diff(ref.time)
    if steps.size and not np.allclose(steps, dt, rtol=1e-9, atol=1e-12):
        raise InvalidInput(
            f"the reference's period must be the simulation time step {dt} s, got steps from "
            f"{steps.min():.6g} to {steps.max():.6g} s",
            field="reference",
        )
    n = len(ref.time)
    kp, kd = np.asarray(gains.kp), np.asarray(gains.kd)
    theta, theta_dot, theta_ddot = (np.empty((n, 2)) for _ in range(3))
    torque, rot = np.zeros((n, 2)), np.empty((n, 3, 3))
    sim.set_state(ref.theta[0], ref.theta_dot[0])
    for k in range(n):
        theta[k], theta_dot[k] = sim.actuator_state
        sim.mujoco.mj_kinematics(sim.model, sim.data)
        rot[k] = sim.platform_rotation()
        if k == n - 1:
            torque[k] = torque[k - 1] if k else 0.0
            break
        tau = np.zeros(2)
        if feedforward:
            tau = tau + (ref.torque[k] + ref.torque[k + 1]) / 2
        if feedback:
            tau = tau + kp * (ref.theta[k] - theta[k]) + kd * (ref.theta_dot[k] - theta_dot[k])
        torque[k] = tau
        theta_ddot[k] = sim.engine_acceleration(tau, moment)[list(sim.dofs.actuators)]
        sim.step(tau, moment)
    theta_ddot[-1] = theta_ddot[-2] if n > 1 else 0.0
    return TrackingRun(
        ref.time, orientation_error(rot, ref.phi), theta, theta_dot, theta_ddot, torque
    )
