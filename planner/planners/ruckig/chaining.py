"""``plan_ruckig``: the entry point, which chains ruckig segments as ``chaining`` says.

``"stop"`` rests at every waypoint after the start; ``"pass_through"`` searches the waypoint
states (``planner.planners.ruckig.search``); ``"auto"`` returns the faster of the two, each
made torque-feasible (``planner.planners.ruckig.torque``). A chain leaves waypoint 0 in the
problem's start state, rest or the measured one (``planner.planners.ruckig.start``). The whole
method: docs/ruckig.md.
"""

from __future__ import annotations

import math
import time
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from planner.errors import (
    Infeasible,
    InvalidInput,
    PlannerError,
    SolverFailed,
    SolverTimeout,
    Unreachable,
)
from planner.planners.ruckig.brake import braked_plan
from planner.planners.ruckig.head import head_feasible
from planner.planners.ruckig.motion import ActuatorMotion, RuckigSegment
from planner.planners.ruckig.search import pass_through_states
from planner.planners.ruckig.segment import (
    Chain,
    KinematicLimits,
    SegmentPlanner,
    WaypointStates,
    kinematic_limits,
    plan_chain,
)
from planner.planners.ruckig.start import (
    BrakingVerification,
    MovingStart,
    chain_planner,
    start_angles,
    start_rates,
)
from planner.planners.ruckig.torque import (
    Planned,
    check_static_torque,
    torque_feasible,
)
from planner.problem import PlanProblem
from planner.trajectory import Trajectory

__all__ = ["CHAININGS", "Chaining", "plan_ruckig"]

FloatArray = NDArray[np.float64]
Chaining = Literal["auto", "pass_through", "stop"]
CHAININGS: tuple[Chaining, ...] = ("auto", "pass_through", "stop")


def _chain_motion(
    problem: PlanProblem,
    theta: FloatArray,
    states: WaypointStates,
    limits: KinematicLimits,
    moving: MovingStart | None,
) -> ActuatorMotion:
    """The ruckig segments through theta (K, 2) [rad] with ``states`` at the waypoints (from
    a ``moving`` start, the first may brake and leave its waypoints' range)."""
    planned = plan_chain(chain_planner(limits, moving), theta, states)
    segments = tuple(RuckigSegment.from_ruckig(t) for t in planned)
    return ActuatorMotion(segments, problem.mech, problem.mode)


def _chain_duration(
    theta: FloatArray, states: WaypointStates, limits: KinematicLimits, moving: MovingStart | None
) -> float:
    """The duration [s] of ``_chain_motion``'s chain (summed as it sums), inf if a segment is
    not admissible."""
    planner, chain = chain_planner(limits, moving), Chain(theta, states)
    durations = [planner.duration(*chain.ends(k), k == 0) for k in range(len(theta) - 1)]
    return float(np.sum(durations))


def _feasible(
    problem: PlanProblem,
    unit: ActuatorMotion,
    theta: FloatArray,
    states: WaypointStates,
    moving: MovingStart | None,
    name: str,
) -> Planned:
    """The chain ``unit`` (through theta (K, 2) [rad] with ``states``) made torque-feasible:
    played slower (``torque_feasible``), or from a moving start its tail played slower and
    its head planned again (``head_feasible``)."""
    if moving is None:
        return torque_feasible(problem, unit, problem.deadline, name)
    return head_feasible(problem, unit, Chain(theta, states), moving, problem.deadline, name)


def _check_rest_to_rest(problem: PlanProblem) -> None:
    """It ends at rest; it starts at rest or in the measured ``start`` (PlanInput refuses a
    start_speed with a start), never at a path speed (ruckig follows no path)."""
    for name in ("start_speed", "end_speed"):
        value = getattr(problem, name)
        if value != 0.0:
            how = "ends at rest" if name == "end_speed" else "starts at rest or in start"
            raise InvalidInput(
                f"method 'ruckig' {how}: {name} must be 0, got {value!r} rad/s",
                field=name,
            )


