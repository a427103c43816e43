"""The one result type of every planner, and its dense verification against the limits.

A ``Trajectory`` wraps a ``Motion`` (anything that gives the platform state exactly at any time)
and adds, through the model, the actuator angles, rates and torques; it resamples at a period and
verifies every limit on a dense grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.dynamics import actuator_forces, dynamics_model, generalized_forces
from planner.errors import InvalidInput
from planner.kinematics import actuator_rates, differential_kinematics
from planner.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode

__all__ = [
    "LIMIT_TOLERANCE",
    "VERIFY_PERIOD",
    "JerkMotion",
    "Limits",
    "Motion",
    "MotionSequence",
    "Trajectory",
    "TrajectorySample",
    "Verification",
]

FloatArray = NDArray[np.float64]

LIMIT_TOLERANCE = 1e-6  # a returned trajectory keeps every |value| / limit <= 1 + this
VERIFY_PERIOD = 1e-3  # [s] verification samples at least this densely (1 kHz), plus every knot


@dataclass(frozen=True)
class Limits:
    """Symmetric per-actuator limits: |tau_i| <= torque[i] [N m], |theta_dot_i| <= velocity[i]
    [rad/s], optionally |theta_ddot_i| <= acceleration[i] [rad/s^2] and |jerk_i| <= jerk[i]
    [rad/s^3]."""

    torque: tuple[float, float]
    velocity: tuple[float, float]
    acceleration: tuple[float, float] | None = None
    jerk: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("torque", "velocity", "acceleration", "jerk"):
            value = getattr(self, name)
            if value is None:
                continue
            if len(value) != 2 or not all(np.isfinite(v) and v > 0 for v in value):
                raise InvalidInput(
                    f"limits.{name} must be two finite values > 0, got {list(value)}",
                    field=f"limits.{name}",
                )

    def scaled(self, factors: FloatArray) -> Limits:
        """These limits with torque, velocity, acceleration and jerk multiplied row by row by
        ``factors`` (4, 2)."""

        def scale(value: tuple[float, float] | None, f: FloatArray) -> tuple[float, float] | None:
            return None if value is None else (float(value[0] * f[0]), float(value[1] * f[1]))

        torque, velocity = scale(self.torque, factors[0]), scale(self.velocity, factors[1])
        assert torque is not None and velocity is not None
        return Limits(
            torque,
            velocity,
            scale(self.acceleration, factors[2]),
            scale(self.jerk, factors[3]),
        )


class Motion(Protocol):
    """A platform motion known exactly at any time in ``[0, duration]``."""

    @property
    def duration(self) -> float:
        """Total time [s]."""
        ...

    def knots(self) -> FloatArray:
        """Times [s] where the motion's acceleration may jump (interval ends), shape (K,)."""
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
        return np.unique(
            np.concatenate([m.knots() + t0 for m, t0 in zip(self.parts, self.starts, strict=True)])
        )

    def platform_state(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        t = np.asarray(t, dtype=float)
        starts = self.starts
        index = np.searchsorted(starts, t, side="left") if left else np.searchsorted(starts, t)
        part = np.clip(index - 1, 0, len(self.parts) - 1)
        out = [np.empty((len(t), 2)) for _ in range(3)]
        for k in np.unique(part):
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
    torque: FloatArray


@dataclass(frozen=True)
class Verification:
    """Largest |value| / limit per actuator on a dense resampling; ok when all <= 1 + tol."""

    ok: bool
    max_torque_ratio: tuple[float, float]
    max_velocity_ratio: tuple[float, float]
    max_acceleration_ratio: tuple[float, float] | None
    max_jerk_ratio: tuple[float, float] | None  # only for motions that know their jerk
    sample_period: float  # [s] of the uniform part of the check (every knot is checked too)
    samples: int


@dataclass(frozen=True)
class Trajectory:
    """What every planner returns.

    ``waypoint_times``: (K,) [s]; ``stats``: solver statistics (``solve_time`` [s],
    ``gridpoints``, ``iterations``, ``objective_value``, ``solver_status`` and method extras).
    """

    motion: Motion
    method: str
    objective: str
    model: str
    waypoint_times: FloatArray
    mech: Mechanism = TABLE1
    mode: WorkingMode = DEFAULT_WORKING_MODE
    gravity: bool = True
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Total time [s]."""
        return self.motion.duration

    def at(self, times: ArrayLike, left: bool = False) -> TrajectorySample:
        """The exact state at times (N,) [s], clipped to [0, duration]."""
        t: FloatArray = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        phi, phi_dot, phi_ddot = self.motion.platform_state(t, left)
        state = differential_kinematics(phi, self.mech, self.mode, field="trajectory")
        theta_dot, theta_ddot = actuator_rates(state, phi_dot, phi_ddot)
        q = generalized_forces(
            dynamics_model(self.model, self.mech), phi, phi_dot, phi_ddot, self.gravity
        )
        torque = actuator_forces(state, q)
        return TrajectorySample(
            t, phi, phi_dot, phi_ddot, state.theta, theta_dot, theta_ddot, torque
        )

    def resample(self, period: float) -> TrajectorySample:
        """Samples every ``period`` [s] from 0, and at the final time."""
        if not (np.isfinite(period) and period > 0):
            raise InvalidInput(f"sample period must be > 0 s, got {period}", field="sample_period")
        count = int(np.floor(self.duration / period + 1e-9))
        t = np.arange(count + 1) * period
        if self.duration - t[-1] > 1e-9 * max(1.0, self.duration):
            t = np.append(t, self.duration)
        return self.at(t)

    def dense_times(self, period: float = VERIFY_PERIOD) -> FloatArray:
        """Every knot and a uniform grid of at most ``period`` [s], sorted, shape (M,)."""
        count = max(2, int(np.ceil(self.duration / period)) + 1)
        return np.unique(
            np.concatenate([np.linspace(0, self.duration, count), self.motion.knots()])
        )

    def verify(self, limits: Limits, period: float = VERIFY_PERIOD) -> Verification:
        """Check every limit at every knot (both one-sided limits) and every ``period`` [s].

        A jerk limit is checked for motions that know their jerk (``JerkMotion``); for any
        other, asking for one raises InvalidInput rather than passing unchecked.
        """
        t = self.dense_times(period)
        right, left = self.at(t), self.at(t, left=True)

        def ratio(name: str, bound: tuple[float, float] | None) -> tuple[float, float] | None:
            if bound is None:
                return None
            values = np.maximum(np.abs(getattr(right, name)), np.abs(getattr(left, name)))
            worst = values.max(axis=0) / np.asarray(bound)
            return float(worst[0]), float(worst[1])

        tau = ratio("torque", limits.torque)
        vel = ratio("theta_dot", limits.velocity)
        acc = ratio("theta_ddot", limits.acceleration)
        jerk = None
        if limits.jerk is not None:
            if not isinstance(self.motion, JerkMotion):
                raise InvalidInput(
                    f"this {self.method} trajectory does not know its jerk, so limits.jerk "
                    "cannot be checked: leave it out or plan with a method that bounds jerk",
                    field="limits.jerk",
                )
            values = np.maximum(
                np.abs(self.motion.actuator_jerk(t)), np.abs(self.motion.actuator_jerk(t, True))
            ).max(axis=0) / np.asarray(limits.jerk)
            jerk = (float(values[0]), float(values[1]))
        assert tau is not None and vel is not None
        worst = max(*tau, *vel, *(acc or (0.0, 0.0)), *(jerk or (0.0, 0.0)))
        return Verification(
            ok=worst <= 1.0 + LIMIT_TOLERANCE,
            max_torque_ratio=tau,
            max_velocity_ratio=vel,
            max_acceleration_ratio=acc,
            max_jerk_ratio=jerk,
            sample_period=period,
            samples=2 * len(t),
        )

    def effort(self, period: float = VERIFY_PERIOD / 4) -> float:
        """Integral of |tau|^2 dt [N^2 m^2 s]: trapezoidal rule between the dense times, each
        interval with its own one-sided values, so jumps at knots cost no accuracy."""
        t = self.dense_times(period)
        start = np.sum(self.at(t[:-1]).torque ** 2, axis=1)
        end = np.sum(self.at(t[1:], left=True).torque ** 2, axis=1)
        return float(np.sum(np.diff(t) * (start + end) / 2))
