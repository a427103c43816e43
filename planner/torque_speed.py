"""The torque-speed envelope of each actuator (``limits.torque_speed``).

A drive's peak torque falls with its speed: ``|tau_i| <= envelope_i(|theta_dot_i|)``, piecewise
linear through points ``(speed, torque)`` from speed 0, and nothing beyond the last speed.
The curve must be concave (flat, then falling ever faster): a concave piecewise-linear curve is
exactly the minimum of the lines through its segments, so the envelope is the rows

    |tau_i| + b_k |theta_dot_i| <= a_k    for every segment k,    |theta_dot_i| <= last speed,

each linear in (tau, |theta_dot|): collocation imposes them exactly, the path methods through a
conservative tangent of ``sqrt(x)`` (``planner.planners.path_problem``). A curve that is not
concave (a convex kink: the torque falls more slowly after a point than before it) is refused,
naming the point: its greatest concave minorant is not unique, and choosing one would silently
take torque from the user's drive; a concave curve under it is the user's to give.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput

__all__ = ["CONCAVITY_TOLERANCE", "FIELD", "MAX_POINTS", "TorqueSpeed", "torque_speed"]

FloatArray = NDArray[np.float64]
FIELD = "limits.torque_speed"
CONCAVITY_TOLERANCE = 1e-9  # [-] relative: a slope this much flatter than the last is a rounding
MAX_POINTS = 64  # points per curve at the most


@dataclass(frozen=True, eq=False)
class TorqueSpeed:
    """One concave curve per actuator: ``points[i]`` (P_i, 2), speeds [rad/s] from 0, strictly
    increasing, torques [N m] > 0, non-increasing and concave. Built (and checked) by
    ``torque_speed``; equal to another with the same points."""

    points: tuple[FloatArray, FloatArray]

    def _key(self) -> tuple[tuple[float, ...], ...]:
        return tuple(tuple(p.ravel().tolist()) for p in self.points)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, TorqueSpeed) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    @property
    def top_speed(self) -> FloatArray:
        """The last speed of each curve (2,) [rad/s]: a speed limit."""
        return np.array([p[-1, 0] for p in self.points])

    @property
    def peak(self) -> FloatArray:
        """The torque at speed 0 of each curve (2,) [N m], the envelope's largest."""
        return np.array([p[0, 1] for p in self.points])

    def lines(self) -> tuple[FloatArray, FloatArray]:
        """The segments' lines ``|tau_i| <= a[k, i] - b[k, i] |theta_dot_i|``: a [N m] > 0 and
        b [N m s/rad] >= 0, each (K, 2), K the larger segment count (the shorter curve's last
        line repeated). Their minimum is the envelope on [0, top_speed]."""
        out = []
        for p in self.points:
            b = -np.diff(p[:, 1]) / np.diff(p[:, 0]) + 0.0  # no -0.0
            out.append((p[:-1, 1] + b * p[:-1, 0], b))
        k = max(len(a) for a, _ in out)
        a, b = (
            np.column_stack([np.pad(v[j], (0, k - len(v[j])), mode="edge") for v in out])
            for j in (0, 1)
        )
        return a, b

    def torque_at(self, speed: FloatArray) -> FloatArray:
        """The envelope's torque [N m] at |speed| (N, 2) [rad/s]; 0 beyond the top speed."""
        speed = np.abs(np.asarray(speed, dtype=float))
        out = np.empty_like(speed)
        for i, p in enumerate(self.points):
            out[:, i] = np.where(
                speed[:, i] <= p[-1, 0], np.interp(speed[:, i], p[:, 0], p[:, 1]), 0.0
            )
        return out

    def ratio(self, torque: FloatArray, speed: FloatArray) -> FloatArray:
        """How far each state is into the envelope, (N, 2) [-]: the largest of
        ``(|tau| + b_k |theta_dot|) / a_k`` over the segments, <= 1 where |tau| is within the
        envelope at |theta_dot| up to the top speed. The top speed itself is a velocity limit
        (``Limits.velocity`` holds it), checked as one. ``torque``, ``speed`` (N, 2) [N m],
        [rad/s]."""
        tau, rate = np.abs(torque), np.abs(speed)
        a, b = self.lines()
        return ((tau[None] + b[:, None, :] * rate[None]) / a[:, None, :]).max(axis=0)

    def scaled(self, factors: Any) -> TorqueSpeed:
        """The envelope tightened by ``factors[i]`` (<= 1) for actuator i: every line's a times
        the factor, its b kept (every point's speed and torque times it: still concave), so a
        state's ``ratio`` grows by exactly 1 / factor. Scaling the torques alone would move the
        curve's low end, near the top speed, by almost nothing."""
        first, second = (p * float(f) for p, f in zip(self.points, factors, strict=True))
        return TorqueSpeed((first, second))

    def as_lists(self, speed_unit: float = 1.0) -> list[list[list[float]]]:
        """Both curves as [[speed, torque], ...], speeds divided by ``speed_unit`` [rad/s per
        unit]."""
        return [[[float(s / speed_unit), float(t)] for s, t in p] for p in self.points]


