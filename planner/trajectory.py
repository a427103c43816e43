"""The one result type of every planner, and its dense verification against the limits.

A ``Trajectory`` wraps a ``Motion`` (anything that gives the platform state exactly at any time)
and adds, through the model, the actuator angles, rates and torques; it resamples at a period and
verifies every limit on a dense grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Protocol, cast, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import InvalidInput
from planner.model.drive import NO_DRIVE, Drive
from planner.model.dynamics import actuator_forces, dynamics_model, generalized_forces, motion_terms
from planner.model.kinematics import KinematicState, differential_kinematics
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.model.payload import RANGED, PayloadRange, worst_torque
from planner.sampling import require_period, sample_times
from planner.segment_peaks import evaluation_times, segment_peaks
from planner.torque_speed import FIELD as TORQUE_SPEED
from planner.torque_speed import TorqueSpeed
from planner.unique import in_sorted, unique
from planner.warm_start import WarmStart

__all__ = [
    "LIMIT_ROWS",
    "LIMIT_TOLERANCE",
    "VERIFY_PERIOD",
    "JerkMotion",
    "Limits",
    "Motion",
    "MotionSequence",
    "Trajectory",
    "TrajectorySample",
    "Verification",
    "knows_jerk",
]

FloatArray = NDArray[np.float64]

LIMIT_TOLERANCE = 1e-6  # a returned trajectory keeps every |value| / limit <= 1 + this
# the rows of a limits' scale (``Limits.scaled``, planner.tightening), in order
LIMIT_ROWS = ("torque", "velocity", "acceleration", "jerk", "torque_speed")
VERIFY_PERIOD = 1e-3  # [s] verification samples at least this densely (1 kHz), plus every knot
SAME_POSE = 1e-12  # [rad] one-sided poses this close share their kinematics (``both_sides``)


@dataclass(frozen=True)
class Limits:
    """Symmetric per-actuator limits: |tau_i| <= torque[i] [N m], |theta_dot_i| <= velocity[i]
    [rad/s], optionally |theta_ddot_i| <= acceleration[i] [rad/s^2] and |jerk_i| <= jerk[i]
    [rad/s^3], the RMS torque over a duty cycle at most rms_torque[i] [N m]
    (planner.duty), and |tau_i| within the torque-speed envelope at |theta_dot_i|
    (planner.torque_speed).

    The envelope's last speed is a speed limit: ``velocity`` holds the smaller of the two, so
    every method and check that keeps the velocity limit keeps it."""

    torque: tuple[float, float]
    velocity: tuple[float, float]
    acceleration: tuple[float, float] | None = None
    jerk: tuple[float, float] | None = None
    rms_torque: tuple[float, float] | None = None
    torque_speed: TorqueSpeed | None = None

    def __post_init__(self) -> None:
        for name in ("torque", "velocity", "acceleration", "jerk", "rms_torque"):
            value = getattr(self, name)
            if value is None:
                continue
            if len(value) != 2 or not all(np.isfinite(v) and v > 0 for v in value):
                raise InvalidInput(
                    f"limits.{name} must be two finite values > 0, got {list(value)}",
                    field=f"limits.{name}",
                )
        if self.torque_speed is not None:
            if not isinstance(self.torque_speed, TorqueSpeed):
                raise InvalidInput(
                    f"{TORQUE_SPEED} must be a planner.torque_speed.TorqueSpeed (see "
                    f"planner.torque_speed.torque_speed), got {self.torque_speed!r}",
                    field=TORQUE_SPEED,
                )
            top = self.torque_speed.top_speed
            velocity = (float(min(self.velocity[0], top[0])), float(min(self.velocity[1], top[1])))
            object.__setattr__(self, "velocity", velocity)

    @property
    def stall_torque(self) -> tuple[float, float]:
        """The largest |tau_i| [N m] an actuator may hold at rest: the torque limit, or the
        envelope's torque at speed 0 where it is smaller."""
        if self.torque_speed is None:
            return self.torque
        peak = self.torque_speed.peak
        return float(min(self.torque[0], peak[0])), float(min(self.torque[1], peak[1]))

    def scaled(self, factors: FloatArray) -> Limits:
        """These limits scaled row by row by ``factors`` (5, 2), rows LIMIT_ROWS: torque,
        velocity, acceleration and jerk multiplied, the torque-speed envelope's lines
        (``TorqueSpeed.scaled``); the RMS torque as it is."""

        def scale(value: tuple[float, float] | None, f: FloatArray) -> tuple[float, float] | None:
            return None if value is None else (float(value[0] * f[0]), float(value[1] * f[1]))

        torque, velocity = scale(self.torque, factors[0]), scale(self.velocity, factors[1])
        assert torque is not None and velocity is not None
        return Limits(
            torque,
            velocity,
            scale(self.acceleration, factors[2]),
            scale(self.jerk, factors[3]),
            self.rms_torque,
            None if self.torque_speed is None else self.torque_speed.scaled(factors[4]),
        )


