"""One ruckig segment between two waypoint states, and whether the chain may use it.

Ruckig (free edition) plans a segment from a current to a target state (position, velocity,
acceleration of each actuator) in minimum time under per-actuator velocity, acceleration and
jerk limits, both actuators arriving together. A segment is admissible (docs/ruckig.md) when it
makes no detour, ends on its target and needs no brake pre-trajectory; the first segment from a
moving start only needs to end on its target (docs/ruckig.md, "From a moving start").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ruckig import InputParameter, Result, Ruckig, RuckigError
from ruckig import Trajectory as RuckigTrajectory

from planner.errors import InvalidInput, SolverFailed
from planner.trajectory import Limits

__all__ = [
    "ARRIVAL_SPREAD",
    "ARRIVAL_TIMES",
    "LIMIT_MARGIN",
    "OVERSHOOT",
    "POSITION_TOL",
    "REST",
    "RETARGETS",
    "START_JERK_MARGIN",
    "Candidate",
    "Chain",
    "KinematicLimits",
    "SegmentPlanner",
    "State",
    "StateBounds",
    "WaypointStates",
    "arrivals",
    "kinematic_limits",
    "plan_chain",
    "shortest_durations",
]

FloatArray = NDArray[np.float64]

POSITION_TOL = 1e-12  # [rad] a segment ends this close to its target
OVERSHOOT = 0.05  # an actuator may pass its waypoints' range by this times the segment's move
# Waypoint states and the reference motion keep this fraction of each limit inside it: on a
# limit ruckig's profile degenerates (phases of zero length) and round-off in the last bit
# decides whether it finds the short profile or a detour (docs/ruckig.md, "Round-off"); far
# above its precisions (1e-8 rad/s, 1e-10 rad/s^2), about 1 ppm of a duration
LIMIT_MARGIN = 1e-6
RETARGETS = 3  # re-plans of a first segment from a moving start that misses its target
ARRIVAL_TIMES = np.geomspace(1e-4, 10.0, 2400)  # [s] arcs tried from a moving start (0.5% apart)
ARRIVAL_SPREAD = (1.2, 1.5)  # ... and besides the fastest, those nearest these times as long
# The first segment from a moving start is planned with the jerk limit this much (relative)
# higher: a start on a jerk-limited arc of the limits it is planned under (a bang phase of
# the plan it came from) and a target on the same arc make ruckig's profile degenerate (its
# other phases of zero length), and it finds a detour instead (0.577 s for 0.050 s on eq.
# 30's every 4th waypoint); far inside the check's LIMIT_TOLERANCE (1e-6)
START_JERK_MARGIN = 1e-9
_WORKING = Result.Working


@dataclass(frozen=True)
class KinematicLimits:
    """Per-actuator limits given to ruckig: velocity [rad/s], acceleration [rad/s^2] and jerk
    [rad/s^3], each (2,)."""

    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray

    def scaled(self, s: float) -> KinematicLimits:
        """The limits of the same motion played 1/sqrt(s) times slower."""
        return KinematicLimits(self.velocity * s**0.5, self.acceleration * s, self.jerk * s**1.5)

    def as_stats(self) -> dict[str, list[float]]:
        return {
            "velocity": self.velocity.tolist(),
            "acceleration": self.acceleration.tolist(),
            "jerk": self.jerk.tolist(),
        }


def kinematic_limits(limits: Limits) -> KinematicLimits:
    """The ruckig limits of ``limits``; acceleration and jerk are required (InvalidInput)."""
    for name in ("acceleration", "jerk"):
        if getattr(limits, name) is None:
            raise InvalidInput(
                f"method 'ruckig' needs limits.{name} (two values > 0, one per actuator)",
                field=f"limits.{name}",
            )
    assert limits.acceleration is not None and limits.jerk is not None
    return KinematicLimits(
        np.asarray(limits.velocity, dtype=float),
        np.asarray(limits.acceleration, dtype=float),
        np.asarray(limits.jerk, dtype=float),
    )


@dataclass(frozen=True)
class WaypointStates:
    """Actuator velocity [rad/s] and acceleration [rad/s^2] at each waypoint, each (K, 2)."""

    velocity: FloatArray
    acceleration: FloatArray

    @staticmethod
    def rest(count: int, start: Candidate | None = None) -> WaypointStates:
        """Rest at every waypoint after the first, which has ``start``'s state (default rest)."""
        velocity, acceleration = np.zeros((count, 2)), np.zeros((count, 2))
        if start is not None:
            velocity[0], acceleration[0] = start
        return WaypointStates(velocity, acceleration)


