"""A payload known only within a range: the platform's mass, radius and cog height as intervals.

For a fixed motion (phi, phi_dot, phi_ddot) both dynamics models give every actuator torque as

    ``tau = m (r^2 P + h^2 Q + h R) + tau_drive``

(``planner.model.dynamics``: the inertia is ``m (r^2/4 + h^2)`` and ``m r^2/2`` (rigid_body) or
``m r^2/4`` plus the point mass's ``m |dCOG/dphi|^2 ∝ m h^2`` (paper), the gravity torque
``∝ m h``), P, Q, R depending on the motion alone and the drive's term on none of m, r, h. So,
over the box of (m, r, h):

- tau is affine in m for fixed (r, h), and affine in r^2 for fixed (m, h): its extremes over m
  and over r are at their interval's ends;
- tau is quadratic in h for fixed (m, r), with its vertex at ``h* = -R / (2 Q)``, which depends
  on neither m nor r: its extremes over h are at the interval's ends or at h* where h* lies
  inside.

The largest |tau| over the box is therefore the largest over the four (m, r) corners of the
values at h_low, h_high and, where inside, h* (``worst_torque``): the quadratic is known exactly
from its values at three heights, so h* and tau(h*) are computed, not searched. The box's
corners alone do not suffice: with gravity opposing the inertial torque, |tau| can peak at an
interior cog height.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.mechanism import PARAMETERS, Mechanism

__all__ = ["RANGED", "PayloadRange", "heights", "hull_values", "worst_torque"]

FloatArray = NDArray[np.float64]

RANGED = ("mass", "radius", "cog_height")  # the parameters a range may be given for


@dataclass(frozen=True)
class PayloadRange:
    """Intervals (low, high) of the platform's mass [kg], radius [m] and cog height [m]; None:
    the mechanism's own value. The planners plan the box's upper corner (``nominal``)."""

    mass: tuple[float, float] | None = None
    radius: tuple[float, float] | None = None
    cog_height: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            pair = tuple(float(v) for v in value)
            if len(pair) != 2:
                raise InvalidInput(
                    f"mechanism.{f.name} as a range must be [low, high], got {list(pair)}",
                    field=f"mechanism.{f.name}",
                )
            spec = PARAMETERS[f.name]
            for i, v in enumerate(pair):
                if not spec.admits(v):
                    raise InvalidInput(
                        f"mechanism.{f.name}[{i}] must be in {spec.describe_range()}, got {v!r}",
                        field=f"mechanism.{f.name}",
                        index=i,
                    )
            if not pair[0] <= pair[1]:
                raise InvalidInput(
                    f"mechanism.{f.name} as a range must be [low, high] with low <= high, got "
                    f"{list(pair)}",
                    field=f"mechanism.{f.name}",
                )
            object.__setattr__(self, f.name, pair)

    @property
    def is_empty(self) -> bool:
        """Whether no parameter has a range."""
        return all(getattr(self, name) is None for name in RANGED)

    def interval(self, name: str, mech: Mechanism) -> tuple[float, float]:
        """The interval of parameter ``name``: its range, or (value, value) of ``mech``."""
        value: tuple[float, float] | None = getattr(self, name)
        own = float(getattr(mech, name))
        return (own, own) if value is None else value

    def nominal(self, mech: Mechanism) -> Mechanism:
        """``mech`` with every ranged parameter at its upper end: what the planners plan."""
        return replace(mech, **{name: self.interval(name, mech)[1] for name in RANGED})


def heights(low: float, high: float) -> tuple[float, ...]:
    """The three heights the quadratic in h is fitted on (one where the interval is a point)."""
    return (low,) if low == high else (low, 0.5 * (low + high), high)


def worst_torque(
    torque_of: object, mech: Mechanism, payload: PayloadRange
) -> tuple[FloatArray, FloatArray]:
    """The largest |tau| (N, 2) [N m] over the payload box at each state, and the parameter
    values (N, 2, 3) (mass [kg], radius [m], cog height [m]) where each is reached.

    ``torque_of(mech)`` gives the actuator torque (N, 2) of the same states under mechanism
    ``mech`` (the drive's terms included): it is called for the four (m, r) corners at three
    cog heights each (module docstring).
    """
    assert callable(torque_of)
    masses = sorted(set(payload.interval("mass", mech)))
    radii = sorted(set(payload.interval("radius", mech)))
    h_low, h_high = payload.interval("cog_height", mech)
    cog_heights = heights(h_low, h_high)
    best: FloatArray | None = None
    where: FloatArray | None = None
    for m in masses:
        for r in radii:
            values = [
                np.asarray(torque_of(replace(mech, mass=m, radius=r, cog_height=h)), dtype=float)
                for h in cog_heights
            ]
            candidates = [
                (np.abs(v), np.full(v.shape, h)) for v, h in zip(values, cog_heights, strict=True)
            ]
            if len(cog_heights) == 3:
                candidates.append(_vertex(values, h_low, h_high))
            for size, h in candidates:
                if best is None or where is None:
                    best = size.copy()
                    where = np.stack([np.full(size.shape, m), np.full(size.shape, r), h], -1)
                    continue
                larger = size > best
                best = np.where(larger, size, best)
                point = np.stack([np.full(size.shape, m), np.full(size.shape, r), h], -1)
                where = np.where(larger[..., None], point, where)
    assert best is not None and where is not None
    return best, where


def _vertex(values: list[FloatArray], low: float, high: float) -> tuple[FloatArray, FloatArray]:
    """|tau| at the vertex of the quadratic in h through its values at low, mid, high, and the
    vertex height; where the vertex is outside (low, high) or the quadratic is flat, the value
    at low (a candidate already)."""
    f0, f1, f2 = values
    half = 0.5 * (high - low)
    # f(low + half t) = f1 + b t + a t^2 on t in [-1, 1]
    a = 0.5 * (f0 + f2) - f1
    b = 0.5 * (f2 - f0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(a != 0.0, -b / (2.0 * a), np.inf)
    inside = np.isfinite(t) & (np.abs(t) < 1.0)
    t = np.where(inside, t, -1.0)
    value = f1 + b * t + a * t**2
    return np.abs(value), low + half * (t + 1.0)


def hull_values(
    value_of: Callable[[Mechanism], FloatArray], mech: Mechanism, payload: PayloadRange
) -> list[FloatArray]:
    """Values whose convex hull holds ``value_of``'s over the whole payload box, elementwise.

    ``value_of(mech)`` is any quantity (an array) affine in the mass and in r^2 and quadratic
    in the cog height, as the torque and each of its path coefficients are (module
    docstring). Over each (m, r) corner it is a quadratic in h, whose Bernstein coefficients on
    [h_low, h_high], ``f(h_low)``, ``2 f(h_mid) - (f(h_low) + f(h_high)) / 2`` and
    ``f(h_high)``, hold it between their smallest and largest (a convex combination of them
    for every h); over m and r it is a convex combination of the corners. So a bound that
    holds for every returned value, and is convex in the quantity, holds over the box: exactly
    at the box's corners, conservatively by the middle coefficient where the quadratic bends.
    The upper corner (``nominal``) is left out: the caller's own value.
    """
    masses = sorted(set(payload.interval("mass", mech)))
    radii = sorted(set(payload.interval("radius", mech)))
    cog = heights(*payload.interval("cog_height", mech))
    top = payload.nominal(mech)
    out = []
    for m in masses:
        for r in radii:
            values = [value_of(replace(mech, mass=m, radius=r, cog_height=h)) for h in cog]
            if len(values) == 3:
                low, mid, high = values
                values = [low, 2.0 * mid - 0.5 * (low + high), high]
            corner = (m, r) == (top.mass, top.radius)
            out.extend(values[:-1] if corner else values)
    return out
