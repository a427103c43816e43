"""What a feasible collocation request gets when Ipopt fails: a verified motion of another method.

Without a jerk limit, the ``toppra`` guide along the spline path (``guess._guide``), as it is or
slowed uniformly to the duration; with one, the ``ruckig`` chain through the same waypoints,
as it is or played slower. Each is labelled in ``stats["fallback"]`` ("toppra",
"toppra_slowed", "ruckig", "ruckig_slowed") with ``stats["fallback_reason"]``, Ipopt's error.
"""

from __future__ import annotations

from dataclasses import replace

from planner.deadline import Deadline
from planner.errors import PlannerError, SolverFailed
from planner.planners.path_problem import assemble, stretched_to, timings_of
from planner.problem import PlanProblem
from planner.trajectory import Trajectory

__all__ = ["FALLBACK_MIN_TIME"]

FALLBACK_MIN_TIME = 2.0  # [s] the ruckig fallback's budget at least, though Ipopt spent it all


def _fallback(
    problem: PlanProblem,
    guide: Trajectory,
    duration: float | None,
    error: SolverFailed,
    deadline: Deadline,
) -> Trajectory:
    """What a feasible request gets when Ipopt fails, with ``stats["fallback"]`` and the reason:

    - without a jerk limit, the verified toppra motion along the path (time), or that motion
      slowed uniformly to ``duration`` (effort, peak torque: slowing a motion that keeps the
      torque limits keeps them, ``stretched_to``);
    - with a jerk limit (toppra's path acceleration jumps), the ruckig chain through the same
      waypoints (which needs an acceleration limit too), played slower to ``duration`` if one
      is asked for.

    Ipopt gets IPOPT_BUDGET_SHARE of the budget per solve, so a tightening's re-solve can spend
    the rest: ruckig gets FALLBACK_MIN_TIME then (inside the service's margin). Where neither
    applies, or the result does not verify, ``error`` is raised.
    """
    stats = {"fallback_reason": error.message}
    if problem.limits.jerk is None:
        timings = timings_of(guide)
        if timings is None:
            raise error
        if duration is None:
            return replace(
                guide, method="collocation", stats={**guide.stats, **stats, "fallback": "toppra"}
            )
        slowed = assemble(
            problem,
            stretched_to(timings, duration),
            "collocation",
            {**guide.stats, **stats, "fallback": "toppra_slowed"},
        )
    else:
        if problem.limits.acceleration is None:
            raise error
        from planner.planners.ruckig import ActuatorMotion, plan_ruckig

        try:
            budget = max(deadline.remaining(), FALLBACK_MIN_TIME)
            chain = plan_ruckig(
                replace(
                    problem,
                    method="ruckig",
                    objective="time",
                    duration=None,
                    deadline=Deadline(budget),
                )
            )
        except PlannerError:
            raise error from None
        stats = {**chain.stats, **stats, "fallback": "ruckig"}
        if duration is None:
            return replace(chain, method="collocation", objective=problem.objective, stats=stats)
        motion = chain.motion
        if not isinstance(motion, ActuatorMotion) or duration < motion.duration:
            raise error
        scaled = motion.time_scaled((motion.duration / duration) ** 2)
        slowed = replace(
            chain,
            motion=scaled,
            waypoint_times=scaled.boundaries(),
            method="collocation",
            objective=problem.objective,
            stats={**stats, "fallback": "ruckig_slowed"},
        )
    check = slowed.verify(problem.limits)
    if not check.ok:
        raise error
    return replace(slowed, verification=check)
