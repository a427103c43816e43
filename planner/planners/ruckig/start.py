"""A chain from a moving start: the robot's measured actuator state is waypoint 0's.

The first segment leaves the measured state exactly (``PlanProblem.start``: position, velocity,
acceleration; ``start_angles``, ``start_rates``). Where the kinematic limits cannot hold that
state (``MovingStart.reasons``), ruckig's brake pre-trajectory brings it within them first, as
hard as they allow, and the dense check excuses that actuator's velocity and acceleration
during its brake, never its torque or jerk (``BrakingVerification``, ``verify_from_start``).

A start whose measured acceleration needs more torque than a limit, where the same start
coasting (acceleration 0) is within every limit (``MovingStart.torque_reasons``), is over that
limit at t = 0 whatever the plan: its acceleration can only be driven back at the jerk limit.
The first segment then brakes (its head's acceleration limits below the start's: ruckig's
brake pre-trajectory takes the acceleration there at the jerk limit, ``head``), and that
actuator's torque is excused during the torque window (``torque_windows``): the longest brake
pre-trajectory of the first segment, the time the accelerations need at the jerk limit to
reach the head's acceleration limits, after which every acceleration is within them and every
torque is checked. A window that short is the shortest such a segment has; the head search
makes it as short as the torque limits after it allow (the largest passing head scale). The
jerk limit is never excused, nor any torque after the window. Where the coasting start is
over a torque limit itself no plan can help: Infeasible naming ``start.velocity``.
How such a chain meets the torque limits: ``planner.planners.ruckig.head``. docs/ruckig.md,
"From a moving start".
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, fields, replace
from typing import cast

import numpy as np
from numpy.typing import NDArray

from planner.errors import Infeasible
from planner.model.dynamics import actuator_torque
from planner.model.kinematics import inverse_kinematics
from planner.planners.ruckig.motion import ActuatorMotion
from planner.planners.ruckig.segment import (
    REST,
    Candidate,
    KinematicLimits,
    SegmentPlanner,
    State,
)
from planner.problem import PlanProblem
from planner.start import StartState, platform_start
from planner.trajectory import (
    LIMIT_TOLERANCE,
    JerkMotion,
    Limits,
    Trajectory,
    TrajectorySample,
    Verification,
)
from planner.unique import unique

__all__ = [
    "BrakingVerification",
    "MovingStart",
    "Window",
    "braking_scale",
    "chain_planner",
    "combined",
    "start_angles",
    "start_rates",
    "torque_windows",
    "verify_excusing",
    "verify_from_start",
]

FloatArray = NDArray[np.float64]
TURN = 2.0 * math.pi  # [rad] the measured angles may differ from the IK's by whole turns


def start_angles(problem: PlanProblem) -> FloatArray:
    """The waypoints' actuator angles theta (K, 2) [rad]: their inverse kinematics, and with a
    start its measured angles exactly at waypoint 0 (the IK of the start pose gives them back
    to 1e-12 rad only), the others moved by the whole turns the measured angles differ by."""
    theta = inverse_kinematics(problem.geometry.waypoints, problem.mech, problem.mode, "waypoints")
    if problem.start is None:
        return theta
    measured = np.array(problem.start.position, dtype=float)
    theta = theta + np.round((measured - theta[0]) / TURN) * TURN
    theta[0] = measured
    return theta


def chain_planner(limits: KinematicLimits, moving: MovingStart | None) -> SegmentPlanner:
    """The segment planner of a chain under ``limits`` from a ``moving`` start (its first
    segment may brake first and leave its waypoints' range) or from rest."""
    return SegmentPlanner(limits, None if moving is None else moving.limits_at(1.0))


def start_rates(problem: PlanProblem) -> Candidate:
    """The actuators' (velocity [rad/s], acceleration [rad/s^2]) at waypoint 0: the start's,
    or rest."""
    start = problem.start
    return REST if start is None else (start.velocity, start.acceleration)


@dataclass(frozen=True)
class MovingStart:
    """A measured start that is not at rest, and what the kinematic limits make of it.

    ``reasons[i]``: why the (unscaled) kinematic limits cannot hold actuator i's start, None
    where they can. Such an actuator brakes first, above its velocity or acceleration limit,
    and only the torque and jerk limits are checked during its brake (``verify_from_start``).
    ``torque_reasons[i]``: why actuator i's torque limit cannot hold the start (its
    acceleration needs more, coasting it would not: module docstring), None where it can; its
    torque is excused during the torque window (``torque_windows``).
    """

    state: State  # position [rad], velocity [rad/s], acceleration [rad/s^2], each (2,)
    limits: KinematicLimits  # unscaled
    reasons: tuple[str | None, str | None]
    torque_reasons: tuple[str | None, str | None] = (None, None)

    @staticmethod
    def of(problem: PlanProblem, limits: KinematicLimits) -> MovingStart | None:
        """The moving start of ``problem``, None without a start or at rest; Infeasible
        (``start.velocity``) where the start coasting needs more torque than a limit."""
        start = problem.start
        if start is None or start.at_rest:
            return None
        torque = _start_torque(problem, start)
        reasons = (_unheld(start, limits, 0), _unheld(start, limits, 1))
        state = (list(start.position), list(start.velocity), list(start.acceleration))
        return MovingStart(state, limits, reasons, torque)

    @property
    def excused(self) -> tuple[bool, bool]:
        """Whether each actuator's start is one the kinematic limits cannot hold (it brakes
        first, its velocity and acceleration excused)."""
        return self.reasons[0] is not None, self.reasons[1] is not None

    @property
    def torque_excused(self) -> tuple[bool, bool]:
        """Whether each actuator's start needs more torque than its limit (its torque excused
        during the torque window)."""
        return self.torque_reasons[0] is not None, self.torque_reasons[1] is not None

    @property
    def torque_braking(self) -> bool:
        """Whether the first segment must brake the start's acceleration (``torque_excused``)."""
        return any(self.torque_excused)

    @property
    def reason(self) -> str | None:
        """Why the limits cannot hold the start (stats["braking"]["reason"]), None if they can."""
        found = [r for r in (*self.reasons, *self.torque_reasons) if r is not None]
        return "; ".join(found) if found else None

    def limits_at(self, s: float, paced: bool = False) -> KinematicLimits:
        """The limits of the segments from the start at scale s: velocity sqrt(s),
        acceleration s, and the jerk unscaled, or with ``paced`` s^1.5 (the limits of a chain
        played 1 / sqrt(s) times slower). A jerk limit scaled too lets a start's acceleration
        carry its velocity further, by a^2 / (2 jerk), above the velocity limit than at s = 1;
        but a start from a chain played so keeps that chain's pace, which only such a head
        can follow (``planner.planners.ruckig.head``)."""
        jerk = self.limits.jerk * s**1.5 if paced else self.limits.jerk
        return KinematicLimits(self.limits.velocity * s**0.5, self.limits.acceleration * s, jerk)


def _unheld(start: StartState, limits: KinematicLimits, i: int) -> str | None:
    """Why the limits cannot hold actuator i's start (beyond LIMIT_TOLERANCE), or None: a
    velocity or an acceleration above its limit, or an acceleration that carries the velocity
    above its limit before the jerk limit brings the acceleration to 0."""
    v, a = start.velocity[i], start.acceleration[i]
    vmax, amax, jmax = (float(x[i]) for x in (limits.velocity, limits.acceleration, limits.jerk))
    bound = 1.0 + LIMIT_TOLERANCE
    n = i + 1
    if abs(v) > vmax * bound:
        return f"start.velocity of actuator {n} is {v:.6g} rad/s, above its limit {vmax:.6g} rad/s"
    if abs(a) > amax * bound:
        return (
            f"start.acceleration of actuator {n} is {a:.6g} rad/s^2, above its limit "
            f"{amax:.6g} rad/s^2"
        )
    peak = v + a * abs(a) / (2.0 * jmax)  # [rad/s] when the acceleration reaches 0
    if abs(peak) > vmax * bound:
        return (
            f"start.velocity {v:.6g} rad/s and start.acceleration {a:.6g} rad/s^2 of actuator "
            f"{n} reach {peak:.6g} rad/s, above its velocity limit {vmax:.6g} rad/s, before "
            f"its jerk limit {jmax:.6g} rad/s^3 brings the acceleration to 0"
        )
    return None


def _start_torque(problem: PlanProblem, start: StartState) -> tuple[str | None, str | None]:
    """Why each actuator's torque limit cannot hold the start (None where it can), where the
    same start coasting (acceleration 0) is within the limits; Infeasible naming
    ``start.velocity`` where it is not: no plan can change the state it starts in."""
    limit = np.asarray(problem.limits.torque, dtype=float)
    bound = limit * (1.0 + LIMIT_TOLERANCE)

    def torque(state: StartState) -> FloatArray:
        p = platform_start(state, problem.mech, problem.mode)
        rates = (p.phi[None], p.phi_dot[None], p.phi_ddot[None])
        tau = actuator_torque(*rates, problem.model, problem.mech, problem.mode, problem.gravity)
        rate = np.asarray(state.velocity, dtype=float)[None]
        return (tau + problem.drive.torque(rate, np.asarray(state.acceleration)[None]))[0]

    tau = torque(start)
    if np.all(np.abs(tau) <= bound):
        return None, None
    coasting = torque(replace(start, acceleration=(0.0, 0.0)))
    if np.any(np.abs(coasting) > bound):
        i = int(np.argmax(np.abs(coasting) / limit))
        raise Infeasible(
            f"the start state itself needs {abs(tau[i]):.4g} N m at actuator {i + 1}, above "
            f"its {limit[i]:.4g} N m limit (without its acceleration {abs(coasting[i]):.4g} "
            "N m): no plan can change the state it starts in; a start within the torque "
            "limits is needed",
            field="start.velocity",
            index=i,
        )
    a = start.acceleration

    def why(i: int) -> str | None:
        if abs(tau[i]) <= bound[i]:
            return None
        return (
            f"start.acceleration {a[i]:.6g} rad/s^2 of actuator {i + 1} needs "
            f"{abs(tau[i]):.4g} N m, above its {limit[i]:.4g} N m torque limit (coasting "
            f"{abs(coasting[i]):.4g} N m)"
        )

    return why(0), why(1)


def torque_windows(moving: MovingStart, limits: KinematicLimits) -> tuple[float, float]:
    """The torque window [s] of each actuator of a chain from ``moving`` whose first segment is
    planned under ``limits`` (module docstring): the longest time a start acceleration above
    its acceleration limit needs at its jerk limit to come down to it (ruckig's brake
    pre-trajectory does so first), where that actuator's torque is excused, else 0."""
    over = np.abs(moving.state[2]) - limits.acceleration  # [rad/s^2]
    window = float(np.max(np.maximum(over, 0.0) / limits.jerk))
    w0, w1 = (window if e else 0.0 for e in moving.torque_excused)
    return w0, w1


def braking_scale(moving: MovingStart) -> float:
    """The largest scale of the kinematic limits (``MovingStart.limits_at``) below which the
    first segment brakes a start acceleration: max |a_i| / acceleration limit_i."""
    return float(np.max(np.abs(moving.state[2]) / moving.limits.acceleration))


@dataclass(frozen=True)
class BrakingVerification(Verification):
    """The dense check of a plan from a start the limits cannot hold: actuator i's velocity
    and acceleration are not checked during its brake pre-trajectory, the first ``brake[i]``
    [s], nor its torque (and torque-speed envelope) during its torque window, the first
    ``torque_brake[i]`` [s]; its jerk always is, and each ratio is the largest outside the
    excused windows. ``covering`` excuses the returned samples there too."""

    brake: tuple[float, float] = (0.0, 0.0)  # [s] per actuator
    torque_brake: tuple[float, float] = (0.0, 0.0)  # [s] per actuator

    def redone(self, trajectory: Trajectory, limits: Limits) -> Verification:
        """``trajectory``'s check excusing its own windows (a re-solve brakes for as long)."""
        return verify_excusing(trajectory, limits, self.brake, self.torque_brake)

    def _excused(self, time: FloatArray) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """Where (N, 2) the kinematic and the torque limits are excused at ``time`` (N,) [s]."""
        t = time[:, None]
        return t < np.asarray(self.brake)[None, :], t < np.asarray(self.torque_brake)[None, :]

    def envelope_ratios(self, sample: TrajectorySample, limits: Limits) -> NDArray[np.float64]:
        ratios = super().envelope_ratios(sample, limits)
        kinematic, torque = self._excused(sample.time)
        return np.where(kinematic | torque, 0.0, ratios)

    def covering(self, sample: TrajectorySample, limits: Limits) -> Verification:
        kinematic, torque = self._excused(sample.time)  # (N, 2) each
        held = replace(
            sample,
            theta_dot=np.where(kinematic, 0.0, sample.theta_dot),
            theta_ddot=np.where(kinematic, 0.0, sample.theta_ddot),
            torque=np.where(torque, 0.0, sample.torque),
        )
        return super().covering(held, limits)


def verify_from_start(
    trajectory: Trajectory, limits: Limits, moving: MovingStart, first: KinematicLimits
) -> Verification:
    """``trajectory.verify(limits)``, except that an actuator ``moving.excused`` has its
    velocity and acceleration unchecked during its brake pre-trajectory (the first segment's
    ``brake``), and one ``moving.torque_excused`` its torque during its torque window
    (``torque_windows`` of the ``first`` segment's limits): ``verify_excusing``."""
    motion = trajectory.motion
    assert isinstance(motion, ActuatorMotion)
    brake = motion.segments[0].brake
    b0, b1 = (b if e else 0.0 for b, e in zip(brake, moving.excused, strict=True))
    return verify_excusing(trajectory, limits, (b0, b1), torque_windows(moving, first))


def verify_excusing(
    trajectory: Trajectory,
    limits: Limits,
    brake: tuple[float, float],
    torque: tuple[float, float] = (0.0, 0.0),
) -> Verification:
    """``trajectory.verify(limits)``, except that actuator i's velocity and acceleration are
    not checked during its first ``brake[i]`` [s], nor its torque during its first
    ``torque[i]`` [s]: the check runs densely on the windows between those ends, and each
    ratio is the largest over the windows where it counts (a BrakingVerification,
    ``trajectory.verify`` itself where nothing is excused)."""
    b0, b1 = brake
    w0, w1 = torque
    if not (b0 or b1 or w0 or w1):
        return trajectory.verify(limits)
    motion = cast(JerkMotion, trajectory.motion)  # a motion without jerk: verify raises
    total: Verification | None = None
    ends = sorted({0.0, b0, b1, w0, w1, trajectory.duration})
    for t0, t1 in itertools.pairwise(e for e in ends if e <= trajectory.duration):
        window = replace(trajectory, motion=Window(motion, t0, t1), verification=None)
        excused = (t1 <= b0, t1 <= b1), (t1 <= w0, t1 <= w1)
        check = _excusing(window.verify(limits), *excused)
        total = check if total is None else combined(total, check)
    assert total is not None
    return _braking(total, (b0, b1), (w0, w1))


def _excusing(
    check: Verification, kinematic: tuple[bool, bool], torque: tuple[bool, bool]
) -> Verification:
    """``check`` with the velocity and acceleration ratios of the ``kinematic`` excused
    actuators 0, the torque ratios of the ``torque`` excused ones 0, and the torque-speed
    envelope ratios of both 0 (the envelope is a torque limit at speed)."""

    def kept(
        ratio: tuple[float, float] | None, excused: tuple[bool, bool]
    ) -> tuple[float, float] | None:
        if ratio is None:
            return None
        return (0.0 if excused[0] else ratio[0]), (0.0 if excused[1] else ratio[1])

    either = (kinematic[0] or torque[0], kinematic[1] or torque[1])
    velocity, tau = kept(check.max_velocity_ratio, kinematic), kept(check.max_torque_ratio, torque)
    assert velocity is not None and tau is not None
    return _with_ok(
        replace(
            check,
            max_torque_ratio=tau,
            max_velocity_ratio=velocity,
            max_acceleration_ratio=kept(check.max_acceleration_ratio, kinematic),
            max_envelope_ratio=kept(check.max_envelope_ratio, either),
        )
    )


def combined(first: Verification, second: Verification) -> Verification:
    """One check of two parts of a motion (``first``'s kind, its brake kept): each ratio the
    larger, the evaluations and the effort summed."""

    def worst(name: str) -> tuple[float, float] | None:
        a, b = getattr(first, name), getattr(second, name)
        if a is None or b is None:
            return a if b is None else b
        return float(max(a[0], b[0])), float(max(a[1], b[1]))

    efforts = (first.effort, second.effort)
    torque, velocity = worst("max_torque_ratio"), worst("max_velocity_ratio")
    assert torque is not None and velocity is not None
    return _with_ok(
        replace(
            first,
            max_torque_ratio=torque,
            max_velocity_ratio=velocity,
            max_acceleration_ratio=worst("max_acceleration_ratio"),
            max_jerk_ratio=worst("max_jerk_ratio"),
            max_envelope_ratio=worst("max_envelope_ratio"),
            samples=first.samples + second.samples,
            effort=None if None in efforts else float(sum(e for e in efforts if e is not None)),
            torque_squared=None,  # the parts' segments are not the whole motion's
        )
    )


def _with_ok(check: Verification) -> Verification:
    """``check`` with ``ok`` as its ratios say."""
    ratios = (
        check.max_torque_ratio,
        check.max_velocity_ratio,
        check.max_acceleration_ratio,
        check.max_jerk_ratio,
        check.max_envelope_ratio,
    )
    largest = max(max(r) for r in ratios if r is not None)
    return replace(check, ok=largest <= 1.0 + LIMIT_TOLERANCE)


def _braking(
    check: Verification, brake: tuple[float, float], torque: tuple[float, float]
) -> BrakingVerification:
    """``check`` as a BrakingVerification excusing the first ``brake`` [s] of each actuator's
    velocity and acceleration, and the first ``torque`` [s] of its torque."""
    values = {f.name: getattr(check, f.name) for f in fields(Verification)}
    return BrakingVerification(**values, brake=brake, torque_brake=torque)


class Window:
    """The part [t0, t1] [s] of a motion as a JerkMotion of its own, from time 0."""

    def __init__(self, motion: JerkMotion, t0: float, t1: float) -> None:
        self.motion, self.t0, self.t1 = motion, t0, t1

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    def knots(self) -> FloatArray:
        knots = self.motion.knots()
        inside = knots[(knots > self.t0) & (knots < self.t1)] - self.t0
        return unique(np.concatenate([[0.0, self.duration], inside]))

    def _times(self, t: FloatArray) -> FloatArray:
        """The motion's times [s] of the window's t (N,), its end exactly t1 (a knot)."""
        t = np.asarray(t, dtype=float)
        return np.where(t >= self.duration, self.t1, t + self.t0)

    def platform_state(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self.motion.platform_state(self._times(t), left)

    def actuator_jerk(self, t: FloatArray, left: bool = False) -> FloatArray:
        return self.motion.actuator_jerk(self._times(t), left)
