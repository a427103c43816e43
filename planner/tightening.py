"""The loops that keep a discretised method's answer within the limits.

A method imposes its limits at gridpoints only. ``solve_verified`` checks its answer densely
and, where a limit is exceeded between gridpoints, tightens that limit by the measured excess
and solves again; ``sampled_within_limits`` does the same for the samples a caller returns.
Both run within the problem's deadline.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from planner.errors import Infeasible, SolverFailed
from planner.problem import PlanProblem
from planner.sampling import require_sample_count
from planner.trajectory import LIMIT_ROWS, LIMIT_TOLERANCE, Limits, Trajectory, Verification

__all__ = [
    "MAX_TIGHTENINGS",
    "SAMPLE_TIGHTENINGS",
    "SECANT_TIGHTENINGS",
    "limit_ratios",
    "sampled_within_limits",
    "secant_tighten",
    "solve_verified",
    "tighten",
]


MAX_TIGHTENINGS = 8  # re-solves with tightened limits before the fallback
# ... and then at most this many more, each exceeded limit tightened along its secant, where
# every exceeded one was converging: an excess near a moving start can shrink by only a third
# of each tightening (measured on a re-plan of benchmarks.replan's loop, 2026-12-21: the
# acceleration 6.0% over, then 3.2%, 2.0%, ... 0.16% after the 8th), which the secant through
# the last two solves steps past at once
SECANT_TIGHTENINGS = 4
TIGHTEN_MARGIN = 1e-4  # extra relative tightening beyond the measured excess


def limit_ratios(check: Verification) -> np.ndarray:
    """The largest |value| / limit (5, 2) that ``check`` found, rows LIMIT_ROWS (torque,
    velocity, acceleration, jerk, torque-speed envelope); NaN where it checked none."""
    ratios = [
        check.max_torque_ratio,
        check.max_velocity_ratio,
        check.max_acceleration_ratio,
        check.max_jerk_ratio,
        check.max_envelope_ratio,
    ]
    return np.array([(np.nan, np.nan) if r is None else r for r in ratios], dtype=float)


def tighten(factors: np.ndarray, check: Verification) -> None:
    """Divide, in place, each limit's factor (5, 2) (rows LIMIT_ROWS: torque, velocity,
    acceleration, jerk, torque-speed envelope) that ``check`` found exceeded by the measured
    ratio, times 1 + TIGHTEN_MARGIN."""
    ratio = limit_ratios(check)
    exceeded = ratio > 1.0 + LIMIT_TOLERANCE
    factors[exceeded] /= ratio[exceeded] * (1.0 + TIGHTEN_MARGIN)


def secant_tighten(
    factors: np.ndarray, check: Verification, before: tuple[np.ndarray, Verification]
) -> bool:
    """Tighten, in place, each limit's factor (5, 2) that ``check`` (of a solve at
    ``factors``) found exceeded to where the secant through its ratio there and at the
    ``before`` solve (its factors and check) reaches 1, at least as far as ``tighten``
    would, times 1 - TIGHTEN_MARGIN. Only where every exceeded limit was converging (exceeded
    less at a lower factor than before, its secant reaching 1 at a factor above 0); otherwise
    nothing changes and the answer is False. (An acceleration ratio that fell by 3e-15, its
    rounding, while its factor fell by 0.7% put the crossing at -1.7e10, and the next solve's
    limits at -8e10: a re-plan of benchmarks.replan's collocation loop, 2026-12-22, refused
    as if its own limits.torque were invalid.)"""
    old_factors, old_check = before
    ratio, old_ratio = limit_ratios(check), limit_ratios(old_check)
    exceeded = ratio > 1.0 + LIMIT_TOLERANCE
    f1, f2, r1, r2 = old_factors[exceeded], factors[exceeded], old_ratio[exceeded], ratio[exceeded]
    if not np.all((f2 < f1) & (r2 < r1)):
        return False
    crossing = f2 - (r2 - 1.0) * (f1 - f2) / (r1 - r2)
    if not np.all(crossing > 0.0):
        return False
    factors[exceeded] = np.minimum(crossing, f2 / r2) * (1.0 - TIGHTEN_MARGIN)
    return True


def solve_verified(
    problem: PlanProblem,
    solve: Callable[[Limits], Trajectory],
    method: str,
    factors: np.ndarray | None = None,
    fallback: Callable[[Trajectory], Trajectory | None] | None = None,
) -> Trajectory:
    """Solve, verify densely, and tighten-and-resolve until every limit holds.

    A discretised method imposes its limits at gridpoints only. ``solve`` is first called with
    the problem's limits scaled by ``factors`` (5, 2) (default 1: a margin the caller predicted);
    where the verified trajectory still exceeds a limit, that limit's factor is divided by the
    measured ratio (times 1 + TIGHTEN_MARGIN) and the problem solved again. After
    MAX_TIGHTENINGS rounds, up to SECANT_TIGHTENINGS more while every exceeded limit converges
    (``secant_tighten``). Then, or as soon as a tightened problem is Infeasible (the first,
    with the problem's own limits, was not), ``fallback(last)`` (unless ``problem.fallback``
    is "never") may give a trajectory that is certainly within the limits (a uniformly slowed
    timing); it is verified too and ``stats["fallback"]`` says so. Without one, SolverFailed,
    which a method's fallbacks answer.
    The returned trajectory carries its check (``Trajectory.verification``).
    """
    factors = np.ones((len(LIMIT_ROWS), 2)) if factors is None else np.array(factors, dtype=float)
    trajectory: Trajectory | None = None
    infeasible: Infeasible | None = None
    solved = factors.copy()  # the scale of the last solve that had a solution
    before: tuple[np.ndarray, Verification] | None = None  # the last solve's factors, check
    for round_ in range(MAX_TIGHTENINGS + SECANT_TIGHTENINGS + 1):
        problem.deadline.check(f"{method} planner")
        try:
            trajectory = solve(problem.limits.scaled(factors))
            solved = factors.copy()
        except Infeasible as error:
            if round_ == 0:
                raise
            # the problem's own limits were met at gridpoints; only their tightening is not:
            # the last solution, slowed down, may still answer
            infeasible = error
            break
        check = trajectory.verify(problem.limits)
        if check.ok:
            trajectory.stats.update(tightenings=round_, limit_scale=factors.tolist())
            return replace(trajectory, verification=check)
        used = factors.copy()
        if round_ < MAX_TIGHTENINGS:
            tighten(factors, check)
        elif before is None or not secant_tighten(factors, check, before):
            break
        before = (used, check)
    if problem.fallback == "never":
        fallback = None
    slowed = None if fallback is None or trajectory is None else fallback(trajectory)
    if slowed is not None:
        check = slowed.verify(problem.limits)
        if check.ok:
            slowed.stats.update(
                tightenings=round_,
                limit_scale=solved.tolist(),  # a scale the method solves (socp's reference)
                fallback="uniform_slowdown",
            )
            return replace(slowed, verification=check)
    if infeasible is not None:
        raise SolverFailed(
            f"{method} planner: no solution once the limits were tightened for what the "
            f"dense check found between gridpoints ({infeasible.message})",
            field=infeasible.field,
            index=infeasible.index,
        ) from infeasible
    raise SolverFailed(
        f"{method} planner: the trajectory still exceeded a limit between gridpoints after "
        f"{round_} tightenings",
        field="limits",
    )


SAMPLE_TIGHTENINGS = 3  # re-solves for samples above a limit before giving up


def sampled_within_limits(
    problem: PlanProblem,
    solve: Callable[[PlanProblem], Trajectory],
    trajectory: Trajectory,
    period: float,
    max_samples: int | None = None,
) -> Trajectory:
    """``trajectory`` with its samples every ``period`` [s] (``Trajectory.samples``: what a
    caller returns), every one within the limits.

    The dense check places a peak between its evaluations by parabolas, and a sample can fall
    nearer the peak than they do, above a limit by a few 1e-6 that the check did not see. Where a
    sample exceeds a limit, that limit is tightened by the sample's excess and ``solve`` run on
    the tightened problem again, at most SAMPLE_TIGHTENINGS times, each answer checked densely
    against the problem's own limits. The returned verification covers the samples; a sampling
    of more than ``max_samples`` is refused (InvalidInput naming ``sample_period``).
    """
    factors = np.ones((len(LIMIT_ROWS), 2))
    for round_ in range(SAMPLE_TIGHTENINGS + 1):
        if max_samples is not None:
            require_sample_count(trajectory.duration, period, "the planned trajectory", max_samples)
        sample = trajectory.resample(period)
        check = trajectory.verification or trajectory.verify(problem.limits)
        covered = check.covering(sample, problem.limits)
        if covered.ok:
            return replace(trajectory, verification=covered, samples=sample)
        if round_ == SAMPLE_TIGHTENINGS:
            break
        problem.deadline.check("re-solving for the samples")
        tighten(factors, covered)
        tightened = replace(problem, limits=problem.limits.scaled(factors))
        again = solve(tightened)
        again.stats.update(sample_tightenings=round_ + 1, sample_limit_scale=factors.tolist())
        # checked against the problem's own limits, the way the planner checked it (its
        # verification knows how: one from a braking start excuses the brake again)
        own = again.verification
        check = again.verify(problem.limits) if own is None else own.redone(again, problem.limits)
        trajectory = replace(again, verification=check)
    raise SolverFailed(
        f"the samples every {period:g} s still exceeded a limit after {SAMPLE_TIGHTENINGS} "
        "re-solves with it tightened",
        field="limits",
    )
