"""The library's entry point: plan a trajectory through platform-orientation waypoints.

One input, ``planner.problem.PlanInput`` (waypoints, limits, method, objective, model,
mechanism and the options, SI), and one result: every method returns the same ``Trajectory``:

- ``toppra``: time-optimal along the path (TOPP-RA);
- ``socp``: the same path problem as a convex program (Clarabel): time, time plus effort, or
  the smallest peak torque for a given duration; certifies ``toppra``;
- ``collocation``: CasADi direct collocation, the shape between waypoints free: minimum
  effort or peak torque for a duration, or minimum time;
- ``ruckig``: time-optimal jerk-limited motion in actuator space.

The methods' modules are imported when a method is first used (toppra's brings matplotlib).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import replace

from planner.duty import duty_rms
from planner.problem import OBJECTIVES, PlanInput, PlanProblem
from planner.rms_limit import rms_limited
from planner.tightening import sampled_within_limits
from planner.time_scaling import ending_on_grid
from planner.trajectory import Trajectory

__all__ = ["METHODS", "plan"]


def _method(module: str, name: str) -> Callable[[PlanProblem], Trajectory]:
    """The planner ``name`` of ``planner.planners.<module>``, imported on its first call."""

    def run(problem: PlanProblem) -> Trajectory:
        planner: Callable[[PlanProblem], Trajectory] = getattr(
            importlib.import_module(f"planner.planners.{module}"), name
        )
        return planner(problem)

    run.__name__ = run.__qualname__ = name
    return run


# The planning methods, by the names OBJECTIVES lists (planner.problem)
METHODS: dict[str, Callable[[PlanProblem], Trajectory]] = {
    "toppra": _method("toppra", "plan_toppra"),
    "socp": _method("socp", "plan_socp"),
    "collocation": _method("collocation", "plan_collocation"),
    "ruckig": _method("ruckig", "plan_ruckig"),
}
assert set(METHODS) == set(OBJECTIVES)


def plan(request: PlanInput) -> Trajectory:
    """The trajectory ``request`` asks for (``PlanInput``: waypoints, limits and options, SI).

    With ``request.sample_period``, the trajectory is also sampled every that long
    (``Trajectory.samples``), each sample within the limits: a limit a sample exceeds is
    tightened and the problem solved again (``planner.tightening.sampled_within_limits``).
    With ``request.end_on_grid``, every trajectory of the method is first slowed down
    uniformly to a whole number of sample periods and checked again
    (``planner.time_scaling.ending_on_grid``; ``stats["end_on_grid"]`` is the factor), so
    the last sample lies on the grid too. ``stats["rms_torque"]`` [N m] is the RMS torque of
    each actuator over the duty cycle (``planner.duty``), with a payload range the largest over
    the box (where: ``stats["rms_worst_payload"]``); with ``limits.rms_torque`` a plan above
    it is slowed down uniformly until it holds (``planner.rms_limit``).
    Raises InvalidInput, Unreachable, Infeasible or SolverFailed (planner.errors).
    """
    problem = PlanProblem.of(request)
    solve = METHODS[request.method]
    grid = request.sample_period if request.end_on_grid else None
    if grid is not None:
        solve = ending_on_grid(solve, grid)
    if request.limits.rms_torque is not None:
        solve = rms_limited(solve, grid)
    trajectory = solve(problem)
    if request.sample_period is not None:
        trajectory = sampled_within_limits(
            problem, solve, trajectory, request.sample_period, request.max_samples
        )
    rms = duty_rms(trajectory, request.duty.dwell)
    stats = {**trajectory.stats, "rms_torque": rms.rms.tolist()}
    if rms.worst_payload is not None:
        stats["rms_worst_payload"] = list(rms.worst_payload)
    return replace(trajectory, stats=stats)
