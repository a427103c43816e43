"""``plan_collocation``, the collocation method's entry point.

It validates the request, brakes first from a start the limits cannot hold (``braking``),
plans the starting point (``guess``: the toppra guide), checks that a requested duration is
not shorter than the shortest motion, solves (``solve._solve_verified``) and, if Ipopt fails,
answers with a fallback (``fallback``) or, with ``problem.fallback == "never"``, the error. A
minimum-time plan without a jerk limit is never slower than the guide: the guide is a feasible
motion of the free path.
"""

from __future__ import annotations

import time

from planner.deadline import Deadline
from planner.errors import Infeasible, InvalidInput, SolverFailed, SolverTimeout
from planner.planners.collocation.braking import brake_first, unheld
from planner.planners.collocation.fallback import _fallback, labelled, starts_in_the_start
from planner.planners.collocation.guess import _guide, _relaxed_guide
from planner.planners.collocation.solve import _solve_verified
from planner.problem import PlanProblem
from planner.trajectory import Trajectory

__all__ = ["plan_collocation"]


def plan_collocation(problem: PlanProblem, per_segment: int | None = None) -> Trajectory:
    """The ``collocation`` plan of ``problem`` (``per_segment`` intervals per segment, or auto).

    With objective ``time`` and no jerk limit the result is never slower than the ``toppra`` time
    on the spline path (a feasible free path): if the verified optimum were, the grid is refined
    once, and if that solve fails or is slower too, the toppra motion is returned labelled
    ``stats["fallback"] = "toppra"`` (``fallback.FALLBACKS``).

    From a start the limits cannot hold (``braking.unheld``), or one too fast for any plan
    from it (the guide or the NLP finds none), the motion brakes to rest first
    (``braking.brake_first``, ``stats["braking"]``).
    """
    if problem.objective != "time" and problem.duration is None:
        raise InvalidInput(
            f"objective {problem.objective!r} needs a duration [s]", field="duration"
        )

    def again(rest: PlanProblem) -> Trajectory:
        return plan_collocation(rest, per_segment)

    reason = unheld(problem)
    if reason is not None:
        return brake_first(problem, again, reason)
    try:
        return _plan(problem, per_segment)
    except (Infeasible, SolverFailed) as error:
        moving = problem.start is not None and not problem.start.at_rest
        if not moving or isinstance(error, SolverTimeout) or error.field == "duration":
            raise
        return brake_first(problem, again, f"no plan leaves the start: {error.message}")


def _plan(problem: PlanProblem, per_segment: int | None) -> Trajectory:
    """``plan_collocation`` of a start the limits hold (or rest)."""
    deadline = problem.deadline
    started = time.perf_counter()
    unspliced: Infeasible | None = None  # why the spline has no timing, where it has none
    try:
        guide = _guide(problem, deadline)
    except Infeasible as error:
        guide, unspliced = _relaxed_guide(problem, deadline, error), error
    duration = None if problem.objective == "time" else problem.duration
    try:
        fastest = _fastest(problem, guide, duration, per_segment, deadline)
    except (Infeasible, SolverFailed) as error:
        _raise_unspliced(unspliced, error)
        raise
    start = guide if fastest is None or problem.platform is None else fastest
    try:
        trajectory = _solve_verified(
            problem, start, problem.objective, duration, per_segment, deadline
        )
    except (Infeasible, SolverFailed) as error:
        _raise_unspliced(unspliced, error)
        if isinstance(error, Infeasible):
            raise
        trajectory = _fallback(problem, guide, duration, error)
    # the guide is a motion of the problem (its limits but for jerk, its start)
    relaxed = unspliced is not None
    comparable = problem.limits.jerk is None and starts_in_the_start(guide, problem) and not relaxed
    if problem.objective == "time" and comparable and trajectory.duration > guide.duration:
        trajectory = _refined_or_guide(problem, guide, trajectory, deadline)
    trajectory.stats.update(
        solve_time=time.perf_counter() - started,
        shortest_duration=None if fastest is None else fastest.duration,
        toppra_duration=None if relaxed else guide.duration,
    )
    if problem.objective == "peak_torque":
        trajectory.stats["peak_torque_ratio"] = max(
            (trajectory.verification or trajectory.verify(problem.limits)).max_torque_ratio
        )
    return trajectory


def _raise_unspliced(unspliced: Infeasible | None, error: Infeasible | SolverFailed) -> None:
    """Where the spline had no timing (``unspliced``, why) and the free path's solve failed
    too, not stopped by the time budget nor refusing a duration shorter than its fastest:
    raise why the spline had none, the clearer error of the two (``error`` its cause)."""
    if unspliced is None or isinstance(error, SolverTimeout) or error.field == "duration":
        return
    raise unspliced from error


def _fastest(
    problem: PlanProblem,
    guide: Trajectory,
    duration: float | None,
    per_segment: int | None,
    deadline: Deadline,
) -> Trajectory | None:
    """The minimum-time motion of the free path, solved for only when a ``duration`` is asked
    and it is shorter than the guide's, or the motion leaves a moving start (it is then where
    the solve for the duration starts: it leaves the start as the start moves; else None);
    raises Infeasible if the duration is shorter than the shortest."""
    if duration is None or (duration >= guide.duration and problem.platform is None):
        return None
    fastest = _solve_verified(problem, guide, "time", None, per_segment, deadline)
    if duration < fastest.duration * (1 - 1e-6):
        raise Infeasible(
            f"the requested duration of {duration:.6g} s is too short for these limits: "
            f"the shortest feasible duration found is {fastest.duration:.6g} s",
            field="duration",
        )
    return fastest


def _refined_or_guide(
    problem: PlanProblem, guide: Trajectory, trajectory: Trajectory, deadline: Deadline
) -> Trajectory:
    """For a verified minimum-time ``trajectory`` slower than the ``guide``: the solve on a grid
    twice as fine if it is not slower than the guide, else the guide itself, labelled
    fallback "toppra" with the reason (the finer grid's solve may also fail: at its budget,
    or with its motion outside the workspace). With ``problem.fallback == "never"``, the
    faster of the two collocation optima instead (a fallback was refused)."""
    if "fallback" in trajectory.stats:  # already the guide (a fallback)
        return trajectory
    finer = 2 * int(trajectory.stats["intervals_per_segment"])
    try:
        refined = _solve_verified(problem, guide, "time", None, finer, deadline)
    except SolverFailed as error:
        if problem.fallback == "never":
            return trajectory
        reason = (
            f"the free path's optimum was slower; the finer grid's solve failed: {error.message}"
        )
    else:
        if refined.duration <= guide.duration:
            return refined
        if problem.fallback == "never":
            return min((trajectory, refined), key=lambda t: t.duration)
        reason = "the free path's verified optimum was slower than toppra, on the finer grid too"
    return labelled(guide, problem, "toppra", reason)