State = tuple[list[float], list[float], list[float]]  # position, velocity, acceleration, each (2,)
Candidate = tuple[tuple[float, float], tuple[float, float]]  # (velocity, acceleration) pair
REST: Candidate = ((0.0, 0.0), (0.0, 0.0))


def _ruckig_input(limits: KinematicLimits, jerk_margin: float = 0.0) -> Any:
    """A 2-DoF ruckig InputParameter with ``limits``, the jerk limit ``jerk_margin`` higher."""
    inp = InputParameter(2)
    inp.max_velocity = limits.velocity.tolist()
    inp.max_acceleration = limits.acceleration.tolist()
    inp.max_jerk = (limits.jerk * (1.0 + jerk_margin)).tolist()
    return inp


class SegmentPlanner:
    """One ruckig instance planning segments under fixed kinematic limits. ``first_limits``:
    the chain leaves a moving start, and its first segment (``plan``'s ``first``) is planned
    under these, with the jerk limit START_JERK_MARGIN higher, else exactly."""

    def __init__(
        self, limits: KinematicLimits, first_limits: KinematicLimits | None = None
    ) -> None:
        self.limits = limits
        self.moving_start = first_limits is not None
        self.otg = Ruckig(2)
        self.inp = _ruckig_input(limits)
        self.first_inputs: tuple[Any, ...] = ()
        if first_limits is not None:
            margin = _ruckig_input(first_limits, START_JERK_MARGIN)
            self.first_inputs = (margin, _ruckig_input(first_limits))
        self.scratch = RuckigTrajectory(2)
        self.calls = 0  # segments planned

    def plan(
        self, start: State, target: State, keep: bool = False, first: bool = False
    ) -> Any | None:
        """The ruckig trajectory from ``start`` to ``target``, or None if it is not admissible
        (it detours, misses its target or needs a brake pre-trajectory: docs/ruckig.md). The
        ``first`` segment of a chain from a moving start may brake first and leave its
        waypoints' range (it carries the start's momentum): it need only end on its target.

        The search plans thousands of these, so the checks are plain scalar code, cheapest
        and most often failing first (on eq. 30 every rejection is a detour): 13.1 us a
        segment, ruckig's calculate 3.9 of it, became 10.4 us."""
        self.calls += 1
        if first and self.moving_start:
            return self._first(start, target, keep)
        inp = self.inp
        p0, inp.current_velocity, inp.current_acceleration = start
        p1, inp.target_velocity, inp.target_acceleration = target
        inp.current_position, inp.target_position = p0, p1
        trajectory = RuckigTrajectory(2) if keep else self.scratch
        try:
            if self.otg.calculate(inp, trajectory) != _WORKING:
                return None
        except RuckigError:
            return None
        a0, a1 = p0
        b0, b1 = p1
        d0, d1 = b0 - a0, b1 - a1
        slack = POSITION_TOL + OVERSHOOT * max(abs(d0), abs(d1))
        e0, e1 = trajectory.position_extrema
        if d0 >= 0.0:
            if e0.min < a0 - slack or e0.max > b0 + slack:
                return None
        elif e0.min < b0 - slack or e0.max > a0 + slack:
            return None
        if d1 >= 0.0:
            if e1.min < a1 - slack or e1.max > b1 + slack:
                return None
        elif e1.min < b1 - slack or e1.max > a1 + slack:
            return None
        return self._ends_on_target(trajectory, b0, b1, False)

    def _first(self, start: State, target: State, keep: bool) -> Any | None:
        """The first segment from a moving start: under ``first_inputs`` in turn (the jerk
        limit START_JERK_MARGIN higher, then exactly: on a near-degenerate profile the first
        can miss its target by 2e-11 rad, whichever way it is aimed), the first that ends on
        its target (``_aimed``); it may brake first and leave its waypoints' range."""
        b0, b1 = target[0]
        for inp in self.first_inputs:
            p0, inp.current_velocity, inp.current_acceleration = start
            p1, inp.target_velocity, inp.target_acceleration = target
            inp.current_position, inp.target_position = p0, p1
            trajectory = RuckigTrajectory(2) if keep else self.scratch
            try:
                if self.otg.calculate(inp, trajectory) != _WORKING:
                    continue
            except (RuckigError, ValueError):  # ValueError: a code the Result enum lacks
                continue
            found = self._ends_on_target(self._aimed(inp, trajectory, b0, b1), b0, b1, True)
            if found is not None:
                return found
        return None

    def _aimed(self, inp: Any, trajectory: Any, b0: float, b1: float) -> Any:
        """``trajectory`` planned again, at most RETARGETS times, to a target moved by its
        miss, until it ends within POSITION_TOL of (b0, b1) [rad]. From a moving start
        ruckig's end can miss by up to its precision, 1e-8 rad (4 of 2,000 random starts by
        more than POSITION_TOL); one such step brought each of those within it."""
        for _ in range(RETARGETS):
            end = trajectory.at_time(trajectory.duration)[0]
            m0, m1 = end[0] - b0, end[1] - b1
            if abs(m0) <= POSITION_TOL and abs(m1) <= POSITION_TOL:
                break
            aim = inp.target_position
            inp.target_position = [aim[0] - m0, aim[1] - m1]
            try:
                if self.otg.calculate(inp, trajectory) != _WORKING:
                    break
            except (RuckigError, ValueError):
                break
        return trajectory

    @staticmethod
    def _ends_on_target(trajectory: Any, b0: float, b1: float, brake: bool) -> Any | None:
        """``trajectory`` if it ends within POSITION_TOL of (b0, b1) [rad] with no accel
        post-trajectory, and no brake pre-trajectory unless ``brake``; else None."""
        end = trajectory.at_time(trajectory.duration)[0]
        if abs(end[0] - b0) > POSITION_TOL or abs(end[1] - b1) > POSITION_TOL:
            return None
        for profile in trajectory.profiles[0]:  # brake before, accel after
            if (profile.brake.duration > 0 and not brake) or profile.accel.duration > 0:
                return None
        return trajectory

    def duration(self, start: State, target: State, first: bool = False) -> float:
        """The segment's duration [s], inf if it is not admissible."""
        trajectory = self.plan(start, target, first=first)
        return math.inf if trajectory is None else float(trajectory.duration)


