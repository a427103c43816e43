"""The pass-through chain's waypoint states: a local search from the reference chain.

Why it is built as it is (measured on eq. 30's 73 waypoints, velocity 2 rad/s, acceleration
20 rad/s^2, jerk 200 rad/s^3; a ruckig segment costs about 10 us from Python, its
admissibility checks included, so the number of segments planned is the cost):

- The chain is stiff: with both end states prescribed, a short segment's duration lies in a
  narrow window, so a waypoint's state can change only as far as its neighbours' allow. Steps
  in one actuator's velocity or acceleration alone (a pattern search from steps of half a
  limit) creep forward: 104,816 segments for a 1.3668 s chain, 8.6% faster than the
  dynamic-programming chain's 1.4947 s, and still far from converged.
- The direction that does move is the reference's own one, a local time scaling: velocity
  times f and acceleration times f^2 at one waypoint (both actuators), the state of the same
  motion played f times faster there. Sweeps of that one variable reach 1.3805 s (1% above
  the pattern search's 1.3668 s) in about 12,000 segments; block moves (2 to 16 waypoints
  scaled together) and a dynamic programme over scaled states do no better. A slower f
  (1 - step) is kept in none of 1,576 tries, so the sweeps only speed up, and cost half as
  much.
- The per-actuator pattern search then polishes what scaling cannot (an actuator that keeps
  still, accelerations the reference got wrong), after the scaling sweeps and, separately,
  from the dynamic-programming chain: on few waypoints that one finds the better chain (the
  seeded 3-6 waypoint problems of the tests: up to 2% faster), on many it gets no budget.
- Both share one budget, SEARCH_SEGMENTS + SEARCH_SEGMENTS_PER_WAYPOINT per waypoint, planned
  after the dynamic programme (checked before each scaling sweep and before each waypoint of
  a per-actuator sweep); a scaling step that failed is not retried until its neighbourhood
  changes, and a step whose arriving segment, plus the leaving one's lower bound, cannot gain
  does not plan the leaving segment (the arriving segment is the one a faster state breaks:
  2,732 of 2,819 failures on eq. 30). The second walk (the polish from the
  dynamic-programming chain) runs on few waypoints only (FEW_WAYPOINTS); on more, the
  scaled walk takes the whole budget anyway.
- A polish sweep that gains less than SEARCH_RTOL in its first SEARCH_PROBE_SEGMENTS segments
  ends the polish (the predicted gain is small), so that a plan through eq. 30 takes at most
  100 ms. There the scaling sweeps alone reach 1.3789 s in 3,835 segments, and a polish run
  to the budget gains 0.4% for 5,600 more, its first two sweeps (570 segments each) nothing;
  elsewhere the polish pays: on a 20-waypoint problem its first sweep (194 segments) gains 5%,
  10% in all. With the stop, eq. 30 plans 4,660 segments (425 of them the dynamic programme,
  which on more than FEW_WAYPOINTS tries 3 slowed states, not 7: the same chain on eq. 30),
  1.3789 s kinematic and 1.5943 s under 2.5 N m, 0.40% above the search without the stop and
  with 7 slowed states (11,685 segments, 2,047 of them the dynamic programme: 1.3734 s and
  1.5880 s, 197 ms a plan). A fixed smaller budget instead (2,700 + 15 a waypoint, the same
  on eq. 30) leaves 20- to 37-waypoint problems up to 17% slower; with the stop they are
  within 0.6% of the search without it (some faster), with 10-20% fewer segments; 300
  segments leave eq. 30's every 2nd waypoint 1.2% slower. Budget against durations on eq. 30
  (kinematic, 2.5 N m): 3,450 segments: 1.3934, 1.5896 s; 3,962: 1.3831, 1.5902 s; 4,260:
  1.3789, 1.5943 s. Measured and not used: a per-waypoint scaling step (doubling on success)
  is slower at first (1.3967 s at 6,052 segments) and, run long, kinematically faster
  (1.3511 s) but slower under torque limits (1.627 s: a faster chain can need more slowing);
  alternate sweep directions (1.3778 s at 4,414), retrying a waypoint right after a success
  (1.3879 s at 4,524), chord lengths in the 4-, 8- or max-norm for the reference (1.49 to
  2.18 s), the dynamic programme over reference or rest alone (eq. 30's every 4th waypoint
  11% slower). On the tests' 3-6 waypoint problems the stop changes no
  duration. A segment costs ~10 us from Python (ruckig's calculate 4 us; ``SegmentPlanner``).

Every step is kept only when it shortens the two segments it touches, so the chains found are
never slower than the dynamic-programming chain they start from (which is never slower than
stopping). The search minimises the kinematic duration only; torque limits come after.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.planners.ruckig.reference import (
    FEW_WAYPOINTS,
    best_candidates,
    candidates,
    reference_states,
)
from planner.planners.ruckig.segment import (
    REST,
    Candidate,
    Chain,
    KinematicLimits,
    SegmentPlanner,
    StateBounds,
    WaypointStates,
    arrivals,
    shortest_durations,
)

__all__ = [
    "SCALING_MIN_STEP",
    "SCALING_RTOL",
    "SCALING_START_STEP",
    "SEARCH_GAIN",
    "SEARCH_MAX_SWEEPS",
    "SEARCH_MIN_STEP",
    "SEARCH_PROBE_SEGMENTS",
    "SEARCH_RTOL",
    "SEARCH_SEGMENTS",
    "SEARCH_SEGMENTS_PER_WAYPOINT",
    "SEARCH_START_STEP",
    "SEARCH_WINDOW",
    "Search",
    "pass_through_states",
]

FloatArray = NDArray[np.float64]

SCALING_START_STEP = 0.01  # first relative step of a waypoint's time scaling f = 1 + step
SCALING_MIN_STEP = 1e-3  # the scaling sweeps end when their step falls below this
SCALING_RTOL = 1e-3  # a scaling sweep that shortens the chain less than this halves the step
SEARCH_START_STEP = 0.5  # largest per-actuator step, as a fraction of each limit
SEARCH_MIN_STEP = 1e-6  # a variable's step below this fraction of its limit: it is done
SEARCH_RTOL = 1e-3  # the per-actuator sweeps stop when SEARCH_WINDOW shorten it less than this
SEARCH_WINDOW = 10  # sweeps over which the per-actuator search's progress is judged
SEARCH_MAX_SWEEPS = 200  # sweeps over all waypoints at the most (both kinds together)
SEARCH_SEGMENTS = 4000  # ruckig segments the search may plan, besides the next
SEARCH_SEGMENTS_PER_WAYPOINT = 75  # ... ruckig segments per waypoint
SEARCH_PROBE_SEGMENTS = 400  # a per-actuator sweep that gains < SEARCH_RTOL in these: the end
SEARCH_GAIN = 1e-12  # [s] a step is kept when it shortens its two segments by more than this


@dataclass(frozen=True)
class Search:
    """The chains found: ``states`` of each, the kinematically fastest first. Under torque
    limits another may end faster (a faster chain may need more slowing), so each is a
    candidate for the torque scaling."""

    states: tuple[WaypointStates, ...]
    durations: tuple[float, ...]  # [s] of each chain, unscaled
    reference_duration: float  # [s] of the dynamic-programming chain
    sweeps: int


class _Walk:
    """The chain being improved: its states (changed in place) and segment durations [s]."""

    def __init__(
        self, theta: FloatArray, states: WaypointStates, cost: list[float], bounds: StateBounds
    ) -> None:
        self.chain = Chain(theta, states)
        self.cost = cost
        self.bounds = bounds
        # [s] no segment k is shorter than its largest actuator move at full velocity
        self.shortest: list[float] = shortest_durations(theta, bounds)

    def total(self) -> float:
        return float(sum(self.cost))

    def attempt(self, planner: SegmentPlanner, k: int, v: list[float], a: list[float]) -> bool:
        """Set waypoint k to (v, a) per actuator, projected onto the admissible states; keep it
        if its two segments get shorter, else restore. Whether it was kept."""
        # plain scalar code: the search makes thousands of these steps
        chain, cost, project = self.chain, self.cost, self.bounds.project
        v0, a0 = chain.velocity[k], chain.acceleration[k]
        v1, a1 = project(k, 0, v[0], a[0])
        v2, a2 = project(k, 1, v[1], a[1])
        if v1 == v0[0] and v2 == v0[1] and a1 == a0[0] and a2 == a0[1]:
            return False
        chain.velocity[k], chain.acceleration[k] = [v1, v2], [a1, a2]
        target = cost[k - 1] + cost[k] - SEARCH_GAIN  # [s] the two segments must beat this
        # The arriving segment first: it is the one a faster state breaks (on eq. 30, 2,732
        # of 2,819 failures); when it alone, plus the leaving segment's bound, cannot beat
        # the target, the leaving segment is not planned.
        duration = planner.duration
        before = duration(*chain.ends(k - 1), k == 1)
        if before + self.shortest[k] < target:
            after = duration(*chain.ends(k))
            if before + after < target:
                cost[k - 1], cost[k] = before, after
                return True
        chain.velocity[k], chain.acceleration[k] = v0, a0
        return False


@dataclass(frozen=True)
class _Budget:
    """What the search may spend: up to ``segments`` ruckig segments planned in all
    (``SegmentPlanner.calls``). Only that count ends the search, so that its answer is the same
    on any machine and under any load; the plan's ``deadline`` can only raise SolverTimeout."""

    deadline: Deadline
    segments: int

    def left(self, planner: SegmentPlanner) -> bool:
        self.deadline.check("ruckig planner (searching the pass-through states)")
        return planner.calls < self.segments


