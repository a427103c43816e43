"""A chain from a moving start: the robot's measured actuator state is waypoint 0's.

The first segment leaves the measured state exactly (``PlanProblem.start``: position, velocity,
acceleration; ``start_angles``, ``start_rates``). Where the kinematic limits cannot hold that
state (``MovingStart.reasons``), ruckig's brake pre-trajectory brings it within them first, as
hard as they allow, and the dense check excuses that actuator's velocity and acceleration
during its brake, never its torque or jerk (``BrakingVerification``, ``verify_from_start``).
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
    "chain_planner",
    "combined",
    "start_angles",
    "start_rates",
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

    ``reasons[i]``: why the (unscaled) limits cannot hold actuator i's start, None where they
    can. Such an actuator brakes first, above its velocity or acceleration limit, and only
    the torque and jerk limits are checked during its brake (``verify_from_start``).
    """

    state: State  # position [rad], velocity [rad/s], acceleration [rad/s^2], each (2,)
    limits: KinematicLimits  # unscaled
    reasons: tuple[str | None, str | None]

    @staticmethod
    def of(problem: PlanProblem, limits: KinematicLimits) -> MovingStart | None:
        """The moving start of ``problem``, None without a start or at rest; Infeasible where
        the start's own torque is over a limit."""
        start = problem.start
        if start is None or start.at_rest:
            return None
        _check_start_torque(problem, start)
        reasons = (_unheld(start, limits, 0), _unheld(start, limits, 1))
        state = (list(start.position), list(start.velocity), list(start.acceleration))
        return MovingStart(state, limits, reasons)

    @property
    def excused(self) -> tuple[bool, bool]:
        """Whether each actuator's start is one the limits cannot hold (it brakes first)."""
        return self.reasons[0] is not None, self.reasons[1] is not None

    @property
    def reason(self) -> str | None:
        """Why the limits cannot hold the start (stats["braking"]["reason"]), None if they can."""
        found = [r for r in self.reasons if r is not None]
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


def _check_start_torque(problem: PlanProblem, start: StartState) -> None:
    """Raise Infeasible where the start's own state needs more torque than a limit: no plan
    can change it. Named ``start.acceleration`` where the same start without its acceleration
    is within the limits, else ``start.velocity``."""
    limit = np.asarray(problem.limits.torque, dtype=float)

    def torque(state: StartState) -> FloatArray:
        p = platform_start(state, problem.mech, problem.mode)
        rates = (p.phi[None], p.phi_dot[None], p.phi_ddot[None])
        tau = actuator_torque(*rates, problem.model, problem.mech, problem.mode, problem.gravity)
        rate = np.asarray(state.velocity, dtype=float)[None]
        return (tau + problem.drive.torque(rate, np.asarray(state.acceleration)[None]))[0]

    tau = torque(start)
    ratio = np.abs(tau) / limit
    i = int(np.argmax(ratio))
    if ratio[i] <= 1.0 + LIMIT_TOLERANCE:
        return
    coasting = torque(replace(start, acceleration=(0.0, 0.0)))
    name = (
        "acceleration"
        if np.all(np.abs(coasting) <= limit * (1.0 + LIMIT_TOLERANCE))
        else "velocity"
    )
    raise Infeasible(
        f"the start state itself needs {abs(tau[i]):.4g} N m at actuator {i + 1}, above its "
        f"{limit[i]:.4g} N m limit (without its acceleration {abs(coasting[i]):.4g} N m): no "
        f"plan can change the state it starts in; a start within the torque limits is needed",
        field=f"start.{name}",
        index=i,
    )


@dataclass(frozen=True)
class BrakingVerification(Verification):
    """The dense check of a plan from a start the limits cannot hold: actuator i's velocity
    and acceleration are not checked during its brake pre-trajectory, the first ``brake[i]``
    [s] (its torque and jerk are); ``covering`` excuses the returned samples there too."""

    brake: tuple[float, float] = (0.0, 0.0)  # [s] per actuator

    def redone(self, trajectory: Trajectory, limits: Limits) -> Verification:
        """``trajectory``'s check excusing its own brake (a re-solve brakes for as long)."""
        return verify_excusing(trajectory, limits, self.brake)

    def envelope_ratios(self, sample: TrajectorySample, limits: Limits) -> NDArray[np.float64]:
        ratios = super().envelope_ratios(sample, limits)
        return np.where(sample.time[:, None] < np.asarray(self.brake)[None, :], 0.0, ratios)

    def covering(self, sample: TrajectorySample, limits: Limits) -> Verification:
        excused = sample.time[:, None] < np.asarray(self.brake)[None, :]  # (N, 2)
        held = replace(
            sample,
            theta_dot=np.where(excused, 0.0, sample.theta_dot),
            theta_ddot=np.where(excused, 0.0, sample.theta_ddot),
        )
        return super().covering(held, limits)


def verify_from_start(
    trajectory: Trajectory, limits: Limits, excused: tuple[bool, bool]
) -> Verification:
    """``trajectory.verify(limits)``, except that an ``excused`` actuator's velocity and
    acceleration are not checked during its brake pre-trajectory (the first segment's
    ``brake``: ``verify_excusing``)."""
    motion = trajectory.motion
    assert isinstance(motion, ActuatorMotion)
    b0, b1 = (b if e else 0.0 for b, e in zip(motion.segments[0].brake, excused, strict=True))
    return verify_excusing(trajectory, limits, (b0, b1))


def verify_excusing(
    trajectory: Trajectory, limits: Limits, brake: tuple[float, float]
) -> Verification:
    """``trajectory.verify(limits)``, except that actuator i's velocity and acceleration are
    not checked during its first ``brake[i]`` [s]: the check runs densely on the windows
    between the brake ends, and each ratio is the largest over the windows where it counts
    (a BrakingVerification, ``trajectory.verify`` itself where nothing is excused)."""
    b0, b1 = brake
    if not (b0 or b1):
        return trajectory.verify(limits)
    motion = cast(JerkMotion, trajectory.motion)  # a motion without jerk: verify raises
    total: Verification | None = None
    ends = sorted({0.0, b0, b1, trajectory.duration})
    for t0, t1 in itertools.pairwise(e for e in ends if e <= trajectory.duration):
        window = replace(trajectory, motion=Window(motion, t0, t1), verification=None)
        check = _excusing(window.verify(limits), (t1 <= b0, t1 <= b1))
        total = check if total is None else combined(total, check)
    assert total is not None
    return _braking(total, (b0, b1))


def _excusing(check: Verification, excused: tuple[bool, bool]) -> Verification:
    """``check`` with the velocity, acceleration and torque-speed envelope ratios of the
    ``excused`` actuators 0 (the envelope is a limit at speed, as the velocity's)."""

    def kept(ratio: tuple[float, float] | None) -> tuple[float, float] | None:
        if ratio is None:
            return None
        return (0.0 if excused[0] else ratio[0]), (0.0 if excused[1] else ratio[1])

    velocity = kept(check.max_velocity_ratio)
    assert velocity is not None
    return _with_ok(
        replace(
            check,
            max_velocity_ratio=velocity,
            max_acceleration_ratio=kept(check.max_acceleration_ratio),
            max_envelope_ratio=kept(check.max_envelope_ratio),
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


def _braking(check: Verification, brake: tuple[float, float]) -> BrakingVerification:
    """``check`` as a BrakingVerification excusing the first ``brake`` [s] of each actuator."""
    values = {f.name: getattr(check, f.name) for f in fields(Verification)}
    return BrakingVerification(**values, brake=brake)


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
