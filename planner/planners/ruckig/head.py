"""A chain from a moving start made torque-feasible: its tail played slower, its head planned
again from the start.

Played 1/sqrt(s) times slower a chain keeps its curve and every torque becomes
``s tau_dynamic + tau_static`` (``planner.planners.ruckig.torque``), but the start's velocity
would be scaled too. So the chain is cut at waypoint m (2 where waypoint 1 is passed moving,
else 1): the tail from waypoint m is slowed as a chain from rest is (``torque_feasible``: the
largest s, verified); the head from the start to waypoint m is planned again from the exact
start under kinematic limits of its own scale h (``MovingStart.limits_at``: velocity
sqrt(h), acceleration h, the jerk unscaled), to waypoint m's state at s.

Why the head has its own scale: a start taken from a torque-limited plan keeps that plan's
pace, which the new chain's s need not be, and a start on a limit of its pace leaves no room.
Measured re-planning eq. 30's every 4th waypoint (2.5 N m) from its own plan's state at half
its duration (a plan at s = 0.434): the first segment under the limits at s = 0.371 (the
tail's) cannot turn actuator 1 round before waypoint 1, 0.02 s ahead, and detours for 0.48 s.
The head scales tried start at 1; after a failing one the next is a HEAD_STEP lower, or just
below the bound its samples' torques give where that is closer (``scale_bound``: the head is no
exact time scaling, so an estimate, and a head over it fails without the dense check), and below
HEAD_MIN_SCALE only while failing heads give such a bound, down to HEAD_FLOOR; after HEAD_STALL
such steps, each shorter than a HEAD_STEP and as long as the one before, a HEAD_STEP (the bounds
recede with the scale and guide it no more; it goes on below HEAD_MIN_SCALE). The first head
that passes its dense check is refined by up to HEAD_REFINE bisections towards the failing scale
above, while that is more than HEAD_REFINE_GAP above it. Where no head scale passes with the
jerk unscaled, the search is run again with it paced (``MovingStart.limits_at``): a start from a
plan played slow to meet its torques (scales of 0.002 to 0.01, where the torque limits leave
little room above gravity) keeps that plan's pace, and a head under the full jerk turns its
acceleration round too hard to follow it (``stats["head_jerk"]``). A head slower than the tail
slows the tail to its scale. A moving waypoint 1 takes, of its chain state paced at h times each
of HEAD_PACES (projected onto the limits) and the states the start reaches directly
(``arrivals``), the one from which the two head segments are admissible and shortest together.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from typing import cast

import numpy as np
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.errors import Infeasible, SolverFailed, SolverTimeout, Unreachable
from planner.planners.ruckig.motion import ActuatorMotion, RuckigSegment
from planner.planners.ruckig.segment import (
    Chain,
    KinematicLimits,
    SegmentPlanner,
    State,
    StateBounds,
    arrivals,
)
from planner.planners.ruckig.start import (
    MovingStart,
    Window,
    braking_scale,
    combined,
    torque_windows,
    verify_from_start,
)
from planner.planners.ruckig.torque import (
    Planned,
    ruckig_trajectory,
    scale_bound,
    torque_feasible,
    verify_chain,
)
from planner.problem import PlanProblem
from planner.trajectory import JerkMotion, Trajectory, Verification

__all__ = [
    "HEAD_FLOOR",
    "HEAD_MIN_SCALE",
    "HEAD_PACES",
    "HEAD_REFINE",
    "HEAD_REFINE_GAP",
    "HEAD_RTOL",
    "HEAD_STALL",
    "HEAD_STALL_RATE",
    "HEAD_STEP",
    "HEAD_TRIES",
    "head_feasible",
]

FloatArray = NDArray[np.float64]

HEAD_STEP = 0.7  # the head scales tried: 1, then each this times the one before
HEAD_MIN_SCALE = 0.05  # ... down to this: slower than that, braking first is the answer,
# unless the failing heads' torques bound the scale: then the search goes on, down to
# HEAD_FLOOR (a start from a plan whose torque limits leave little room above gravity keeps
# that plan's pace, scales of 0.002 to 0.01)
HEAD_FLOOR = 1e-4
HEAD_REFINE = 3  # bisections between the first passing head scale and the one above,
HEAD_REFINE_GAP = 1e-2  # while that one is more than this (relative) above: closer, a head's
# duration (as 1/sqrt(h)) would gain under half of it, for a dense check each (measured on
# 1,200 re-plans of benchmarks.replan: 15% of them landed within 0.1-0.5% of the failing scale
# from a failing head's bound and spent 3 passing checks, 8 ms, on 0.05% of the head's time)
HEAD_TRIES = 16  # head scales tried at the most, besides the bisections
HEAD_RTOL = 1e-3  # below a failing head's bound by this (relative), the next scale tried,
# unless HEAD_STALL such steps in a row, each shorter than a HEAD_STEP, each went down no less
# than HEAD_STALL_RATE times the one before: the bounds recede as fast as the scale comes down,
# and the search takes a HEAD_STEP instead (measured on 1,200 re-plans of benchmarks.replan:
# 15% of them lowered an unscaled head by 0.5-1.3% a try, each bound as far below, some for all
# of HEAD_TRIES; a converging search's steps shrink by 0.6-0.7 a try)
HEAD_STALL = 3
HEAD_STALL_RATE = 0.9
# waypoint 1's state in the head at scale h: the chain's paced at h times one of these
HEAD_PACES = (0.7, 0.85, 1.0, 1.2, 1.4, 1.7, 2.0, 2.5, 3.0)


@dataclass(frozen=True)
class _Tail:
    """The chain from waypoint ``cut`` on: its unscaled ``unit`` (None where the head is the
    whole chain), played at ``scale`` with ``check`` its dense check there."""

    cut: int
    unit: ActuatorMotion | None
    scale: float
    check: Verification | None
    steps: int


def head_feasible(
    problem: PlanProblem,
    unit: ActuatorMotion,
    chain: Chain,
    moving: MovingStart,
    deadline: Deadline,
    name: str,
) -> Planned:
    """The chain ``unit`` (unscaled, through ``chain``'s waypoints and states) from the moving
    start, torque-feasible (module docstring; ``stats["head_scale"]``: h); Infeasible naming
    ``start.velocity`` where no head scale down to HEAD_MIN_SCALE (or lower, to a failing
    head's torque bound) holds the limits."""
    tail = _tail(problem, unit, chain, deadline, name)
    try:
        return _head_search(problem, unit, chain, moving, deadline, name, tail, False)
    except Infeasible as unscaled:
        try:
            return _head_search(problem, unit, chain, moving, deadline, name, tail, True)
        except Infeasible:
            raise unscaled from None


def _head_search(
    problem: PlanProblem,
    unit: ActuatorMotion,
    chain: Chain,
    moving: MovingStart,
    deadline: Deadline,
    name: str,
    tail: _Tail,
    paced: bool,
) -> Planned:
    """``head_feasible``'s search of the head scale, the head's jerk limit unscaled or
    ``paced`` (``MovingStart.limits_at``)."""
    failures: list[str] = []  # why each head scale failed
    above: float | None = None  # the lowest head scale that failed
    gaps: list[float] = []  # 1 - next / h of the bound-guided steps in a row
    h, tries = 1.0, 0
    while h >= HEAD_FLOOR and tries < HEAD_TRIES:
        deadline.check(f"ruckig planner (the head of the {name} chain from the start)")
        head, bound = _checked_head(problem, moving, chain, tail, h, name, failures, paced)
        tries += 1
        if head is not None:
            for _ in range(HEAD_REFINE if above is not None else 0):
                assert above is not None
                if above <= h * (1.0 + HEAD_REFINE_GAP):
                    break
                mid = math.sqrt(h * above)
                again, _ = _checked_head(problem, moving, chain, tail, mid, name, [], paced)
                tries += 1
                if again is None:
                    above = mid
                else:
                    h, head = mid, again
            planned = _assembled(problem, unit, tail, head, h, name)
            if planned is not None:
                planned.trajectory.stats.update(
                    head_scale=h, head_tries=tries, head_jerk="paced" if paced else "unscaled"
                )
                return replace(planned, steps=planned.steps + tries)
            failures.append(f"at head scale {h:.3g} the tail slowed to it fails its check")
            bound = None
        # down a step, or to just below the failing head's own bound where that is closer,
        # unless those bounds have stalled; below HEAD_MIN_SCALE only while the failing heads'
        # torques bound the scale
        step = h * HEAD_STEP
        closer = None if bound is None or bound >= h else bound * (1.0 - HEAD_RTOL)
        bounded = closer is not None
        gaps = [*gaps, 1.0 - closer / h] if closer is not None else []
        if _stalled(gaps):
            closer, gaps = None, []
        above, h = h, step if closer is None else max(closer, step * HEAD_STEP)
        if h < HEAD_MIN_SCALE and not bounded:
            break
    raise _too_fast(problem, moving, failures)


def _stalled(gaps: list[float]) -> bool:
    """Whether the bound-guided steps ``gaps`` (each 1 - next scale / scale) have stalled: the
    last HEAD_STALL of them each smaller than a HEAD_STEP and no smaller than HEAD_STALL_RATE
    times the one before, the failing heads' bounds receding as fast as the scale comes down
    (a bound far below its scale is a long step, however the gaps grow)."""
    if len(gaps) < HEAD_STALL:
        return False
    last = gaps[-HEAD_STALL:]
    small = all(gap < 1.0 - HEAD_STEP for gap in last)
    return small and all(b > HEAD_STALL_RATE * a for a, b in itertools.pairwise(last))


def _tail(
    problem: PlanProblem, unit: ActuatorMotion, chain: Chain, deadline: Deadline, name: str
) -> _Tail:
    """The tail of ``unit`` from its cut (2 where waypoint 1 is passed moving, else 1), made
    torque-feasible by playing it slower."""
    _, velocity, acceleration = chain.ends(0)[1]
    passing = any(velocity) or any(acceleration)
    cut = 2 if passing and len(unit.segments) > 1 else 1
    if len(unit.segments) <= cut:
        return _Tail(cut, None, 1.0, None, 0)
    rest = ActuatorMotion(unit.segments[cut:], unit.mech, unit.mode)
    planned = torque_feasible(problem, rest, deadline, name, offset=cut)
    return _Tail(cut, rest, planned.scale, planned.trajectory.verification, planned.steps)


_Head = tuple[tuple[RuckigSegment, ...], Trajectory]  # the head's segments, checked


def _checked_head(
    problem: PlanProblem,
    moving: MovingStart,
    chain: Chain,
    tail: _Tail,
    h: float,
    name: str,
    failures: list[str],
    paced: bool,
) -> tuple[_Head | None, float | None]:
    """The head at scale h (to the tail at the lower of its scale and h) with its passing
    dense check, or None where it fails (why, appended to ``failures``); and the bound on h
    its samples' torques give (``scale_bound``, as if it played slower: an estimate), None
    where there is none. A head whose bound is below h fails without the dense check."""
    limits = moving.limits_at(h, paced)
    window = max(torque_windows(moving, limits))
    if moving.torque_braking and window == 0.0:
        failures.append(
            f"at head scale {h:.3g} the head does not brake the start's acceleration, whose "
            "torque is over a limit"
        )
        return None, braking_scale(moving)
    try:
        head = _head(moving, chain, tail.cut, h, min(tail.scale, h), paced)
        if head is None:
            failures.append(f"at head scale {h:.3g} no admissible head")
            return None, None
        motion = ActuatorMotion(head, problem.mech, problem.mode)
        played = ruckig_trajectory(problem, motion)
        bound = _bound_after(problem, played, window, h, name)
        if bound < h:
            failures.append(f"at head scale {h:.3g} its torques allow {bound:.3g}")
            return None, bound
        check = verify_from_start(played, problem.limits, moving, limits)
    except (Unreachable, Infeasible, SolverFailed) as error:
        if isinstance(error, SolverTimeout):
            raise
        failures.append(f"at head scale {h:.3g}: {error.message}")
        return None, None
    if not check.ok:
        ratio = check.max_torque_ratio
        failures.append(f"at head scale {h:.3g} torque ratios ({ratio[0]:.4g}, {ratio[1]:.4g})")
        return None, None
    return (head, replace(played, verification=check)), bound


def _bound_after(
    problem: PlanProblem, played: Trajectory, window: float, h: float, name: str
) -> float:
    """``scale_bound`` of the head ``played`` at scale h on its torques after the torque
    ``window`` [s] (those during it are the start's: no scale changes them); inf where the
    window is the whole head."""
    if window == 0.0:
        return scale_bound(problem, played, h, name)
    if window >= played.duration:
        return math.inf
    motion = cast(JerkMotion, played.motion)
    after = replace(played, motion=Window(motion, window, played.duration), verification=None)
    return scale_bound(problem, after, h, name)


def _assembled(
    problem: PlanProblem,
    unit: ActuatorMotion,
    tail: _Tail,
    head: _Head,
    h: float,
    name: str,
) -> Planned | None:
    """The checked ``head`` (at scale h) and the tail at the lower of its scale and h as one
    chain with their combined check; None where the tail, slowed further, fails its own."""
    segments, played = head
    assert played.verification is not None
    s = min(tail.scale, h)
    if tail.unit is None:
        return Planned(played, s, tail.steps)
    rest = tail.unit if s == 1.0 else tail.unit.time_scaled(s)
    check = tail.check
    if s != tail.scale or check is None:  # slowed further: checked again
        check = verify_chain(ruckig_trajectory(problem, rest), problem.limits, name, tail.cut)
        if not check.ok:
            return None
    motion = ActuatorMotion((*segments, *rest.segments), unit.mech, unit.mode)
    whole = replace(
        ruckig_trajectory(problem, motion), verification=combined(played.verification, check)
    )
    return Planned(whole, s, tail.steps)


def _head(
    moving: MovingStart, chain: Chain, cut: int, h: float, s: float, paced_jerk: bool
) -> tuple[RuckigSegment, ...] | None:
    """The head's segments at scale h (its jerk limit paced or not, ``paced_jerk``) to
    waypoint ``cut``'s state paced at s, or None where none is admissible."""
    limits = moving.limits_at(h, paced_jerk)
    end = _paced(chain.ends(cut - 1)[1], s)
    if cut == 1:
        first = _plan(moving.state, end, limits, True)
        return None if first is None else (first,)
    waypoint1 = chain.ends(0)[1]
    bounds = StateBounds(limits, 3)
    paced = [
        _projected(_paced(waypoint1, pace), bounds)
        for pace in sorted({min(1.0, h * f) for f in HEAD_PACES})
    ]
    reached = arrivals(moving.state, waypoint1[0], bounds)
    direct = [(waypoint1[0], list(v), list(a)) for v, a in reached]
    best: tuple[float, RuckigSegment, RuckigSegment] | None = None
    for between in paced + direct:
        first = _plan(moving.state, between, limits, True)
        second = None if first is None else _plan(between, end, limits, False)
        if first is not None and second is not None:
            total = first.duration + second.duration
            if best is None or total < best[0]:
                best = (total, first, second)
    return None if best is None else (best[1], best[2])


def _plan(
    start: State, target: State, limits: KinematicLimits, first: bool
) -> RuckigSegment | None:
    """The segment from ``start`` to ``target`` under ``limits``, None where it is not
    admissible (the chain's first may brake first and leave its waypoints' range)."""
    planner = SegmentPlanner(limits, limits if first else None)
    trajectory = planner.plan(start, target, keep=True, first=first)
    return None if trajectory is None else RuckigSegment.from_ruckig(trajectory)


def _paced(state: State, s: float) -> State:
    """A waypoint state of the unscaled chain as the chain played at scale s has it: velocity
    times sqrt(s), acceleration times s."""
    position, velocity, acceleration = state
    r = math.sqrt(s)
    return position, [v * r for v in velocity], [a * s for a in acceleration]


def _projected(state: State, bounds: StateBounds) -> State:
    """``state`` as an admissible interior waypoint state of ``bounds`` (``project``)."""
    position, velocity, acceleration = state
    (v0, a0), (v1, a1) = (bounds.project(1, i, velocity[i], acceleration[i]) for i in (0, 1))
    return position, [v0, v1], [a0, a1]


def _too_fast(problem: PlanProblem, moving: MovingStart, failures: list[str]) -> Infeasible:
    """The error where no head scale held the limits."""
    limit = ", ".join(f"{x:.4g}" for x in problem.limits.torque)
    last = failures[-1] if failures else "none planned"
    return Infeasible(
        f"no chain from the start holds the torque limits ({limit}) N m with its first "
        f"segments under kinematic limits scaled by factors down to {HEAD_MIN_SCALE:g} "
        f"(last: {last})",
        field="start.velocity",
    )