def plan_ruckig(problem: PlanProblem, chaining: Chaining = "auto") -> Trajectory:
    """The jerk-limited chain of time-optimal ruckig segments through ``problem``'s waypoints,
    chained as ``chaining`` says and slowed until the torque limits hold (docs/ruckig.md).

    From ``problem.start`` the chain leaves the measured state exactly, braking first where
    the limits cannot hold it (``stats["braking"]``; docs/ruckig.md, "From a moving start").

    Raises InvalidInput (missing acceleration or jerk limit, nonzero start or end speed),
    Unreachable (the chain leaves the workspace), Infeasible (static torque over a limit, or a
    start too fast to stop within the torque limits), SolverFailed or SolverTimeout.
    ``stats``: docs/ruckig.md.
    """
    started = time.perf_counter()
    _check_chaining(chaining)
    limits = kinematic_limits(problem.limits)
    _check_rest_to_rest(problem)
    check_static_torque(problem)
    moving = MovingStart.of(problem, limits)
    try:
        return _chained(problem, chaining, limits, moving, started)
    except (Unreachable, Infeasible, SolverFailed) as error:
        if moving is None or isinstance(error, SolverTimeout):
            raise
        chained = error  # from a moving start: brake to rest first
    braked = braked_plan(problem, moving, lambda rest: plan_ruckig(rest, chaining))
    if isinstance(braked, PlannerError):
        if braked.field != "start.velocity":
            raise chained
        raise Infeasible(
            f"{braked.message}, nor does a chain from it ({chained.message}): possible are a "
            "slower start, or higher torque limits",
            field="start.velocity",
        ) from chained
    braked.stats.update(solve_time=time.perf_counter() - started, chain_failure=chained.message)
    return braked


def _chained(
    problem: PlanProblem,
    chaining: Chaining,
    limits: KinematicLimits,
    moving: MovingStart | None,
    started: float,
) -> Trajectory:
    """The chain from the start (rest, or the ``moving`` one), as ``chaining`` says."""
    theta = start_angles(problem)
    rest = WaypointStates.rest(len(theta), start_rates(problem))
    # the stop chain's duration [s], unscaled; its motion is built only if it is torque-scaled
    stop_duration = _chain_duration(theta, rest, limits, moving)
    if not math.isfinite(stop_duration):
        _chain_motion(problem, theta, rest, limits, moving)  # raises, naming the segment
    passing: Planned | None = None
    extras: dict[str, Any] = {}
    if chaining != "stop" and len(theta) > 2:
        passing, extras = _pass_through(problem, theta, limits, chaining, moving)
    stopping = _stop_chain(problem, theta, rest, limits, chaining, passing, stop_duration, moving)
    candidates = {"pass_through": passing, "stop": stopping}
    planned = {name: p for name, p in candidates.items() if p is not None}
    if chaining == "auto":
        name = min(planned, key=lambda n: (planned[n].duration, n != "stop"))
    else:
        name = chaining if chaining in planned else "stop"  # two waypoints: the same motion
    chosen = planned[name]
    if moving is not None:  # the stop chain's duration under the chosen scales
        stop_duration = _stop_duration_at(theta, rest, limits, moving, chosen)
        extras.update(braking=_braking(moving, chosen), start_strategy="chain")
    else:
        stop_duration /= math.sqrt(chosen.scale)
        extras["braking"] = None
    return _with_stats(theta, limits, planned, name, stop_duration, started, extras, moving)


def _check_chaining(chaining: str) -> None:
    if chaining not in CHAININGS:
        raise InvalidInput(
            f"unknown chaining {chaining!r}: choose one of {', '.join(CHAININGS)}",
            field="chaining",
        )


def _pass_through(
    problem: PlanProblem,
    theta: FloatArray,
    limits: KinematicLimits,
    chaining: Chaining,
    moving: MovingStart | None,
) -> tuple[Planned | None, dict[str, Any]]:
    """The fastest torque-feasible chain through the searched waypoint states of theta (K, 2)
    [rad] (None if none can be made feasible), and the search's ``stats``.

    A pass-through chain may swing through a pose whose static torque is over a limit, or out
    of the workspace, where the stop chain (straight between the waypoints' actuator angles)
    does not: such a chain is skipped, and only in ``"pass_through"`` is it final when no chain
    is left (``"auto"`` then stops at the waypoints, its reason in the stats).
    """
    planner = chain_planner(limits, moving)
    search = pass_through_states(theta, limits, planner, problem.deadline, start_rates(problem))
    extras: dict[str, Any] = {
        "reference_duration": search.reference_duration,
        "search_sweeps": search.sweeps,
        "search_segments": planner.calls,
    }
    passing: Planned | None = None
    failure: PlannerError | None = None
    for states, unscaled in zip(search.states, search.durations, strict=True):
        if passing is not None and unscaled >= passing.duration:
            continue  # slowing never makes a chain faster
        try:
            unit = _chain_motion(problem, theta, states, limits, moving)
            found = _feasible(problem, unit, theta, states, moving, "pass_through")
        except (Unreachable, Infeasible, SolverFailed) as error:
            if isinstance(error, SolverTimeout):
                raise
            failure = failure or error
            continue
        if passing is None or found.duration < passing.duration:
            passing = found
    if passing is None and failure is not None:
        if chaining == "pass_through":
            raise failure
        extras["pass_through_failure"] = failure.message
    return passing, extras


