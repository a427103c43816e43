"""``plan_collocation``, the collocation method's entry point.

It validates the request, plans the guide (``guess._guide``), checks that a requested duration
is not shorter than the shortest motion, solves (``solve._solve_verified``) and, if Ipopt fails,
answers with a fallback (``fallback._fallback``). A minimum-time plan without a jerk limit is
never slower than the guide: the guide is a feasible motion of the free path.
"""

from __future__ import annotations

import time
from dataclasses import replace

from planner.deadline import Deadline
from planner.errors import Infeasible, InvalidInput, SolverFailed
from planner.planners.collocation.fallback import _fallback
from planner.planners.collocation.guess import _guide
from planner.planners.collocation.solve import _solve_verified
from planner.problem import PlanProblem
from planner.trajectory import Trajectory

__all__ = ["plan_collocation"]


def plan_collocation(problem: PlanProblem, per_segment: int | None = None) -> Trajectory:
    """The ``collocation`` plan of ``problem`` (``per_segment`` intervals per segment, or auto).

    With objective ``time`` and no jerk limit the result is never slower than the ``toppra`` time
    on the spline path (a feasible free path): if the verified optimum were, the grid is refined
    once, and if that solve fails or is slower too, the toppra motion is returned with
    ``stats["fallback"] = "toppra"`` and the reason in ``stats["fallback_reason"]``.
    """
    if problem.objective != "time" and problem.duration is None:
        raise InvalidInput(
            f"objective {problem.objective!r} needs a duration [s]", field="duration"
        )
    deadline = problem.deadline
    started = time.perf_counter()
    guide = _guide(problem, deadline)
    duration = None if problem.objective == "time" else problem.duration
    shortest = _shortest_duration(problem, guide, duration, per_segment, deadline)
    try:
        trajectory = _solve_verified(
            problem, guide, problem.objective, duration, per_segment, deadline
        )
    except SolverFailed as error:
        trajectory = _fallback(problem, guide, duration, error, deadline)
    comparable = problem.limits.jerk is None  # toppra's motion ignores jerk limits
    if problem.objective == "time" and comparable and trajectory.duration > guide.duration:
        trajectory = _refined_or_guide(problem, guide, trajectory, deadline)
    trajectory.stats.update(
        solve_time=time.perf_counter() - started,
        shortest_duration=shortest,
        toppra_duration=guide.duration,
    )
    if problem.objective == "peak_torque":
        trajectory.stats["peak_torque_ratio"] = max(
            trajectory.verify(problem.limits).max_torque_ratio
        )
    return trajectory


def _shortest_duration(
    problem: PlanProblem,
    guide: Trajectory,
    duration: float | None,
    per_segment: int | None,
    deadline: Deadline,
) -> float | None:
    """The shortest duration [s] of the free path, solved for only when the requested
    ``duration`` is shorter than the guide's (else None); raises Infeasible if it is shorter
    than the shortest too."""
    if duration is not None and duration < guide.duration:
        shortest = _solve_verified(problem, guide, "time", None, per_segment, deadline).duration
        if duration < shortest * (1 - 1e-6):
            raise Infeasible(
                f"the requested duration of {duration:.6g} s is too short for these limits: "
                f"the shortest feasible duration found is {shortest:.6g} s",
                field="duration",
            )
        return shortest
    return None


def _refined_or_guide(
    problem: PlanProblem, guide: Trajectory, trajectory: Trajectory, deadline: Deadline
) -> Trajectory:
    """For a verified minimum-time ``trajectory`` slower than the ``guide``: the solve on a grid
    twice as fine if it is not slower than the guide, else the guide itself, labelled
    ``stats["fallback"] = "toppra"`` with the reason (the finer grid's solve may also fail: at
    its budget, or with its motion outside the workspace)."""
    finer = 2 * int(trajectory.stats["intervals_per_segment"])
    try:
        refined = _solve_verified(problem, guide, "time", None, finer, deadline)
    except SolverFailed as error:
        reason = f"the finer grid's solve failed: {error.message}"
    else:
        if refined.duration > guide.duration:
            reason = "slower than toppra on the finer grid too"
        else:
            return refined
    stats = {**guide.stats, "fallback": "toppra", "fallback_reason": reason}
    return replace(guide, method="collocation", stats=stats)
