"""A received plan as the reference the controller follows at its servo step.

The plan's samples (every PLAN_SAMPLE_PERIOD, and the end) are interpolated onto the servo grid
once, when the plan arrives: actuator angles and rates by the quintic Hermite polynomial of
each interval (position, velocity and acceleration at both ends, as a ROS joint trajectory
controller does), torques linearly. Past its end the reference rests at the plan's last pose
with the torque that holds it there (``rest``: the plan's last sample is one-sided, with the
torque of the deceleration that ends there). ``t0`` is the
simulated time of the measured state the plan starts from: at time t the reference is the
plan's value at t - t0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "PLAN_ARRAYS",
    "POSITION_GAP",
    "SAMPLE_TOLERANCE",
    "VELOCITY_GAP",
    "Reference",
    "from_plan",
    "hold",
]

FloatArray = NDArray[np.float64]

POSITION_GAP = 1e-9  # [rad] largest |first sample - measured| of a continuous splice
VELOCITY_GAP = 1e-6  # [rad/s] the same for the rates
SAMPLE_TOLERANCE = 1e-6  # [-] a planned sample beyond limit * (1 + this) is a violation
PLAN_ARRAYS = ("position", "velocity", "acceleration", "torque")  # of a plan's actuators


@dataclass(frozen=True)
class Reference:
    """The reference on the servo grid from ``t0`` [s] on: theta, theta_dot, theta_ddot (M, 2)
    [rad, rad/s, rad/s^2] and the feedforward torque (M, 2) [N m] at t0 + k dt."""

    t0: float
    dt: float
    theta: FloatArray
    theta_dot: FloatArray
    theta_ddot: FloatArray
    torque: FloatArray

    def index(self, t: float) -> int:
        """The row of time ``t`` [s] (the last row past the end, the first before t0)."""
        k = round((t - self.t0) / self.dt)
        return min(max(k, 0), len(self.theta) - 1)


def hold(theta: FloatArray, torque: FloatArray, dt: float) -> Reference:
    """Rest at ``theta`` (2,) [rad] with ``torque`` (2,) [N m]: before the first plan."""
    return Reference(0.0, dt, theta[None, :], np.zeros((1, 2)), np.zeros((1, 2)), torque[None, :])


def _quintic(
    t: FloatArray, p: FloatArray, v: FloatArray, a: FloatArray, grid: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Position, velocity and acceleration on ``grid`` (M,) of the quintic Hermite interpolant
    of samples at ``t`` (N,) with positions, velocities, accelerations (N, 2)."""
    i = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 2)
    h = (t[i + 1] - t[i])[:, None]
    s = ((grid - t[i])[:, None]) / h
    p0, p1, v0, v1 = p[i], p[i + 1], v[i] * h, v[i + 1] * h
    a0, a1 = a[i] * h**2, a[i + 1] * h**2
    # coefficients of p(s) = c0 + c1 s + ... + c5 s^5 on [0, 1] matching both ends
    c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
    c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
    c5 = 6 * (p1 - p0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
    pos = p0 + s * (v0 + s * (a0 / 2 + s * (c3 + s * (c4 + s * c5))))
    vel = v0 + s * (a0 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))
    acc = a0 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))
    return pos, vel / h, acc / h**2


def from_plan(plan: dict[str, Any], t0: float, dt: float, rest: FloatArray) -> Reference:
    """The reference of a plan body (rad) starting at ``t0`` [s], on the servo grid ``dt`` [s];
    ``rest`` (2,) [N m] holds its last pose."""
    t = np.asarray(plan["time"], dtype=float)
    act = plan["actuators"]
    p, v, a, tau = (np.asarray(act[k], dtype=float) for k in PLAN_ARRAYS)
    grid = np.arange(int(np.floor(t[-1] / dt + 1e-9)) + 1) * dt
    if len(t) == 1:
        return Reference(t0, dt, p[:1], 0 * v[:1], 0 * a[:1], rest[None, :])
    theta, theta_dot, theta_ddot = _quintic(t, p, v, a, grid)
    torque = np.column_stack([np.interp(grid, t, tau[:, j]) for j in range(2)])
    # at rest at the plan's last pose from there on
    theta = np.vstack([theta, p[-1]])
    theta_dot = np.vstack([theta_dot, np.zeros(2)])
    theta_ddot = np.vstack([theta_ddot, np.zeros(2)])
    torque = np.vstack([torque, rest])
    return Reference(t0, dt, theta, theta_dot, theta_ddot, torque)
