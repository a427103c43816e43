"""``plan_ruckig``: the entry point, which chains ruckig segments as ``chaining`` says.

``"stop"`` rests at every waypoint; ``"pass_through"`` searches the waypoint states
(``planner.planners.ruckig.search``); ``"auto"`` returns the faster of the two, each made
torque-feasible (``planner.planners.ruckig.torque``). The whole method: docs/ruckig.md.
"""

from __future__ import annotations

import math
import time
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.errors import (
    Infeasible,
    InvalidInput,
    PlannerError,
    SolverFailed,
    SolverTimeout,
    Unreachable,
)
from planner.model.kinematics import inverse_kinematics
from planner.planners.ruckig.motion import ActuatorMotion, RuckigSegment
from planner.planners.ruckig.search import pass_through_states
from planner.planners.ruckig.segment import (
    Chain,
    KinematicLimits,
    SegmentPlanner,
    WaypointStates,
    kinematic_limits,
)
from planner.planners.ruckig.torque import Planned, check_static_torque, torque_feasible
from planner.problem import PlanProblem
from planner.trajectory import Trajectory

__all__ = ["CHAININGS", "Chaining", "plan_ruckig"]

FloatArray = NDArray[np.float64]
Chaining = Literal["auto", "pass_through", "stop"]
CHAININGS: tuple[Chaining, ...] = ("auto", "pass_through", "stop")


def _chain_motion(
    problem: PlanProblem, theta: FloatArray, states: WaypointStates, limits: KinematicLimits
) -> ActuatorMotion:
    """The ruckig segments through theta (K, 2) [rad] with ``states`` at the waypoints."""
    planner, chain = SegmentPlanner(limits), Chain(theta, states)
    segments = []
    for k in range(len(theta) - 1):
        trajectory = planner.plan(*chain.ends(k), keep=True)
        if trajectory is None:
            raise SolverFailed(
                f"ruckig planner: segment {k} (waypoint {k} to {k + 1}) is not admissible",
                field="waypoints",
                index=k,
            )
        segments.append(RuckigSegment.from_ruckig(trajectory))
    return ActuatorMotion(tuple(segments), problem.mech, problem.mode)


def _chain_duration(theta: FloatArray, states: WaypointStates, limits: KinematicLimits) -> float:
    """The duration [s] of ``_chain_motion``'s chain (summed as it sums), inf if a segment is
    not admissible."""
    planner, chain = SegmentPlanner(limits), Chain(theta, states)
    return float(np.sum([planner.duration(*chain.ends(k)) for k in range(len(theta) - 1)]))


def _check_rest_to_rest(problem: PlanProblem) -> None:
    for name in ("start_speed", "end_speed"):
        value = getattr(problem, name)
        if value != 0.0:
            raise InvalidInput(
                f"method 'ruckig' plans rest to rest: {name} must be 0, got {value!r} rad/s",
                field=name,
            )


def plan_ruckig(problem: PlanProblem, chaining: Chaining = "auto") -> Trajectory:
    """The jerk-limited chain of time-optimal ruckig segments through ``problem``'s waypoints,
    chained as ``chaining`` says and slowed until the torque limits hold (docs/ruckig.md).

    Raises InvalidInput (missing acceleration or jerk limit, nonzero start or end speed),
    Unreachable (the chain leaves the workspace), Infeasible (static torque over a limit),
    SolverFailed or SolverTimeout. ``stats``: docs/ruckig.md.
    """
    started = time.perf_counter()
    _check_chaining(chaining)
    limits = kinematic_limits(problem.limits)
    _check_rest_to_rest(problem)
    deadline = problem.deadline
    theta = inverse_kinematics(problem.geometry.waypoints, problem.mech, problem.mode, "waypoints")
    check_static_torque(problem)
    rest = WaypointStates.rest(len(theta))
    # the stop chain's duration [s], unscaled; its motion is built only if it is torque-scaled
    stop_duration = _chain_duration(theta, rest, limits)
    if not math.isfinite(stop_duration):
        _chain_motion(problem, theta, rest, limits)  # raises, naming the segment
    passing: Planned | None = None
    extras: dict[str, Any] = {}
    if chaining != "stop" and len(theta) > 2:
        passing, extras = _pass_through(problem, theta, limits, chaining, deadline)
    stopping = _stop_chain(problem, theta, rest, limits, chaining, passing, stop_duration, deadline)
    candidates = {"pass_through": passing, "stop": stopping}
    planned = {name: p for name, p in candidates.items() if p is not None}
    if chaining == "auto":
        name = min(planned, key=lambda n: (planned[n].duration, n != "stop"))
    else:
        name = chaining if chaining in planned else "stop"  # two waypoints: the same motion
    return _with_stats(theta, limits, planned, name, stop_duration, started, extras)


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
    deadline: Deadline,
) -> tuple[Planned | None, dict[str, Any]]:
    """The fastest torque-feasible chain through the searched waypoint states of theta (K, 2)
    [rad] (None if none can be made feasible), and the search's ``stats``.

    A pass-through chain may swing through a pose whose static torque is over a limit, or out
    of the workspace, where the stop chain (straight between the waypoints' actuator angles)
    does not: such a chain is skipped, and only in ``"pass_through"`` is it final when no chain
    is left (``"auto"`` then stops at the waypoints, its reason in the stats).
    """
    planner = SegmentPlanner(limits)
    search = pass_through_states(theta, limits, planner, deadline)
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
            unit = _chain_motion(problem, theta, states, limits)
            found = torque_feasible(problem, unit, deadline, "pass_through")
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
    deadline: Deadline,
) -> Planned | None:
    """The torque-feasible chain at rest (``rest``) at every waypoint, or None where it is not
    needed.

    Slowing never makes a chain faster: the stop chain needs planning to the end only if,
    unscaled (``stop_duration`` [s]), it beats the pass-through chain's torque-feasible
    duration. Leaving the workspace is final only where no pass-through chain is left.
    """
    if chaining == "stop" or passing is None or stop_duration < passing.duration:
        try:
            stop_unit = _chain_motion(problem, theta, rest, limits)
            return torque_feasible(problem, stop_unit, deadline, "stop")
        except Unreachable:
            if chaining == "stop" or passing is None:
                raise
    return None


def _with_stats(
    theta: FloatArray,
    limits: KinematicLimits,
    planned: dict[str, Planned],
    name: str,
    stop_duration: float,
    started: float,
    extras: dict[str, Any],
) -> Trajectory:
    """The trajectory of ``planned[name]`` with its ``stats`` (docs/ruckig.md), among them the
    single segment from the first waypoint to the last under the limits used, what chaining
    costs against it, and the pass-through search's ``extras``."""
    chosen = planned[name]
    used = limits.scaled(chosen.scale)
    single = SegmentPlanner(used).plan(
        (theta[0].tolist(), [0.0, 0.0], [0.0, 0.0]), (theta[-1].tolist(), [0.0, 0.0], [0.0, 0.0])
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
        stop_duration=stop_duration / math.sqrt(chosen.scale),
        single_segment_duration=single_duration,
        chaining_cost=duration / single_duration if single_duration else None,
        torque_feasible_durations={n: p.duration for n, p in planned.items()},
        limit_scale=chosen.scale,
        torque_scaled=chosen.scale < 1.0,
        kinematic_limits=used.as_stats(),
        **extras,
    )
    return trajectory
