"""The slow-down that keeps a plan's RMS torque over its duty cycle within ``limits.rms_torque``.

``limits.rms_torque`` is imposed by collocation in its NLP (``RMS_METHODS``), and for every
method here: a plan above it is played uniformly k times slower (t -> k t), k the smallest the
RMS allows. Slowed, the torque at the same pose is ``S + D / k^2 + V / k``: S the static part
(gravity and Coulomb friction, whose sign a slow-down keeps), D the inertial part (the
mechanism's and the drive's inertia), V the drive's viscous friction; all three are computed
once on the plan's Simpson nodes, so the RMS of every k is a sum over them
(``planner.duty.TorqueParts``; with a payload range, the largest over the box). The
RMS is not monotone in k (slower plans hold poses longer, whose static torque may be larger
than the end pose's), so the smallest k is found on a geometric grid and refined by
bisection; the slowed plan is verified and its RMS recomputed from its own samples
(``planner.duty.rms_torque``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.duty import TorqueParts, rms_torque
from planner.errors import Infeasible
from planner.problem import PlanProblem
from planner.sampling import grid_time, periods_covering
from planner.time_scaling import slowed
from planner.trajectory import LIMIT_TOLERANCE, Limits, Trajectory

__all__ = ["MAX_RMS_SLOWDOWN", "RMS_METHODS", "rms_limited", "slowdown_refused"]

FloatArray = NDArray[np.float64]

RMS_METHODS = ("collocation",)  # the methods that impose limits.rms_torque in their own solve
MAX_RMS_SLOWDOWN = 100.0  # [-] the slowest uniform slow-down searched for an RMS limit
SLOWDOWN_GRID = 400  # [-] geometric grid of slow-downs 1 .. MAX_RMS_SLOWDOWN searched first
BISECTIONS = 40  # refinements of the smallest passing slow-down between two grid values
RMS_MARGIN = 1e-6  # [-] the slow-down aims this far (relative) below the RMS limit
RMS_ROUNDS = 4  # slowed plans tried, each a little slower, before giving up


def _rms_of(parts: TorqueParts, k: FloatArray, dwell: float) -> FloatArray:
    """The largest RMS (K, 2) [N m] over the payload box of the plan slowed by each k (K,)."""
    return parts.rms(k, dwell)[0]


def rms_limited(
    solve: Callable[[PlanProblem], Trajectory], period: float | None = None
) -> Callable[[PlanProblem], Trajectory]:
    """``solve`` whose every trajectory keeps the problem's ``limits.rms_torque`` over its duty
    cycle: as it is, or played uniformly slower by the smallest factor that keeps it (module
    docstring), verified against the problem's limits; ``stats["rms_slowdown"]`` is the
    factor. With ``period`` [s], each slowed duration is rounded up to a whole number of it
    (the plan's ``end_on_grid``). A plan that must keep its duration or a boundary speed
    (``slowdown_refused``) is not slowed.

    Infeasible, naming ``limits.rms_torque`` and the actuator, with the smallest RMS a
    slow-down reaches, where none keeps the limit (always so where the static torque alone
    exceeds it), or where the plan may not be slowed.
    """

    def solve_within(problem: PlanProblem) -> Trajectory:
        trajectory = solve(problem)
        limits, dwell = problem.limits, problem.duty.dwell
        assert limits.rms_torque is not None
        bound = np.asarray(limits.rms_torque, dtype=float)
        rms = rms_torque(trajectory, dwell)
        if np.all(rms <= bound * (1.0 + LIMIT_TOLERANCE)):
            return trajectory
        refused = slowdown_refused(problem)
        if refused is not None:
            i = int(np.argmax(rms / bound))
            raise Infeasible(
                f"the RMS torque of actuator {i + 1} over the duty cycle is {rms[i]:.6g} N m, "
                f"above limits.rms_torque[{i}] = {bound[i]:.6g} N m, and the plan cannot be "
                f"slowed down: {refused}",
                field="limits.rms_torque",
                index=i,
            )
        return _slowed_within(trajectory, limits, bound, dwell, period)

    solve_within.__name__ = solve_within.__qualname__ = getattr(solve, "__name__", "solve")
    return solve_within


def slowdown_refused(problem: PlanProblem) -> str | None:
    """Why ``problem``'s plan may not be slowed down uniformly, or None: a requested duration,
    a moving start or a path speed at either end would change."""
    if problem.duration is not None:
        return f"objective {problem.objective} keeps the requested duration {problem.duration:g} s"
    if problem.start is not None and not problem.start.at_rest:
        return "it would change the moving start's velocity"
    if problem.start_speed or problem.end_speed:
        return "it would change start_speed or end_speed"
    return None


def _slowed_within(
    trajectory: Trajectory, limits: Limits, bound: FloatArray, dwell: float, period: float | None
) -> Trajectory:
    """``trajectory`` slowed by the smallest factor that keeps the RMS ``bound`` (2,) [N m]."""
    parts = TorqueParts.of(trajectory)
    duration = trajectory.duration
    ks = np.geomspace(1.0, MAX_RMS_SLOWDOWN, SLOWDOWN_GRID)
    ratio = (_rms_of(parts, ks, dwell) / bound).max(axis=1)
    target = 1.0 - RMS_MARGIN
    passing = np.flatnonzero(ratio <= target)
    if passing.size == 0:
        raise _unreachable(parts, ks, ratio, dwell, bound)
    j = int(passing[0])
    low, high = (ks[j - 1], ks[j]) if j > 0 else (1.0, 1.0)
    for _ in range(BISECTIONS if j > 0 else 0):
        mid = 0.5 * (low + high)
        worst = float((_rms_of(parts, np.array([mid]), dwell)[0] / bound).max())
        low, high = (mid, high) if worst > target else (low, mid)
    k = float(high)
    for round_ in range(RMS_ROUNDS):
        total = k * duration
        if period is not None:
            total = grid_time(periods_covering(total, period), period)
        factor = total / duration
        stats = {**trajectory.stats, "rms_slowdown": factor}
        if period is not None:  # the method's plan slowed to the grid, then by this factor
            stats["end_on_grid"] = factor * float(trajectory.stats.get("end_on_grid", 1.0))
        candidate = replace(slowed(trajectory, total), stats=stats)
        check = candidate.verify(limits)
        rms = rms_torque(candidate, dwell)
        if check.ok and np.all(rms <= bound * (1.0 + LIMIT_TOLERANCE)):
            return replace(candidate, verification=check)
        k *= 1.0 + RMS_MARGIN * 10.0 ** (round_ + 2)  # a little slower, then more
    i = int(np.argmax(rms / bound))
    raise Infeasible(
        f"no uniform slow-down of the plan keeps the RMS torque of actuator {i + 1} within "
        f"limits.rms_torque[{i}] = {bound[i]:.6g} N m and every other limit (slowed "
        f"{k:.6g} times: RMS {rms[i]:.6g} N m)",
        field="limits.rms_torque",
        index=i,
    )


def _unreachable(
    parts: TorqueParts, ks: FloatArray, ratio: FloatArray, dwell: float, bound: FloatArray
) -> Infeasible:
    """The error of an RMS limit no slow-down reaches: the smallest RMS, and whether the
    static torque alone exceeds the limit."""
    best = int(np.argmin(ratio))
    rms = _rms_of(parts, ks[best : best + 1], dwell)[0]
    i = int(np.argmax(rms / bound))
    static = parts.static_floor(dwell)
    why = (
        f"; the static torque alone (gravity along the path and at the end pose over the "
        f"dwell, and Coulomb friction) gives at least {static[i]:.6g} N m"
        if static[i] > bound[i]
        else ""
    )
    return Infeasible(
        f"the RMS torque of actuator {i + 1} cannot be brought within limits.rms_torque[{i}] = "
        f"{bound[i]:.6g} N m: the smallest a uniform slow-down (1 to {MAX_RMS_SLOWDOWN:g} times) "
        f"reaches is {rms[i]:.6g} N m (slowed {ks[best]:.4g} times){why}",
        field="limits.rms_torque",
        index=i,
    )
