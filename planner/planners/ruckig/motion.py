"""Exact evaluation of chained ruckig segments: each actuator's constant-jerk phases, vectorised.

A ruckig segment is, per actuator, at most 7 phases of constant jerk (docs/ruckig.md). This
module holds them as arrays, evaluates them as ruckig's ``at_time`` does, and plays a chain of
segments as one ``JerkMotion`` whose platform state follows by forward kinematics.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import InvalidInput, Unreachable
from planner.jit import jit_enabled
from planner.model.kinematics import (
    KinematicState,
    differential_kinematics,
    forward_kinematics,
    platform_rates,
)
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.planners.ruckig.phase_kernel import actuator_states
from planner.trajectory import Trajectory
from planner.unique import unique

__all__ = [
    "BRAKE_PHASES",
    "BRANCH_TOL",
    "ActuatorMotion",
    "Phases",
    "RuckigSegment",
    "actuator_jerk",
    "evaluate_phases",
    "phase_arrays",
    "select_phases",
    "stack_phases",
]

FloatArray = NDArray[np.float64]

BRANCH_TOL = 1e-9  # [rad] |IK(FK(theta)) - theta| beyond this: the motion left the working mode
BRAKE_PHASES = 2  # ruckig's brake pre-trajectory: up to 2 phases of constant jerk before the 7

Phases = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]


def phase_arrays(trajectory: Any) -> Phases:
    """Phase start [s] (the last is the end), and position [rad], velocity [rad/s],
    acceleration [rad/s^2] at each phase start and jerk [rad/s^3] in each phase (the last,
    after the end, 0) of every DoF of a ruckig trajectory; each (D, 8), or (D, 10) where a DoF
    brakes first: the brake pre-trajectory's 2 phases (of zero length for a DoF that does not
    brake) before the profile's 7."""
    # one array built from plain lists (half the cost of five): the phase starts summed in
    # order, as np.cumsum would
    profiles = trajectory.profiles[0]
    if any(p.brake.duration > 0 for p in profiles):
        rows = [_braking_row(p) for p in profiles]
    else:
        rows = [[0.0, *itertools.accumulate(p.t), *p.p, *p.v, *p.a, *p.j, 0.0] for p in profiles]
    width = len(rows[0]) // 5
    table = np.array(rows, dtype=float).reshape(len(rows), 5, width)
    return table[:, 0], table[:, 1], table[:, 2], table[:, 3], table[:, 4]


def _braking_row(profile: Any) -> list[float]:
    """``phase_arrays``' row of one DoF with the brake pre-trajectory's 2 phases first. Ruckig
    sets a brake phase's state only where the brake has one (the first phase, and the second
    where it has a length); the others are zero-length phases at the profile's start."""
    brake = profile.brake
    first = [profile.p[0], profile.v[0], profile.a[0]]
    phases = []  # (duration [s], position, velocity, acceleration, jerk) of each brake phase
    for n in range(BRAKE_PHASES):
        used = brake.duration > 0 and (n == 0 or brake.t[n] > 0)
        if used:
            phases.append((brake.t[n], brake.p[n], brake.v[n], brake.a[n], brake.j[n]))
        else:
            phases.append((0.0, *first, 0.0))
    times, position, velocity, acceleration, jerk = ([x[m] for x in phases] for m in range(5))
    starts = [0.0, *itertools.accumulate([*times, *profile.t])]
    return [
        *starts,
        *position,
        *profile.p,
        *velocity,
        *profile.v,
        *acceleration,
        *profile.a,
        *jerk,
        *profile.j,
        0.0,
    ]


def stack_phases(parts: list[Phases]) -> Phases:
    """The phases of several trajectories (each (D, 8) or (D, 10)) stacked, each (S, D, W):
    a part without a brake pre-trajectory, where another has one, gets two phases of zero
    length first (its values unchanged: a zero-length phase is never evaluated)."""
    width = max(p[0].shape[1] for p in parts)
    padded = [_padded(p, width) for p in parts]
    start, position, velocity, acceleration, jerk = (
        np.stack([p[n] for p in padded]) for n in range(5)
    )
    return start, position, velocity, acceleration, jerk


