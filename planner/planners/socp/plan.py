"""``plan_socp``, the socp method's entry point, and its fallback.

The plan is solved on the grids the ``toppra`` planner chose (its reference plan, with the
same limit margin): first for minimum time under toppra's limits, the two methods' durations
compared as a certificate, then for the objective, tightened until it verifies
(``planner.problem.solve_verified``). When Clarabel fails, the verified toppra plan answers.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import Infeasible, InvalidInput, SolverFailed
from planner.path_timing import PathTiming
from planner.planners.path_problem import (
    assemble,
    check_rest_points,
    slowed_uniformly,
    stretched_to,
    timings_of,
    uniform_grid,
)
from planner.planners.socp.solve import solve_socp
from planner.planners.start_paths import on_start_paths
from planner.planners.toppra import toppra_on_path
from planner.problem import PlanProblem
from planner.tightening import solve_verified
from planner.trajectory import Limits, Trajectory

__all__ = ["plan_socp"]

FloatArray = NDArray[np.float64]


def plan_socp(problem: PlanProblem) -> Trajectory:
    """``socp_on_path``, from a moving start on the first of the paths that leave it which
    takes its speed (``planner.planners.start_paths``)."""
    return on_start_paths(problem, socp_on_path)


def socp_on_path(problem: PlanProblem) -> Trajectory:
    """The ``socp`` plan of ``problem``, on the grid that the ``toppra`` planner chooses.

    ``stats["certificate"]`` compares the two methods' minimum times on that grid.
    """
    _check_options(problem)
    check_rest_points(problem)
    started = time.perf_counter()
    deadline = problem.deadline
    reference = toppra_on_path(replace(problem, method="toppra", objective="time", duration=None))
    step = float(reference.stats["grid_step"])
    near = timings_of(reference)  # on the grids toppra solved, near the optimum of "time"
    grids = (
        [timing.grid for timing in near]
        if near is not None
        else [uniform_grid(piece, step) for piece in problem.geometry.pieces]
    )
    scale = np.asarray(reference.stats["limit_scale"])
    toppra_limits = problem.limits.scaled(scale)
    _check_duration_fits(problem, reference)

    try:
        same_grid, same_stats = solve_socp(
            problem, grids, toppra_limits, "time", None, deadline, near, near
        )
    except SolverFailed as error:
        return _fallback(problem, reference, error, started)
    certificate = _certificate(reference, same_grid, grids)

    def solve(limits: Limits) -> Trajectory:
        if problem.objective == "time" and limits == toppra_limits:
            timings, stats = same_grid, same_stats  # the certificate's solve: the same program
        else:
            screen_by = near if problem.objective == "time" else None  # still near, tightened
            timings, stats = solve_socp(
                problem,
                grids,
                limits,
                problem.objective,
                problem.duration,
                deadline,
                screen_by,
                near,  # the torque-speed envelope linearised at toppra's speeds first
            )
        if problem.objective == "peak_torque":
            timings = stretched_to(timings, float(problem.duration or 0.0))
        return assemble(problem, timings, "socp", stats)

    try:
        trajectory = solve_verified(problem, solve, "socp", scale, slowed_uniformly(problem))
    except SolverFailed as error:
        return _fallback(problem, reference, error, started)
    _check_peak_within_limit(problem, trajectory)
    trajectory.stats.update(
        solve_time=time.perf_counter() - started,
        gridpoints=certificate["gridpoints"],
        certificate=certificate,
        grid_step=step,
    )
    return trajectory


def _check_options(problem: PlanProblem) -> None:
    """InvalidInput unless ``peak_torque`` has a duration and ``time_effort`` a positive
    effort_weight."""
    if problem.objective == "peak_torque" and problem.duration is None:
        raise InvalidInput("objective 'peak_torque' needs a duration [s]", field="duration")
    if problem.objective == "time_effort" and not problem.effort_weight > 0:
        raise InvalidInput(
            f"objective 'time_effort' needs effort_weight > 0, got {problem.effort_weight}",
            field="effort_weight",
        )


def _check_duration_fits(problem: PlanProblem, reference: Trajectory) -> None:
    """Infeasible if ``peak_torque``'s duration is shorter than the ``reference``'s, toppra's
    shortest."""
    if problem.objective == "peak_torque":
        assert problem.duration is not None
        if problem.duration < reference.duration * (1 - 1e-9):
            raise Infeasible(
                "no timing of this path fits in the requested duration of "
                f"{problem.duration:.6g} s under these limits: the shortest is "
                f"{reference.duration:.6g} s (toppra)",
                field="duration",
            )


def _certificate(
    reference: Trajectory, same_grid: list[PathTiming], grids: list[FloatArray]
) -> dict[str, float | int]:
    """toppra's and socp's minimum times [s] on the same grids, and their relative gap."""
    socp_time = sum(t.duration for t in same_grid)
    return {
        "toppra_duration": reference.duration,
        "socp_duration": socp_time,
        "relative_gap": (reference.duration - socp_time) / socp_time,
        "gridpoints": sum(len(g) for g in grids),
    }


def _check_peak_within_limit(problem: PlanProblem, trajectory: Trajectory) -> None:
    """Infeasible if ``peak_torque``'s smallest peak is over the torque limit: no timing of the
    path fits in the duration."""
    if (
        problem.objective == "peak_torque"
        and trajectory.stats.get("peak_torque_ratio", 0.0) > 1.0 + 1e-6
    ):
        raise Infeasible(
            f"no timing of this path fits in {problem.duration:.6g} s under the torque limits "
            f"{list(problem.limits.torque)} N m: the smallest peak is "
            f"{trajectory.stats['peak_torque_ratio']:.4g} times the limit",
            field="duration",
        )


def _fallback(
    problem: PlanProblem, reference: Trajectory, error: SolverFailed, started: float
) -> Trajectory:
    """What a feasible request gets when Clarabel fails (InsufficientProgress, on about 3 in
    1,000 random requests): the verified toppra plan of the same path and grid (time, and a
    feasible if not optimal answer to time_effort), or that plan slowed uniformly to the
    duration (peak_torque; slowing keeps the torque limits), with ``stats["fallback"]``; with
    ``problem.fallback == "never"``, ``error``. ``stats["objective_value"]`` is the returned
    plan's: its duration, or for time_effort its duration plus the weighted effort."""
    if problem.fallback == "never":
        raise error
    stats = {
        **reference.stats,
        "fallback": "toppra",
        "fallback_reason": error.message,
        "certificate": None,
        "solve_time": time.perf_counter() - started,
    }
    if problem.objective != "peak_torque":
        if problem.objective == "time_effort":
            value = reference.duration + problem.effort_weight * reference.effort()
            stats.update(objective_value=value)
        return replace(reference, method="socp", objective=problem.objective, stats=stats)
    timings = timings_of(reference)
    if timings is None:
        raise error
    slowed = assemble(problem, stretched_to(timings, float(problem.duration or 0.0)), "socp", stats)
    check = slowed.verify(problem.limits)
    if not check.ok:
        raise error
    slowed.stats["fallback"] = "toppra_slowed"
    return replace(slowed, verification=check)