class Motion(Protocol):
    """A platform motion known exactly at any time in ``[0, duration]``."""

    @property
    def duration(self) -> float:
        """Total time [s]."""
        ...

    def knots(self) -> FloatArray:
        """Times [s] where the motion is not smooth, shape (K,): where its acceleration may jump
        (interval ends) or a higher derivative does (a spline's waypoints). Between two knots
        every quantity is smooth in t, which is what ``Trajectory.verify`` relies on."""
        ...

    def platform_state(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """phi [rad], phi_dot [rad/s], phi_ddot [rad/s^2], each (N, 2), at times t (N,) [s].

        At a knot the right-hand limit is returned, the left-hand one with ``left=True``.
        """
        ...


@runtime_checkable
class JerkMotion(Motion, Protocol):
    """A motion that also knows its actuator jerk exactly (collocation, ruckig)."""

    def actuator_jerk(self, t: FloatArray, left: bool = False) -> FloatArray:
        """d^3 theta / dt^3 [rad/s^3], shape (N, 2), at times t (N,) [s]."""
        ...


def knows_jerk(motion: Motion) -> bool:
    """``isinstance(motion, JerkMotion)``, from its class's method: a check the dense check
    makes at every evaluation, where the protocol's own ``isinstance`` takes some 10 us (it
    inspects every member of the protocol each time)."""
    return callable(getattr(type(motion), "actuator_jerk", None))


@dataclass(frozen=True)
class MotionSequence:
    """Motions played one after the other (a linear path stops at every interior waypoint)."""

    parts: tuple[Motion, ...]

    @property
    def starts(self) -> FloatArray:
        """Start time [s] of each part, shape (P,)."""
        return np.concatenate([[0.0], np.cumsum([m.duration for m in self.parts])[:-1]])

    @property
    def duration(self) -> float:
        return float(sum(m.duration for m in self.parts))

    def knots(self) -> FloatArray:
        return unique(
            np.concatenate([m.knots() + t0 for m, t0 in zip(self.parts, self.starts, strict=True)])
        )

    def platform_state(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        t = np.asarray(t, dtype=float)
        starts = self.starts
        # at a part's start the value from the right is that part's (numpy's default side is
        # "left", which gave the previous part's end for both one-sided values: the dense check
        # then never saw a linear path's state just after it leaves a waypoint)
        index = np.searchsorted(starts, t, side="left" if left else "right")
        part = np.clip(index - 1, 0, len(self.parts) - 1)
        out = [np.empty((len(t), 2)) for _ in range(3)]
        for k in unique(part):
            mask = part == k
            values = self.parts[k].platform_state(t[mask] - starts[k], left)
            for o, v in zip(out, values, strict=True):
                o[mask] = v
        return out[0], out[1], out[2]


@dataclass(frozen=True)
class TrajectorySample:
    """A trajectory sampled at N times. Angles [rad], rates [rad/s], [rad/s^2], torque [N m].

    time: (N,); every other field (N, 2).
    """

    time: FloatArray
    phi: FloatArray
    phi_dot: FloatArray
    phi_ddot: FloatArray
    theta: FloatArray
    theta_dot: FloatArray
    theta_ddot: FloatArray
    torque: FloatArray  # the actuators' own: the mechanism's and the drive's (planner.model.drive)


@dataclass(frozen=True)
class Verification:
    """Largest |value| / limit per actuator over the whole trajectory (``Trajectory.verify``);
    ok when all <= 1 + LIMIT_TOLERANCE."""

    ok: bool
    max_torque_ratio: tuple[float, float]
    max_velocity_ratio: tuple[float, float]
    max_acceleration_ratio: tuple[float, float] | None
    max_jerk_ratio: tuple[float, float] | None  # only for motions that know their jerk
    sample_period: float  # [s] of the uniform part of the check (every knot is checked too)
    samples: int  # evaluations of the trajectory the check made
    returned_samples: int = 0  # of those, the samples handed to the caller (``covering``)
    effort: float | None = None  # [N^2 m^2 s] integral of |tau|^2 dt from the same samples
    # [N^2 m^2 s] per actuator, the integral of tau_i^2 dt on the check's own segments
    # (``Trajectory.torque_squared``'s, made by ``verify`` of this very motion only; None from a
    # check combined of parts or over a payload box): what the duty's RMS takes (planner.duty)
    torque_squared: tuple[float, float] | None = None
    # with a payload range: per actuator, the parameter values (mass [kg], radius [m], cog
    # height [m]) of the largest torque over the box on the check's samples
    worst_payload: tuple[dict[str, float], dict[str, float]] | None = None
    # with a torque-speed envelope: the largest ``TorqueSpeed.ratio`` per actuator (<= 1 inside)
    max_envelope_ratio: tuple[float, float] | None = None

    def redone(self, trajectory: Trajectory, limits: Limits) -> Verification:
        """The same kind of check of ``trajectory`` (a re-solve of the one this checked)
        against ``limits``: ``trajectory.verify(limits)``; a subclass that excuses part of a
        motion excuses it again."""
        return trajectory.verify(limits)

    def envelope_ratios(self, sample: TrajectorySample, limits: Limits) -> FloatArray:
        """The torque-speed envelope's ratio (N, 2) of each of ``sample``'s states, which
        ``covering`` holds to the limit (a subclass that excuses part of a motion, 0 there)."""
        assert limits.torque_speed is not None
        return limits.torque_speed.ratio(sample.torque, sample.theta_dot)

    def covering(self, sample: TrajectorySample, limits: Limits) -> Verification:
        """This check extended to ``sample``, the states a caller returns: each ratio is the
        larger of the two, so what is returned is within what the check reports."""

        def worst(
            ratio: tuple[float, float] | None, values: FloatArray, bound: Any
        ) -> tuple[float, float] | None:
            if ratio is None or bound is None or len(values) == 0:
                return ratio
            peak = np.abs(values).max(axis=0) / np.asarray(bound, dtype=float)
            return float(max(ratio[0], peak[0])), float(max(ratio[1], peak[1]))

        tau = worst(self.max_torque_ratio, sample.torque, limits.torque)
        vel = worst(self.max_velocity_ratio, sample.theta_dot, limits.velocity)
        acc = worst(self.max_acceleration_ratio, sample.theta_ddot, limits.acceleration)
        env = self.max_envelope_ratio
        if limits.torque_speed is not None and len(sample.time):
            env = worst(env or (0.0, 0.0), self.envelope_ratios(sample, limits), (1.0, 1.0))
        assert tau is not None and vel is not None
        largest = max(
            *tau,
            *vel,
            *(acc or (0.0, 0.0)),
            *(self.max_jerk_ratio or (0.0, 0.0)),
            *(env or (0.0, 0.0)),
        )
        return replace(
            self,
            ok=largest <= 1.0 + LIMIT_TOLERANCE,
            max_torque_ratio=tau,
            max_velocity_ratio=vel,
            max_acceleration_ratio=acc,
            max_envelope_ratio=env,
            samples=self.samples + len(sample.time),
            returned_samples=len(sample.time),
        )


@dataclass(frozen=True)
class Trajectory:
    """What every planner returns.

    ``waypoint_times``: (K,) [s]; ``stats``: solver statistics (``solve_time`` [s],
    ``gridpoints``, ``iterations``, ``objective_value``, ``solver_status`` and method extras).
    ``verification``: the dense check the planner made of this trajectory against the
    problem's limits (``verify``), so that nobody needs to make it again. ``samples``: the
    trajectory every ``sample_period`` when ``plan`` was asked for them, each within the limits
    (``planner.problem.sampled_within_limits``) and covered by ``verification``.
    """

    motion: Motion
    method: str
    objective: str
    model: str
    waypoint_times: FloatArray
    mech: Mechanism = TABLE1
    mode: WorkingMode = DEFAULT_WORKING_MODE
    gravity: bool = True
    drive: Drive = NO_DRIVE  # its terms are part of every torque (``TrajectorySample.torque``)
    # the payload's ranges: ``verify`` checks the torque over the whole box (the samples hold
    # ``mech``'s, the box's upper corner)
    payload: PayloadRange | None = None
    stats: dict[str, Any] = field(default_factory=dict)
    verification: Verification | None = None  # the planner's own dense check, when it made one
    samples: TrajectorySample | None = None  # at the caller's period, checked (plan(sample_period))
    # the solver's optimum, for the next plan of the same shape to start from (planner.warm_start)
    warm_start: WarmStart | None = None

    @property
    def duration(self) -> float:
        """Total time [s]."""
        return self.motion.duration

    def at(self, times: ArrayLike, left: bool = False) -> TrajectorySample:
        """The exact state at times (N,) [s], clipped to [0, duration]."""
        t: FloatArray = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        return self._sample(t, *self.platform(t, left))

    def platform(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray, KinematicState]:
        """The motion's platform state (phi, phi_dot, phi_ddot, each (N, 2)) at times t (N,) [s]
        and the kinematics of its poses in this trajectory's mechanism and working mode: the
        motion's own where it solved them on the way (a motion in actuator space, which finds
        its poses by forward kinematics: ``platform_state_and_kinematics``), else solved here.
        The same numbers either way: the same closures of the same poses."""
        phi, phi_dot, phi_ddot, state = self._platform(t, left)
        if state is None:
            state = differential_kinematics(phi, self.mech, self.mode, field="trajectory")
        return phi, phi_dot, phi_ddot, state

    def _platform(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray, KinematicState | None]:
        """``platform``, its kinematics None where the motion does not solve them itself."""
        motion = self.motion
        solved = getattr(motion, "platform_state_and_kinematics", None)
        if (
            solved is not None
            and getattr(motion, "mech", None) == self.mech
            and getattr(motion, "mode", None) == self.mode
        ):
            phi, phi_dot, phi_ddot, state = solved(t, left)
            return phi, phi_dot, phi_ddot, state
        return (*motion.platform_state(t, left), None)

    def _sample(
        self,
        t: FloatArray,
        phi: FloatArray,
        phi_dot: FloatArray,
        phi_ddot: FloatArray,
        state: KinematicState | None = None,
    ) -> TrajectorySample:
        """The sample of platform states (N, 2) at t (N,), from their kinematics ``state`` when
        the caller has it already."""
        if state is None:
            state = differential_kinematics(phi, self.mech, self.mode, field="trajectory")
        terms = motion_terms(state, phi, phi_dot, phi_ddot, self.model, self.mech, self.gravity)
        theta_dot, theta_ddot, torque = terms.theta1, terms.theta2, terms.total
        if not self.drive.is_zero:
            torque = torque + self.drive.torque(theta_dot, theta_ddot)
        return TrajectorySample(
            t, phi, phi_dot, phi_ddot, state.theta, theta_dot, theta_ddot, torque
        )

    def both_sides(
        self, t: FloatArray, left_at: NDArray[np.intp]
    ) -> tuple[TrajectorySample, TrajectorySample]:
        """The state at times t (N,) [s] in [0, duration] from the right, and at ``t[left_at]``
        from the left. A motion's pose is continuous, only its rates jump at a knot, so the left
        values take the right ones' kinematics (theta, J, H: the costly part) where the two
        poses agree to SAME_POSE, and solve their own elsewhere."""
        phi, phi_dot, phi_ddot, state = self.platform(t)
        shared = KinematicState(
            state.theta[left_at], state.jacobian[left_at], state.hessian[left_at]
        )
        left_state: KinematicState | None = shared
        if left_at.size:
            left_phi, left_dot, left_ddot, own = self._platform(t[left_at], left=True)
            if not np.all(np.abs(left_phi - phi[left_at]) <= SAME_POSE):
                left_state = own  # None: solved for the left poses (``_sample``)
        else:  # a motion need not take an empty set of times
            left_phi, left_dot, left_ddot = phi[left_at], phi_dot[left_at], phi_ddot[left_at]
        return (
            self._sample(t, phi, phi_dot, phi_ddot, state),
            self._sample(t[left_at], left_phi, left_dot, left_ddot, left_state),
        )

    def resample(self, period: float) -> TrajectorySample:
        """Samples every ``period`` [s] from 0, and at the final time (planner.sampling)."""
        require_period(period)
        return self.at(sample_times(self.duration, period))

    def dense_times(
        self, period: float = VERIFY_PERIOD, knots: FloatArray | None = None
    ) -> FloatArray:
        """Every knot, and between two knots further apart than ``period`` [s] equally spaced
        times at most ``period`` apart: sorted, shape (M,), no gap above ``period``.
        ``knots``: the motion's, when the caller has them already."""
        knots = self.motion.knots() if knots is None else knots
        knots = unique(np.concatenate([[0.0, self.duration], knots]))
        knots = knots[(knots >= 0.0) & (knots <= self.duration)]
        gaps = np.diff(knots)
        cuts = np.ceil(gaps / period * (1.0 - 1e-12)).astype(int)
        extra = np.maximum(cuts - 1, 0)  # times inside each gap
        if not extra.any():
            return knots
        gap = np.repeat(np.arange(len(gaps)), extra)
        k = np.arange(len(gap)) - np.repeat(np.cumsum(extra) - extra, extra) + 1  # 1 .. cuts - 1
        return unique(np.concatenate([knots, knots[gap] + gaps[gap] * k / cuts[gap]]))

    def check_times(
        self, period: float = VERIFY_PERIOD, include: ArrayLike | None = None
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """The segment ends of the dense check and which of them are knots, each (M,).

        The ends are every knot, the times ``include`` and, between knots further apart than
        2 ``period`` [s], equally spaced times at most that far apart; ``verify`` evaluates each
        segment's two ends and its midpoint, so no two evaluated times are more than ``period``
        apart (their ``evaluation_times``).
        """
        knots = unique(self.motion.knots())
        t = self.dense_times(2.0 * period, knots)
        if include is not None:
            extra = np.clip(np.asarray(include, dtype=float).ravel(), 0.0, self.duration)
            t = unique(np.concatenate([t, extra]))
        return t, in_sorted(t, knots)

    def verify(
        self,
        limits: Limits,
        period: float = VERIFY_PERIOD,
        include: ArrayLike | None = None,
    ) -> Verification:
        """The largest ratio of every limited quantity over the whole of [0, duration].

        The check's segments end at every knot (both one-sided values are taken there), at the
        times ``include`` (the samples a caller returns) and at most 2 ``period`` [s] apart
        (``check_times``); each segment is evaluated at its ends and its midpoint, so at least
        every ``period``. No knot lies inside a segment, so every quantity is smooth there: a
        peak near a limit on the segment is located by the parabola through those three values
        and, more closely, by a second parabola about its vertex, and the quantity is evaluated
        there (``planner.segment_peaks``). A peak between samples, where the samples themselves stay
        below the limit, is therefore found, not missed.

        With a payload range the torque checked is the largest over the whole box
        (``planner.model.payload``), and ``worst_payload`` names where it is reached.

        A jerk limit is checked for motions that know their jerk (``JerkMotion``); for any
        other, asking for one raises InvalidInput rather than passing unchecked.
        """
        t, is_knot = self.check_times(period, include)
        if limits.jerk is not None and not knows_jerk(self.motion):
            raise InvalidInput(
                f"this {self.method} trajectory does not know its jerk, so limits.jerk "
                "cannot be checked: leave it out or plan with a method that bounds jerk",
                field="limits.jerk",
            )
        bounds = {
            "torque": limits.torque,
            "theta_dot": limits.velocity,
            "theta_ddot": limits.acceleration,
            "jerk": limits.jerk,
        }
        checked = {name: np.asarray(b, dtype=float) for name, b in bounds.items() if b is not None}
        if limits.torque_speed is not None:  # a ratio already: bound 1
            checked["envelope"] = np.ones(2)

        def values(
            times: FloatArray, left_at: NDArray[np.intp], names: Any
        ) -> tuple[dict[str, FloatArray], dict[str, FloatArray]]:
            return self._limited_values(times, left_at, names, True, limits.torque_speed)

        worst, evaluations, squares = segment_peaks(values, t, is_knot, checked)
        boxed = self.payload is not None and not self.payload.is_empty
        ratios = {name: (float(worst[name][0]), float(worst[name][1])) for name in checked}
        largest = max(max(r) for r in ratios.values())
        return Verification(
            worst_payload=self._worst_payload(t),
            ok=largest <= 1.0 + LIMIT_TOLERANCE,
            max_torque_ratio=ratios["torque"],
            max_velocity_ratio=ratios["theta_dot"],
            max_acceleration_ratio=ratios.get("theta_ddot"),
            max_jerk_ratio=ratios.get("jerk"),
            max_envelope_ratio=ratios.get("envelope"),
            sample_period=period,
            samples=evaluations,
            # over a payload box the squares are of the box's largest torques, not a motion's
            effort=None if squares is None or boxed else float(squares.sum()),
            torque_squared=(
                None if squares is None or boxed else (float(squares[0]), float(squares[1]))
            ),
        )

    def _worst_payload(self, t: FloatArray) -> tuple[dict[str, float], dict[str, float]] | None:
        """With a payload range, the parameter values of each actuator's largest torque over
        the box at the check's evaluation times (segment ends ``t`` and midpoints)."""
        if self.payload is None or self.payload.is_empty:
            return None
        size, where = self._box_torque(self.at(evaluation_times(t)))
        out = []
        for i in range(2):
            n = int(np.argmax(size[:, i]))
            out.append({name: float(where[n, i, k]) for k, name in enumerate(RANGED)})
        return out[0], out[1]

    def _box_torque(self, sample: TrajectorySample) -> tuple[FloatArray, FloatArray]:
        """The largest |tau| (N, 2) over the payload box at ``sample``'s states, and where
        (``planner.model.payload.worst_torque``)."""
        assert self.payload is not None
        state = differential_kinematics(sample.phi, self.mech, self.mode, field="trajectory")
        drive = self.drive.torque(sample.theta_dot, sample.theta_ddot)

        def torque_of(mech: Mechanism) -> FloatArray:
            q = generalized_forces(
                dynamics_model(self.model, mech),
                sample.phi,
                sample.phi_dot,
                sample.phi_ddot,
                self.gravity,
            )
            return actuator_forces(state, q) + drive

        return worst_torque(torque_of, self.mech, self.payload)

    def _limited_values(
        self,
        t: FloatArray,
        left_at: NDArray[np.intp],
        names: Any,
        box: bool = False,
        envelope: TorqueSpeed | None = None,
    ) -> tuple[dict[str, FloatArray], dict[str, FloatArray]]:
        """|value| of each limited quantity in ``names`` at times t (N,) [s] from the right,
        (N, 2) each, and at ``t[left_at]`` from the left, (L, 2) each; with ``box`` and a
        payload range, the torque's largest over the box; "envelope": ``envelope``'s ratio
        of that torque at theta_dot."""
        samples = self.both_sides(t, left_at)
        out: list[dict[str, FloatArray]] = []
        boxed = box and self.payload is not None and not self.payload.is_empty
        for sample, left, times in zip(samples, (False, True), (t, t[left_at]), strict=True):
            own = [name for name in names if name not in ("jerk", "envelope")]
            values = {name: np.abs(getattr(sample, name)) for name in own}
            torque = np.abs(sample.torque)
            if boxed and len(times) and ("torque" in values or "envelope" in names):
                torque = self._box_torque(sample)[0]
                if "torque" in values:
                    values["torque"] = torque
            if "envelope" in names:
                assert envelope is not None
                values["envelope"] = (
                    envelope.ratio(torque, sample.theta_dot) if len(times) else np.zeros((0, 2))
                )
            if "jerk" in names:
                motion = cast(JerkMotion, self.motion)  # verify checked it (knows_jerk)
                jerk = motion.actuator_jerk(times, left) if times.size else np.zeros((0, 2))
                values["jerk"] = np.abs(jerk)
            out.append(values)
        return out[0], out[1]

    def effort(self, period: float = VERIFY_PERIOD) -> float:
        """Integral of |tau|^2 dt [N^2 m^2 s]: Simpson's rule on the segments of the dense check
        (``check_times``), each with its own one-sided values, so jumps at knots cost no
        accuracy. ``verify`` computes the same from its own samples (``Verification.effort``).
        """
        return float(self.torque_squared(period).sum())

    def torque_squared(self, period: float = VERIFY_PERIOD) -> FloatArray:
        """Integral of tau_i^2 dt per actuator (2,) [N^2 m^2 s], as ``effort`` computes it.

        Simpson's rule on segments at most 2 ``period`` long that end at every knot, each with
        its own one-sided values: tau^2 is smooth on each, so the error is of order
        ``segment^4`` times its fourth derivative (below 1e-9 relative on the paper's paths at
        the default period). A drive's Coulomb friction jumps where an actuator reverses
        between knots, which costs at most that segment's share of the jump.
        """
        t, is_knot = self.check_times(period)
        unbounded = {"torque": np.full(2, np.inf)}
        squares = segment_peaks(self._limited_values, t, is_knot, unbounded)[2]
        assert squares is not None  # torque is among the quantities
        return squares