class Chain:
    """Waypoints and their states as plain lists (ruckig reads lists fastest)."""

    def __init__(self, theta: FloatArray, states: WaypointStates) -> None:
        self.theta: list[list[float]] = theta.tolist()
        self.velocity: list[list[float]] = states.velocity.tolist()
        self.acceleration: list[list[float]] = states.acceleration.tolist()

    def ends(self, k: int) -> tuple[State, State]:
        """Start and target state of segment k."""
        return (
            (self.theta[k], self.velocity[k], self.acceleration[k]),
            (self.theta[k + 1], self.velocity[k + 1], self.acceleration[k + 1]),
        )

    def states(self) -> WaypointStates:
        return WaypointStates(np.array(self.velocity), np.array(self.acceleration))


class StateBounds:
    """Admissible waypoint states: the start's at the first waypoint (rest, or the measured
    start's velocity and acceleration), rest at the last, within the limits in between, and
    ``|v| + a^2 / (2 jerk) <= velocity`` (else ruckig must brake first); velocity and
    acceleration LIMIT_MARGIN inside their limits, so that no state lies on one."""

    def __init__(self, limits: KinematicLimits, count: int, start: Candidate = REST) -> None:
        self.count = count  # waypoints
        self.start = start  # (velocity, acceleration) at waypoint 0, fixed
        self.moving = start != REST
        self.velocity: list[float] = limits.velocity.tolist()  # [rad/s] per actuator
        self.jerk: list[float] = limits.jerk.tolist()  # [rad/s^3]
        inside = 1.0 - LIMIT_MARGIN
        self.state_velocity: list[float] = (limits.velocity * inside).tolist()  # [rad/s]
        self.state_acceleration: list[float] = (limits.acceleration * inside).tolist()  # [rad/s^2]

    def project(self, k: int, i: int, v: float, a: float) -> tuple[float, float]:
        """The admissible (v, a) nearest to (v, a) at waypoint k for actuator i (plain float
        arithmetic: the search calls this twice per step)."""
        if k == 0:
            return self.start[0][i], self.start[1][i]
        if k == self.count - 1:
            return 0.0, 0.0
        vmax = self.state_velocity[i]
        v = vmax if v > vmax else -vmax if v < -vmax else v
        room = 2.0 * self.jerk[i] * (vmax - abs(v))
        cap = min(self.state_acceleration[i], math.sqrt(room) if room > 0.0 else 0.0)
        a = cap if a > cap else -cap if a < -cap else a
        return float(v), float(a)


