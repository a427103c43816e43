"""Measured starts whose acceleration needs more torque than its limit, shared by the ruckig
start tests and the API's."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from planner import Trajectory
from planner.model.dynamics import actuator_torque
from planner.start import StartState, platform_start


def start_torque(trajectory: Trajectory, start: StartState) -> np.ndarray:
    """The actuator torques (2,) [N m] ``start`` needs on ``trajectory``'s mechanism and model
    (no drive)."""
    p = platform_start(start, trajectory.mech, trajectory.mode)
    rates = (p.phi[None], p.phi_dot[None], p.phi_ddot[None])
    tau = actuator_torque(*rates, trajectory.model, trajectory.mech, trajectory.mode)
    return np.asarray(tau[0], dtype=float)


def torque_over_start(
    trajectory: Trajectory, actuator: int, sign: float, over: float, limit: float
) -> tuple[float, StartState]:
    """The time [s] of ``trajectory``'s largest ``sign`` acceleration of ``actuator`` (0 or 1)
    and its state there with that actuator's acceleration scaled until its torque is ``over``
    times ``limit`` [N m] (the torque is affine in the acceleration)."""
    t = trajectory.dense_times(1e-3)
    sample = trajectory.at(t)
    k = int(np.argmax(sign * sample.theta_ddot[:, actuator]))
    state = StartState(
        tuple(sample.theta[k]), tuple(sample.theta_dot[k]), tuple(sample.theta_ddot[k])
    )
    a = np.array(state.acceleration)
    without = a.copy()
    without[actuator] = 0.0
    rest = start_torque(trajectory, replace(state, acceleration=(without[0], without[1])))
    slope = (start_torque(trajectory, state)[actuator] - rest[actuator]) / a[actuator]
    a[actuator] = (np.sign(a[actuator] * slope) * over * limit - rest[actuator]) / slope
    return float(t[k]), replace(state, acceleration=(float(a[0]), float(a[1])))
