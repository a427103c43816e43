"""One ruckig segment between two waypoint states, and whether the chain may use it.

Ruckig (free edition) plans a segment from a current to a target state (position, velocity,
acceleration of each actuator) in minimum time under per-actuator velocity, acceleration and
jerk limits, both actuators arriving together. A segment is admissible (docs/ruckig.md) when it
makes no detour, ends on its target and needs no brake pre-trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ruckig import InputParameter, Result, Ruckig, RuckigError
from ruckig import Trajectory as RuckigTrajectory

from planner.errors import InvalidInput
from planner.trajectory import Limits

__all__ = [
    "LIMIT_MARGIN",
    "OVERSHOOT",
    "POSITION_TOL",
    "Candidate",
    "Chain",
    "KinematicLimits",
    "SegmentPlanner",
    "State",
    "StateBounds",
    "WaypointStates",
    "kinematic_limits",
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
    def rest(count: int) -> WaypointStates:
        return WaypointStates(np.zeros((count, 2)), np.zeros((count, 2)))


State = tuple[list[float], list[float], list[float]]  # position, velocity, acceleration, each (2,)
Candidate = tuple[tuple[float, float], tuple[float, float]]  # (velocity, acceleration) pair


class SegmentPlanner:
    """One ruckig instance planning segments under fixed kinematic limits."""

    def __init__(self, limits: KinematicLimits) -> None:
        self.limits = limits
        self.otg = Ruckig(2)
        self.inp = InputParameter(2)
        self.inp.max_velocity = limits.velocity.tolist()
        self.inp.max_acceleration = limits.acceleration.tolist()
        self.inp.max_jerk = limits.jerk.tolist()
        self.scratch = RuckigTrajectory(2)
        self.calls = 0  # segments planned

    def plan(self, start: State, target: State, keep: bool = False) -> Any | None:
        """The ruckig trajectory from ``start`` to ``target``, or None if it is not admissible
        (it detours, misses its target or needs a brake pre-trajectory: docs/ruckig.md).

        The search plans thousands of these, so the checks are plain scalar code, cheapest
        and most often failing first (on eq. 30 every rejection is a detour): 13.1 us a
        segment, ruckig's calculate 3.9 of it, became 10.4 us."""
        self.calls += 1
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
        end = trajectory.at_time(trajectory.duration)[0]
        if abs(end[0] - b0) > POSITION_TOL or abs(end[1] - b1) > POSITION_TOL:
            return None
        for profile in trajectory.profiles[0]:  # brake before, accel after: none allowed
            if profile.brake.duration > 0 or profile.accel.duration > 0:
                return None
        return trajectory

    def duration(self, start: State, target: State) -> float:
        """The segment's duration [s], inf if it is not admissible."""
        trajectory = self.plan(start, target)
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
    """Admissible waypoint states: rest at both ends, within the limits in between, and
    ``|v| + a^2 / (2 jerk) <= velocity`` (else ruckig must brake first); velocity and
    acceleration LIMIT_MARGIN inside their limits, so that no state lies on one."""

    def __init__(self, limits: KinematicLimits, count: int) -> None:
        self.count = count  # waypoints
        self.velocity: list[float] = limits.velocity.tolist()  # [rad/s] per actuator
        self.jerk: list[float] = limits.jerk.tolist()  # [rad/s^3]
        inside = 1.0 - LIMIT_MARGIN
        self.state_velocity: list[float] = (limits.velocity * inside).tolist()  # [rad/s]
        self.state_acceleration: list[float] = (limits.acceleration * inside).tolist()  # [rad/s^2]

    def project(self, k: int, i: int, v: float, a: float) -> tuple[float, float]:
        """The admissible (v, a) nearest to (v, a) at waypoint k for actuator i (plain float
        arithmetic: the search calls this twice per step)."""
        if k == 0 or k == self.count - 1:
            return 0.0, 0.0
        vmax = self.state_velocity[i]
        v = vmax if v > vmax else -vmax if v < -vmax else v
        room = 2.0 * self.jerk[i] * (vmax - abs(v))
        cap = min(self.state_acceleration[i], math.sqrt(room) if room > 0.0 else 0.0)
        a = cap if a > cap else -cap if a < -cap else a
        return float(v), float(a)


def shortest_durations(theta: FloatArray, bounds: StateBounds) -> list[float]:
    """A lower bound [s] on each segment's duration, whatever its end states: its largest
    actuator move at full velocity; (K - 1,) for theta (K, 2) [rad]."""
    moves = np.abs(np.diff(theta, axis=0)) / np.asarray(bounds.velocity)
    return [float(x) for x in np.max(moves, axis=1)]