def arrivals(start: State, position: list[float], bounds: StateBounds) -> list[Candidate]:
    """Admissible states at waypoint 1 (at ``position`` [rad]) that a moving start reaches
    directly: the ends of arcs of constant jerk within the jerk limit, one per actuator, all of
    ARRIVAL_TIMES long, that arrive there together, keeping the velocity limit on the way; of
    those that end in an admissible state, the fastest and the ones nearest ARRIVAL_SPREAD
    times as long (at most 1 + len(ARRIVAL_SPREAD)).

    A start taken from a time-optimal plan often rides a limit (its jerk on the jerk limit, in
    a bang phase of the profile): then waypoint 1 is reached quickly only in states on a thin
    set, the plan's own among them, and from almost all others the first segment must turn
    round (on eq. 30's every 4th waypoint, from its plan's state at 77% of its duration, 0.577
    s where the plan took 0.050 s); the reference's states miss that set, these lie in it."""
    p0, v0, a0 = (np.asarray(x, dtype=float) for x in start)
    t = ARRIVAL_TIMES[:, None]
    jerk = 6.0 * (np.asarray(position, dtype=float) - p0 - v0 * t - a0 * t * t / 2) / t**3
    v, a = v0 + a0 * t + jerk * t * t / 2, a0 + jerk * t
    vmax, amax, jmax = (
        np.asarray(x) for x in (bounds.state_velocity, bounds.state_acceleration, bounds.jerk)
    )
    turn = np.divide(-a0, jerk, out=np.full_like(jerk, -1.0), where=jerk != 0)  # [s] v extremum
    on_way = np.where((turn > 0) & (turn < t), np.abs(v0 + a0 * turn + jerk * turn * turn / 2), 0.0)
    held = (np.abs(jerk) <= jmax) & (np.abs(a) <= amax) & (np.abs(v) + a * a / (2 * jmax) <= vmax)
    found = np.flatnonzero(np.all(held & (on_way <= vmax) & (np.abs(a0) <= amax), axis=1))
    if not found.size:
        return []
    fastest = ARRIVAL_TIMES[found[0]]
    picks = {int(found[0])}
    for spread in ARRIVAL_SPREAD:
        picks.add(int(found[np.argmin(np.abs(ARRIVAL_TIMES[found] - spread * fastest))]))
    return [
        ((float(v[n, 0]), float(v[n, 1])), (float(a[n, 0]), float(a[n, 1]))) for n in sorted(picks)
    ]


def shortest_durations(theta: FloatArray, bounds: StateBounds) -> list[float]:
    """A lower bound [s] on each segment's duration, whatever its end states: its largest
    actuator move at full velocity; (K - 1,) for theta (K, 2) [rad]. From a moving start, 0
    for the first (its start may be above the velocity limit)."""
    moves = np.abs(np.diff(theta, axis=0)) / np.asarray(bounds.velocity)
    shortest = [float(x) for x in np.max(moves, axis=1)]
    if bounds.moving:
        shortest[0] = 0.0
    return shortest


def plan_chain(planner: SegmentPlanner, theta: FloatArray, states: WaypointStates) -> list[Any]:
    """The ruckig trajectories of the segments through theta (K, 2) [rad] with ``states`` at
    the waypoints, (K - 1,); SolverFailed naming the first segment that is not admissible."""
    chain = Chain(theta, states)
    out = []
    for k in range(len(theta) - 1):
        trajectory = planner.plan(*chain.ends(k), keep=True, first=k == 0)
        if trajectory is None:
            raise SolverFailed(
                f"ruckig planner: segment {k} (waypoint {k} to {k + 1}) is not admissible",
                field="waypoints",
                index=k,
            )
        out.append(trajectory)
    return out