def _scaling_sweeps(walk: _Walk, planner: SegmentPlanner, budget: _Budget) -> int:
    """Sweeps of one move per interior waypoint, its state played faster, (f v, f^2 a) with
    f = 1 + step; the step halves after a sweep that gains less than SCALING_RTOL."""
    count = len(walk.cost) + 1
    step, sweeps = SCALING_START_STEP, 0
    # A step's outcome depends only on the step and the states of waypoints k - 1, k, k + 1:
    # one that failed is not planned again until one of them changed (on eq. 30 that skips
    # 1,187 of 3,195 scaling steps, the result unchanged).
    changes = [0] * count  # times each waypoint's state changed
    failed: dict[int, tuple[float, int, int, int]] = {}  # [k] the last failure's step, changes
    while step >= SCALING_MIN_STEP and sweeps < SEARCH_MAX_SWEEPS and budget.left(planner):
        sweeps += 1
        before = walk.total()
        f = 1.0 + step
        for k in range(1, count - 1):
            key = (step, changes[k - 1], changes[k], changes[k + 1])
            if failed.get(k) == key:
                continue
            (v0, v1), (a0, a1) = walk.chain.velocity[k], walk.chain.acceleration[k]
            if walk.attempt(planner, k, [v0 * f, v1 * f], [a0 * f * f, a1 * f * f]):
                changes[k] += 1
            else:
                failed[k] = key
        if before - walk.total() < SCALING_RTOL * before:
            step /= 2
    return sweeps