def torque_speed(value: Any, speed_unit: float = 1.0, unit_name: str = "rad/s") -> TorqueSpeed:
    """The envelope of ``value``: one curve ``[[speed, torque], ...]`` for both actuators, or a
    pair of them (actuator 1, actuator 2); speeds in units of ``speed_unit`` [rad/s] (named
    ``unit_name`` in messages), torques [N m]. InvalidInput naming ``limits.torque_speed`` and
    the offending point's index where a curve is malformed, not decreasing or not concave."""
    if not isinstance(value, list | tuple) or not value:
        raise InvalidInput(
            f"{FIELD} must be a list of [speed, torque] points, or a pair of such lists, "
            f"got {value!r}",
            field=FIELD,
        )
    pair = isinstance(value[0], list | tuple | np.ndarray) and any(
        isinstance(p, list | tuple | np.ndarray) for p in value[0]
    )
    if pair and len(value) != 2:
        raise InvalidInput(
            f"{FIELD} takes one curve for both actuators or two (one per actuator), got "
            f"{len(value)} curves",
            field=FIELD,
        )
    curves = list(value) if pair else [value, value]
    points = tuple(
        _curve(curve, speed_unit, unit_name, f" (actuator {i + 1})" if pair else "")
        for i, curve in enumerate(curves)
    )
    return TorqueSpeed(points)  # type: ignore[arg-type]


def _curve(curve: Any, speed_unit: float, unit_name: str, whose: str) -> FloatArray:
    """One checked curve (P, 2) in SI."""

    def refuse(message: str, index: int | None) -> InvalidInput:
        where = "" if index is None else f"[{index}]"
        return InvalidInput(f"{FIELD}{whose}{where}: {message}", field=FIELD, index=index)

    if not isinstance(curve, list | tuple | np.ndarray) or not 2 <= len(curve) <= MAX_POINTS:
        size = len(curve) if isinstance(curve, list | tuple | np.ndarray) else 0
        raise refuse(
            f"a curve needs 2 to {MAX_POINTS} [speed, torque] points, got {size}",
            min(size, MAX_POINTS),  # the first point missing, or the first too many
        )
    rows = []
    for j, point in enumerate(curve):
        ok = isinstance(point, list | tuple | np.ndarray) and len(point) == 2
        numbers = ok and all(
            isinstance(v, int | float | np.floating) and not isinstance(v, bool) for v in point
        )
        if not numbers or not all(math.isfinite(float(v)) for v in point):
            raise refuse(f"each point is [speed, torque], two finite numbers, got {point!r}", j)
        rows.append((float(point[0]), float(point[1])))
    p = np.array(rows)
    if p[0, 0] != 0.0:
        raise refuse(f"the first speed must be 0 (the stall torque), got {p[0, 0]:g}", 0)
    for j in range(1, len(p)):
        if p[j, 0] <= p[j - 1, 0]:
            raise refuse(
                f"speeds must increase strictly: {p[j, 0]:g} {unit_name} follows "
                f"{p[j - 1, 0]:g} {unit_name}",
                j,
            )
    for j in range(len(p)):
        if p[j, 1] <= 0.0:
            raise refuse(f"torques must be > 0, got {p[j, 1]:g} N m", j)
        if j and p[j, 1] > p[j - 1, 1]:
            raise refuse(
                f"torques must not rise with speed: {p[j, 1]:g} N m follows {p[j - 1, 1]:g} N m",
                j,
            )
    drop = -np.diff(p[:, 1]) / np.diff(p[:, 0])  # >= 0, per unit of speed
    for j in range(1, len(drop)):
        if drop[j] < drop[j - 1] - CONCAVITY_TOLERANCE * max(drop[j - 1], 1e-300):
            raise refuse(
                f"the curve must be concave (its torque falling at least as fast after each "
                f"point as before it): at {p[j, 0]:g} {unit_name} it falls "
                f"{drop[j - 1]:.4g} N m per {unit_name} before and {drop[j]:.4g} after; give a "
                "concave curve below it",
                j,
            )
    return p * np.array([speed_unit, 1.0])
