"""Motion along a path piece with constant path acceleration on each grid interval.

On interval i, ``s_i <= s <= s_{i+1}``, the path acceleration is ``u_i`` and the squared path
speed ``x = s_dot^2`` is linear in s: ``x_{i+1} = x_i + 2 u_i (s_{i+1} - s_i)``. This is exactly
what TOPP-RA and the convex formulation compute; it is evaluated exactly, never refitted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.errors import SolverFailed
from planner.path import PathPiece
from planner.unique import unique

__all__ = ["PathTiming"]

FloatArray = NDArray[np.float64]

KNOT_SNAP = 1e-12  # [s] per s of duration: a waypoint passed this close to a gridpoint is that one


@dataclass(frozen=True)
class PathTiming:
    """A ``Motion``: ``piece`` timed by squared path speeds ``x`` [rad^2/s^2] at ``grid`` [rad].

    grid: (N + 1,) increasing, from 0 to the piece's length; x: (N + 1,) >= 0, never 0 at
    both ends of an interval (SolverFailed: such a motion stops there for good).
    """

    piece: PathPiece
    grid: FloatArray
    x: FloatArray
    times: FloatArray = field(init=False)  # [s] at each gridpoint, (N + 1,)
    accelerations: FloatArray = field(init=False)  # u_i [rad/s^2] of each interval, (N,)

    def __post_init__(self) -> None:
        x = np.maximum(np.asarray(self.x, dtype=float), 0.0)
        object.__setattr__(self, "x", x)
        speed = np.sqrt(x)
        ds = np.diff(self.grid)
        stalled = speed[:-1] + speed[1:] <= 0.0
        if stalled.any():  # a solver's speeds at 0 to its tolerance: never a motion
            i = int(np.argmax(stalled))
            raise SolverFailed(
                f"the timing rests on path interval {i} ({self.grid[i]:.6g} to "
                f"{self.grid[i + 1]:.6g} rad): both its ends have path speed 0, so the motion "
                "never leaves it",
                field="method",
            )
        dt = 2.0 * ds / (speed[:-1] + speed[1:])
        object.__setattr__(self, "times", np.concatenate([[0.0], np.cumsum(dt)]))
        object.__setattr__(self, "accelerations", (x[1:] - x[:-1]) / (2.0 * ds))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def knots(self) -> FloatArray:
        """Gridpoint times, where the path acceleration jumps, and the times the path passes its
        waypoints, where the spline's third derivative jumps (a kink in the torque)."""
        passes = self.time_at(self.piece.knots)
        nearest = np.clip(np.searchsorted(self.times, passes), 1, len(self.times) - 1)
        nearest = np.where(
            np.abs(self.times[nearest - 1] - passes) < np.abs(self.times[nearest] - passes),
            nearest - 1,
            nearest,
        )
        same = np.abs(self.times[nearest] - passes) <= KNOT_SNAP * max(1.0, self.duration)
        return unique(np.concatenate([self.times, passes[~same]]))

    def path_state(self, t: FloatArray, left: bool = False) -> tuple[FloatArray, ...]:
        """s [rad], s_dot [rad/s], s_ddot [rad/s^2] at times t (N,) [s]."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        times, u = self.times, self.accelerations
        i = np.searchsorted(times, t, side="left" if left else "right") - 1
        i = np.clip(i, 0, len(u) - 1)
        tau = t - times[i]
        speed0 = np.sqrt(self.x[i])
        s = self.grid[i] + speed0 * tau + 0.5 * u[i] * tau**2
        s_dot = np.maximum(speed0 + u[i] * tau, 0.0)
        end = t >= self.duration  # exactly the final state, not its rounding
        s_dot = np.where(end, np.sqrt(self.x[-1]), s_dot)
        return np.where(end, self.grid[-1], np.minimum(s, self.grid[i + 1])), s_dot, u[i]

    def time_at(self, s: FloatArray) -> FloatArray:
        """Time [s] at which the motion passes path positions s (M,) [rad]."""
        s = np.clip(np.asarray(s, dtype=float), self.grid[0], self.grid[-1])
        i = np.clip(np.searchsorted(self.grid, s, side="right") - 1, 0, len(self.grid) - 2)
        ds = s - self.grid[i]
        speed0 = np.sqrt(self.x[i])
        # s - s_i = v0 tau + u tau^2 / 2, solved in the form that is stable for u -> 0
        root = np.sqrt(np.maximum(self.x[i] + 2.0 * self.accelerations[i] * ds, 0.0))
        with np.errstate(invalid="ignore", divide="ignore"):
            tau = np.where(ds > 0, 2.0 * ds / (speed0 + root), 0.0)
        return self.times[i] + tau

    def platform_state(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        s, s_dot, s_ddot = self.path_state(t, left)
        phi, dphi, ddphi = self.piece.evaluate(s)
        return phi, dphi * s_dot[:, None], dphi * s_ddot[:, None] + ddphi * (s_dot**2)[:, None]