def _actuator_sweeps(
    walk: _Walk, planner: SegmentPlanner, limits: KinematicLimits, budget: _Budget
) -> int:
    """A pattern search: a step up or down in one actuator's velocity or acceleration at one
    waypoint; each step doubles (up to SEARCH_START_STEP) after a success and halves after a
    failure, down to SEARCH_MIN_STEP; until SEARCH_WINDOW sweeps gain less than SEARCH_RTOL, or
    a sweep gains less than that in its first SEARCH_PROBE_SEGMENTS segments."""
    count = len(walk.cost) + 1
    scale = (limits.velocity.tolist(), limits.acceleration.tolist())  # [variable][actuator]
    steps = [[[SEARCH_START_STEP] * 2 for _ in range(2)] for _ in range(count)]  # [k][i][var]
    sweeps = 0
    totals = [walk.total()]  # after each sweep [s]
    while sweeps < SEARCH_MAX_SWEEPS and budget.left(planner):
        sweeps += 1
        active = False
        start_calls, start_total = planner.calls, walk.total()
        for k in range(1, count - 1):
            if planner.calls >= budget.segments:  # a sweep of eq. 30 plans ~570 segments
                break
            if planner.calls - start_calls >= SEARCH_PROBE_SEGMENTS:  # a gain predicted small
                if start_total - walk.total() < SEARCH_RTOL * start_total:
                    return sweeps
            for i in range(2):
                for var in range(2):
                    step = steps[k][i][var]
                    if step < SEARCH_MIN_STEP:
                        continue
                    active = True
                    for sign in (1.0, -1.0):
                        v, a = list(walk.chain.velocity[k]), list(walk.chain.acceleration[k])
                        (v if var == 0 else a)[i] += sign * step * scale[var][i]
                        if walk.attempt(planner, k, v, a):
                            steps[k][i][var] = min(2.0 * step, SEARCH_START_STEP)
                            break
                    else:
                        steps[k][i][var] = step / 2
        totals.append(walk.total())
        if not active:
            break
        if len(totals) > SEARCH_WINDOW:
            window = totals[-SEARCH_WINDOW - 1]
            if window - totals[-1] < SEARCH_RTOL * window:
                break
    return sweeps