def _stop_chain(
    problem: PlanProblem,
    theta: FloatArray,
    rest: WaypointStates,
    limits: KinematicLimits,
    chaining: Chaining,
    passing: Planned | None,
    stop_duration: float,
    moving: MovingStart | None,
) -> Planned | None:
    """The torque-feasible chain at rest (``rest``) at every waypoint after the start, or None
    where it is not needed.

    Slowing never makes a chain faster: the stop chain needs planning to the end only if,
    unscaled (``stop_duration`` [s]), it beats the pass-through chain's torque-feasible
    duration. Leaving the workspace is final only where no pass-through chain is left.
    """
    if chaining == "stop" or passing is None or stop_duration < passing.duration:
        try:
            stop_unit = _chain_motion(problem, theta, rest, limits, moving)
            return _feasible(problem, stop_unit, theta, rest, moving, "stop")
        except Unreachable:
            if chaining == "stop" or passing is None:
                raise
    return None


def _head_scale(chosen: Planned) -> float:
    """The scale of a chain's head from a moving start (``head_feasible``), else its scale."""
    return float(chosen.trajectory.stats.get("head_scale", chosen.scale))


def _stop_duration_at(
    theta: FloatArray,
    rest: WaypointStates,
    limits: KinematicLimits,
    moving: MovingStart,
    chosen: Planned,
) -> float:
    """The stop chain's duration [s] from the moving start under the scales of ``chosen``:
    its first segment under the head's limits (``MovingStart.limits_at``), the rest played
    at the tail's scale."""
    at = moving.limits_at(_head_scale(chosen))
    first = SegmentPlanner(at, at)
    chain = Chain(theta, rest)
    scaled = _chain_duration(theta[1:], WaypointStates.rest(len(theta) - 1), limits, None)
    return first.duration(*chain.ends(0), first=True) + scaled / math.sqrt(chosen.scale)


def _braking(moving: MovingStart, chosen: Planned) -> dict[str, Any] | None:
    """``stats["braking"]`` of a chain from a start the limits cannot hold: ruckig's brake
    pre-trajectory in its first segment (``duration`` [s], the longest of the actuators' brakes
    and torque windows, ``durations`` [s] of each brake), the torque window of each actuator
    (``torque_durations`` [s], 0 where its torque is not excused: ``torque_windows``), why it
    brakes and the ``scale`` of the head's limits; None where they hold it."""
    if moving.reason is None:
        return None
    motion = chosen.trajectory.motion
    assert isinstance(motion, ActuatorMotion)
    brake = motion.segments[0].brake
    check = chosen.trajectory.verification
    torque = check.torque_brake if isinstance(check, BrakingVerification) else (0.0, 0.0)
    return {
        "duration": max(*brake, *torque),
        "durations": list(brake),
        "torque_durations": list(torque),
        "reason": moving.reason,
        "scale": _head_scale(chosen),
    }


def _with_stats(
    theta: FloatArray,
    limits: KinematicLimits,
    planned: dict[str, Planned],
    name: str,
    stop_duration: float,
    started: float,
    extras: dict[str, Any],
    moving: MovingStart | None,
) -> Trajectory:
    """The trajectory of ``planned[name]`` with its ``stats`` (docs/ruckig.md), among them the
    single segment from the first waypoint (in the start's state) to the last under the
    limits used, what chaining costs against it, and the pass-through search's ``extras``."""
    chosen = planned[name]
    used = limits.scaled(chosen.scale)
    first = used if moving is None else moving.limits_at(_head_scale(chosen))
    rest = [0.0, 0.0]
    start = (theta[0].tolist(), rest, rest) if moving is None else moving.state
    single = SegmentPlanner(first, None if moving is None else first).plan(
        start, (theta[-1].tolist(), rest, rest), first=True
    )
    single_duration = None if single is None else float(single.duration)
    trajectory = chosen.trajectory
    duration = trajectory.duration
    trajectory.stats.update(
        solve_time=time.perf_counter() - started,
        gridpoints=len(theta) - 1,
        iterations=chosen.steps,
        objective_value=duration,
        solver_status="time_optimal_segments",
        chaining=name,
        chained_duration=duration,
        stop_duration=stop_duration,
        single_segment_duration=single_duration,
        chaining_cost=duration / single_duration if single_duration else None,
        torque_feasible_durations={n: p.duration for n, p in planned.items()},
        limit_scale=chosen.scale,
        torque_scaled=chosen.scale < 1.0,
        kinematic_limits=used.as_stats(),
        **extras,
    )
    return trajectory