def _padded(phases: Phases, width: int) -> Phases:
    """``phases`` (each (D, w)) with width - w zero-length phases first, each (D, width)."""
    extra = width - phases[0].shape[1]
    if extra == 0:
        return phases
    start, position, velocity, acceleration, jerk = phases
    zeros = np.zeros((start.shape[0], extra))

    def before(values: FloatArray, fill: FloatArray) -> FloatArray:
        return np.concatenate([fill, values], axis=1)

    first = [np.repeat(x[:, :1], extra, axis=1) for x in (position, velocity, acceleration)]
    return (
        before(start, zeros),
        before(position, first[0]),
        before(velocity, first[1]),
        before(acceleration, first[2]),
        before(jerk, zeros),
    )


def select_phases(phases: Phases, index: NDArray[np.intp]) -> Phases:
    """Rows ``index`` (N,) of stacked phases (each (S, D, 8)), each (N, D, 8)."""
    start, position, velocity, acceleration, jerk = phases
    return start[index], position[index], velocity[index], acceleration[index], jerk[index]


def evaluate_phases(
    phases: Phases, local: FloatArray, left: bool
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Position, velocity, acceleration and jerk, each (N, D), at times ``local`` (N,) [s] into
    ``phases`` (each (N, D, 8)), integrated as ruckig's ``at_time`` does; at a switch the right
    (``left=False``) or left phase; past the end the final state goes on with zero jerk."""
    start, position, velocity, acceleration, jerk = phases
    t = local[:, None, None]
    ends = start[..., 1:]
    phase = np.sum(ends < t if left else ends <= t, axis=2)[..., None]  # (N, D, 1) in 0 .. 7

    def pick(values: FloatArray) -> FloatArray:
        return np.take_along_axis(values, phase, axis=2)[..., 0]

    dt = local[:, None] - pick(start)
    p, v, a, j = pick(position), pick(velocity), pick(acceleration), pick(jerk)
    return p + dt * (v + dt * (a / 2 + dt * j / 6)), v + dt * (a + dt * j / 2), a + dt * j, j


@dataclass(frozen=True)
class RuckigSegment:
    """One ruckig segment as both actuators' constant-jerk phases.

    ``phases``: phase start [s] from the segment's start, and position [rad], velocity [rad/s],
    acceleration [rad/s^2] at each phase start and jerk [rad/s^3] in each phase, each (2, 8),
    or (2, 10) with a brake pre-trajectory (see ``phase_arrays``). ``trajectory`` is the
    ``ruckig.Trajectory`` they come from, or None for a time-scaled copy; it cannot be pickled,
    so a pickled segment drops it. ``brake``: each actuator's brake pre-trajectory [s] (only a
    chain's first segment, from a moving start, may have one: docs/ruckig.md).
    """

    duration: float  # [s]
    phases: Phases
    trajectory: Any = None
    brake: tuple[float, float] = (0.0, 0.0)  # [s] per actuator

    def __reduce__(
        self,
    ) -> tuple[type[RuckigSegment], tuple[float, Phases, None, tuple[float, float]]]:
        return RuckigSegment, (self.duration, self.phases, None, self.brake)

    @staticmethod
    def from_ruckig(trajectory: Any) -> RuckigSegment:
        b0, b1 = (float(p.brake.duration) for p in trajectory.profiles[0])
        return RuckigSegment(
            float(trajectory.duration), phase_arrays(trajectory), trajectory, (b0, b1)
        )

    def time_scaled(self, s: float) -> RuckigSegment:
        """This segment played 1/sqrt(s) times slower: ruckig's answer for the limits and
        boundary states scaled by s (docs/ruckig.md)."""
        r = math.sqrt(s)
        start, position, velocity, acceleration, jerk = self.phases
        b0, b1 = self.brake
        return RuckigSegment(
            self.duration / r,
            (start / r, position, velocity * r, acceleration * s, jerk * s * r),
            brake=(b0 / r, b1 / r),
        )


class ActuatorMotion:
    """A ``JerkMotion``: ruckig segments played one after the other.

    theta, its rates and jerk are evaluated exactly from the segments' phases (as ruckig's
    ``at_time`` does, vectorised over t); the platform state follows by forward kinematics and
    ``platform_rates``.
    """

    def __init__(
        self,
        segments: tuple[RuckigSegment, ...],
        mech: Mechanism = TABLE1,
        mode: WorkingMode = DEFAULT_WORKING_MODE,
    ) -> None:
        if not segments:
            raise ValueError("an ActuatorMotion needs at least one segment")
        self.segments = segments
        self.mech = mech
        self.mode = mode
        durations = np.array([s.duration for s in segments])
        self.starts: FloatArray = np.concatenate([[0.0], np.cumsum(durations)[:-1]])  # (S,) [s]
        self._duration = float(np.sum(durations))
        self._phases = stack_phases([s.phases for s in segments])  # each (S, 2, 8 or 10)

    @property
    def duration(self) -> float:
        return self._duration

    def time_scaled(self, s: float) -> ActuatorMotion:
        """This motion played 1/sqrt(s) times slower."""
        return ActuatorMotion(tuple(x.time_scaled(s) for x in self.segments), self.mech, self.mode)

    def boundaries(self) -> FloatArray:
        """Time [s] at each waypoint: the segment starts and the end, shape (S + 1,)."""
        return np.append(self.starts, self._duration)

    def knots(self) -> FloatArray:
        """The segment boundaries and every jerk switch of either actuator, shape (M,)."""
        switches = (self.starts[:, None, None] + self._phases[0]).ravel()
        times = np.concatenate([self.boundaries(), switches])
        return unique(np.clip(times, 0.0, self._duration))

    def actuator_state(
        self, t: ArrayLike, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """theta [rad], theta_dot [rad/s], theta_ddot [rad/s^2] and jerk [rad/s^3], each (N, 2),
        at times t (N,) [s] clipped to [0, duration]; one-sided like ``platform_state``."""
        times: FloatArray = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self._duration)
        if jit_enabled():  # the same arithmetic, one time at a time (phase_kernel)
            return actuator_states(times, self.starts, *self._phases, left)
        side: Literal["left", "right"] = "left" if left else "right"
        segment = np.searchsorted(self.starts, times, side=side) - 1
        segment = np.clip(segment, 0, len(self.starts) - 1)
        phases = select_phases(self._phases, segment)
        return evaluate_phases(phases, times - self.starts[segment], left)

    def actuator_jerk(self, t: FloatArray, left: bool = False) -> FloatArray:
        """d^3 theta / dt^3 [rad/s^3], shape (N, 2), at times t (N,) [s]."""
        return self.actuator_state(t, left)[3]

    def platform_state(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self.platform_state_and_kinematics(t, left)[:3]

    def platform_state_and_kinematics(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray, KinematicState]:
        """``platform_state`` and the kinematics (theta, J, H) of its poses in this motion's
        mechanism and working mode, which it solves on the way (``Trajectory.platform``)."""
        theta, theta_dot, theta_ddot, _ = self.actuator_state(t, left)
        phi = forward_kinematics(theta, self.mech, field="trajectory")
        state = differential_kinematics(phi, self.mech, self.mode, field="trajectory")
        branch = np.abs(np.angle(np.exp(1j * (state.theta - theta)))).max(axis=1)
        if branch.max() > BRANCH_TOL:
            n = int(np.argmax(branch))
            raise Unreachable(
                f"trajectory[{n}]: theta = ({np.degrees(theta[n, 0]):.6g}, "
                f"{np.degrees(theta[n, 1]):.6g}) deg is outside the working mode (its inverse "
                f"kinematics differs by {branch[n]:.3g} rad)",
                field="trajectory",
                index=n,
            )
        phi_dot, phi_ddot = platform_rates(state, theta_dot, theta_ddot)
        return phi, phi_dot, phi_ddot, state


def actuator_jerk(
    source: Trajectory | ActuatorMotion, t: ArrayLike, left: bool = False
) -> FloatArray:
    """Exact actuator jerk [rad/s^3], shape (N, 2), of a ruckig trajectory at times t (N,) [s].

    Ruckig's profiles have constant jerk in each phase; at a switch the right-hand value is
    returned, the left-hand one with ``left=True``.
    """
    motion = source.motion if isinstance(source, Trajectory) else source
    if not isinstance(motion, ActuatorMotion):
        raise InvalidInput(
            f"actuator_jerk needs a ruckig trajectory, got a motion of type "
            f"{type(motion).__name__}",
            field="trajectory",
        )
    return motion.actuator_jerk(np.atleast_1d(np.asarray(t, dtype=float)), left)
