"""A trajectory played slower, and the plan option that uses it: ``end_on_grid``.

Uniform time scaling plays a motion k times slower (t -> k t, k >= 1): the path is the same, the
velocities are divided by k, the accelerations by k^2 and the jerks by k^3, so every kinematic
limit a plan keeps still holds. The torque is ``tau = tau_static + tau_dynamic``, the dynamic
part (inertia, Coriolis) scaled by 1 / k^2 and the static part (gravity, at the same pose)
unchanged: the slowed torque lies between the static torque and the original one, both within
the limits wherever the static torque is (planner.planners.path_problem's ``slowed_uniformly``
reasons the same way). A slowed trajectory is still verified densely like any plan.

``end_on_grid`` (``PlanInput.end_on_grid``) uses it to round a plan's duration up to a whole
number of sample periods, so that the last sample lies on a controller's grid: ``ending_on_grid``
wraps a method so that each of its trajectories comes back slowed (``stats["end_on_grid"]``: the
factor k) and checked. A slow-down changes a moving start's velocity and a moving end's speed,
so ``PlanInput`` refuses ``end_on_grid`` with either.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import SolverFailed
from planner.problem import PlanProblem
from planner.sampling import grid_time, periods_covering
from planner.trajectory import JerkMotion, Limits, Motion, Trajectory, Verification

__all__ = ["JerkTimeScaled", "TimeScaled", "ended_on_grid", "ending_on_grid", "slowed"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TimeScaled:
    """``motion`` played ``factor`` times slower, lasting ``duration`` [s] (``factor`` times the
    motion's, given as the exact value the caller wants to end on)."""

    motion: Motion
    factor: float  # [-] k >= 1: the state at time t is the motion's at t / k
    total: float  # [s] the slowed duration, k x motion.duration up to rounding

    @property
    def duration(self) -> float:
        return self.total

    def knots(self) -> FloatArray:
        return np.minimum(self.motion.knots() * self.factor, self.total)

    def _inner(self, t: FloatArray) -> FloatArray:
        inner: FloatArray = np.clip(np.asarray(t, dtype=float) / self.factor, 0.0, None)
        return np.minimum(inner, self.motion.duration)

    def platform_state(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        phi, phi_dot, phi_ddot = self.motion.platform_state(self._inner(t), left)
        k = self.factor
        return phi, phi_dot / k, phi_ddot / k**2


@dataclass(frozen=True)
class JerkTimeScaled(TimeScaled):
    """A ``TimeScaled`` motion that knows its jerk, for motions that know theirs."""

    motion: JerkMotion

    def actuator_jerk(self, t: FloatArray, left: bool = False) -> FloatArray:
        return self.motion.actuator_jerk(self._inner(t), left) / self.factor**3


def slowed(trajectory: Trajectory, duration: float) -> Trajectory:
    """``trajectory`` played uniformly slower so that it lasts ``duration`` [s] (at least its
    own), unverified; ``stats["end_on_grid"]`` is the factor."""
    factor = duration / trajectory.duration
    motion = trajectory.motion
    scaled: TimeScaled = (
        JerkTimeScaled(motion, factor, duration)
        if isinstance(motion, JerkMotion)
        else TimeScaled(motion, factor, duration)
    )
    times = np.minimum(np.asarray(trajectory.waypoint_times, dtype=float) * factor, duration)
    if len(times):
        times[-1] = duration
    return replace(
        trajectory,
        motion=scaled,
        waypoint_times=times,
        stats={**trajectory.stats, "end_on_grid": factor},
        verification=None,
        samples=None,
    )


def ended_on_grid(trajectory: Trajectory, period: float, limits: Limits) -> Trajectory:
    """``trajectory`` slowed to the next whole number of ``period`` [s] (planner.sampling's
    ``grid_time``: the exact time the last sample then has), verified against ``limits``;
    SolverFailed naming ``end_on_grid`` if the slowed plan exceeds one."""
    count = periods_covering(trajectory.duration, period)
    result = slowed(trajectory, grid_time(count, period))
    check = result.verify(limits)
    if not check.ok:
        raise SolverFailed(
            f"end_on_grid: the plan slowed from {trajectory.duration:.9g} s to {count} sample "
            f"periods of {period:g} s ({result.duration:.9g} s) exceeds a limit: "
            f"{_worst(check)}; plan without end_on_grid, or with a sample_period that divides "
            "the duration",
            field="end_on_grid",
        )
    return replace(result, verification=check)


def _worst(check: Verification) -> str:
    """The largest ratio of a check, named: ``torque ratio 1.02 (actuator 2)``."""
    ratios = {
        "torque": check.max_torque_ratio,
        "velocity": check.max_velocity_ratio,
        "acceleration": check.max_acceleration_ratio,
        "jerk": check.max_jerk_ratio,
        "torque-speed envelope": check.max_envelope_ratio,
    }
    name, ratio = max(
        ((n, r) for n, r in ratios.items() if r is not None), key=lambda item: max(item[1])
    )
    actuator = 1 if ratio[0] >= ratio[1] else 2
    return f"{name} ratio {max(ratio):.6g} (actuator {actuator})"


def ending_on_grid(
    solve: Callable[[PlanProblem], Trajectory], period: float
) -> Callable[[PlanProblem], Trajectory]:
    """``solve`` whose every trajectory ends on the grid of ``period`` [s] (``ended_on_grid``,
    checked against the limits of the problem it was given)."""

    def solve_on_grid(problem: PlanProblem) -> Trajectory:
        return ended_on_grid(solve(problem), period, problem.limits)

    solve_on_grid.__name__ = solve_on_grid.__qualname__ = getattr(solve, "__name__", "solve")
    return solve_on_grid
