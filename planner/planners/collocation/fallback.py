"""What a feasible collocation request gets when Ipopt fails: a verified motion of another method.

``FALLBACKS`` is the one table of them: each returned trajectory says which in
``stats["fallback"]``, why in ``stats["fallback_reason"]`` (the error it stands in for), and
its optimality claims describe what was returned, not the optimum that was not found:
``stats["objective_value"]`` is the returned motion's objective (``objective_value``) and
``stats["solver_status"]`` reads ``fallback: <name>``. With ``problem.fallback == "never"`` the
error is raised instead; so it is where no fallback applies: no chain (no acceleration or jerk
limit), a duration shorter than the chain's, a motion that does not verify, or one that would
not leave a moving start in its state (a slowed motion leaves it slower).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from planner.deadline import Deadline
from planner.errors import PlannerError
from planner.planners.collocation.guess import _chain
from planner.planners.path_problem import assemble, stretched_to, timings_of
from planner.problem import PlanProblem
from planner.trajectory import Trajectory

__all__ = [
    "FALLBACKS",
    "FALLBACK_MIN_TIME",
    "START_RATE_TOLERANCE",
    "START_TOLERANCE",
    "objective_value",
]

# The fallbacks, by the name in stats["fallback"]: when each is returned, and what it is
FALLBACKS: dict[str, str] = {
    "toppra": "no jerk limit, objective time: the toppra guide, time-optimal along the spline "
    "path (also when the free path's verified optimum was slower than it, on the finer grid "
    "too)",
    "toppra_slowed": "no jerk limit, effort or peak_torque: the toppra guide slowed uniformly "
    "to the duration (slowing keeps the torque limits)",
    "ruckig": "a jerk limit, objective time: the ruckig chain through the same waypoints",
    "ruckig_slowed": "a jerk limit, effort or peak_torque: the ruckig chain played slower, "
    "uniformly, to the duration",
}
FALLBACK_MIN_TIME = 2.0  # [s] the ruckig chain's budget at least, though Ipopt spent it all
START_TOLERANCE = 1e-9  # [rad] a returned motion's first pose is the start's to this
START_RATE_TOLERANCE = 1e-6  # [rad/s], [rad/s^2] ... and its first rates


def objective_value(trajectory: Trajectory, problem: PlanProblem) -> float:
    """The objective of ``problem`` of the motion ``trajectory``: its duration [s] (time), its
    integral of |tau|^2 dt [N^2 m^2 s] (effort), or its largest |tau_i| / torque_i
    (peak_torque), from its verification where it has one."""
    if problem.objective == "time":
        return trajectory.duration
    check = trajectory.verification or trajectory.verify(problem.limits)
    if problem.objective == "effort":
        return trajectory.effort() if check.effort is None else float(check.effort)
    return float(max(check.max_torque_ratio))


def labelled(trajectory: Trajectory, problem: PlanProblem, name: str, reason: str) -> Trajectory:
    """``trajectory`` as the collocation answer of ``problem``, labelled fallback ``name``
    (a key of FALLBACKS) for ``reason``, its objective value its own."""
    assert name in FALLBACKS
    stats = {
        **trajectory.stats,
        "fallback": name,
        "fallback_reason": reason,
        "objective_value": objective_value(trajectory, problem),
        "solver_status": f"fallback: {name}",
    }
    return replace(trajectory, method="collocation", objective=problem.objective, stats=stats)


def _fallback(
    problem: PlanProblem, guide: Trajectory, duration: float | None, error: PlannerError
) -> Trajectory:
    """What a feasible request gets when Ipopt fails (FALLBACKS): without a jerk limit the
    toppra ``guide``, as it is or slowed uniformly to ``duration``; with one, the ruckig chain
    (``guess._chain``, planned in what is left of the budget, at least FALLBACK_MIN_TIME), as
    it is or played slower. Raises ``error`` where none applies (module docstring)."""
    if problem.fallback == "never":
        raise error
    if problem.limits.jerk is None:
        name, motion = _toppra(problem, guide, duration)
    else:
        budget = Deadline(max(problem.deadline.remaining(), FALLBACK_MIN_TIME))
        chain = _chain(replace(problem, deadline=budget))
        if chain is None:
            raise error
        name, motion = _ruckig(problem, chain, duration)
    if motion is None:
        raise error
    check = motion.verification if motion.verification is not None else None
    if check is None or not check.ok:
        check = motion.verify(problem.limits)
    if not check.ok or not starts_in_the_start(motion, problem):
        raise error
    return labelled(replace(motion, verification=check), problem, name, error.message)


def _toppra(
    problem: PlanProblem, guide: Trajectory, duration: float | None
) -> tuple[str, Trajectory | None]:
    if duration is None:
        return "toppra", guide
    timings = timings_of(guide)
    if timings is None:
        return "toppra_slowed", None
    slowed = assemble(problem, stretched_to(timings, duration), "collocation", dict(guide.stats))
    return "toppra_slowed", slowed


def _ruckig(
    problem: PlanProblem, chain: Trajectory, duration: float | None
) -> tuple[str, Trajectory | None]:
    from planner.planners.ruckig import ActuatorMotion

    if duration is None:
        return "ruckig", chain
    motion = chain.motion
    if not isinstance(motion, ActuatorMotion) or duration < motion.duration:
        return "ruckig_slowed", None
    scaled = motion.time_scaled((motion.duration / duration) ** 2)
    slowed = replace(chain, motion=scaled, waypoint_times=scaled.boundaries(), verification=None)
    return "ruckig_slowed", slowed


def starts_in_the_start(trajectory: Trajectory, problem: PlanProblem) -> bool:
    """Whether ``trajectory`` leaves ``problem``'s start (if it has one) in its state: the
    pose to START_TOLERANCE, the platform rate and, under a jerk limit, the acceleration to
    START_RATE_TOLERANCE."""
    platform = problem.platform
    if platform is None:
        return True
    phi, phi_dot, phi_ddot = trajectory.motion.platform_state(np.zeros(1))
    same = bool(
        np.abs(phi[0] - platform.phi).max() <= START_TOLERANCE
        and np.abs(phi_dot[0] - platform.phi_dot).max() <= START_RATE_TOLERANCE
    )
    if problem.limits.jerk is not None:
        same = same and bool(np.abs(phi_ddot[0] - platform.phi_ddot).max() <= START_RATE_TOLERANCE)
    return same