def pass_through_states(
    theta: FloatArray,
    limits: KinematicLimits,
    planner: SegmentPlanner,
    deadline: Deadline,
    first: Candidate = REST,
) -> Search:
    """The fastest admissible waypoint states found (docs/ruckig.md, steps 1 to 3): from the
    dynamic-programming chain, (a) scaling sweeps then per-actuator sweeps, and (b) per-actuator
    sweeps alone, in that order under one budget. Waypoint 0 keeps the velocity and
    acceleration ``first`` (the start's; rest by default)."""
    bounds = StateBounds(limits, len(theta), first)
    options = candidates(reference_states(theta, limits, first), bounds)
    if bounds.moving:  # and the states a moving start reaches waypoint 1 in directly
        leaving = (theta[0].tolist(), list(first[0]), list(first[1]))
        options[1] += [
            c for c in arrivals(leaving, theta[1].tolist(), bounds) if c not in options[1]
        ]
    start, cost = best_candidates(theta, options, planner, deadline)
    reference_duration = float(sum(cost))
    budget = _Budget(
        deadline, planner.calls + SEARCH_SEGMENTS + SEARCH_SEGMENTS_PER_WAYPOINT * len(theta)
    )
    scaled = _Walk(theta, start, list(cost), bounds)
    sweeps = _scaling_sweeps(scaled, planner, budget)
    sweeps += _actuator_sweeps(scaled, planner, limits, budget)
    plain = _Walk(theta, start, list(cost), bounds)
    plain_sweeps = 0  # on many waypoints the scaled walk wins (and takes the budget)
    if len(theta) <= FEW_WAYPOINTS:
        plain_sweeps = _actuator_sweeps(plain, planner, limits, budget)
    walks = [scaled, plain] if plain_sweeps else [scaled]  # an unsearched chain is the start
    walks.sort(key=lambda walk: walk.total())  # stable: scaled first on a tie
    return Search(
        tuple(walk.chain.states() for walk in walks),
        tuple(walk.total() for walk in walks),
        reference_duration,
        sweeps + plain_sweeps,
    )
