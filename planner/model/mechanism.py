"""Mechanism parameters of the 2-DOF SPM (paper Table 1) and the working mode.

Geometry (paper eqs. 4-9, docs/model.md): with ``R = Ry(phi_y) Rx(phi_x)``,
``P1 = R e_x``, ``P2 = R e_y``, ``T1 = Ry(beta) Rx(theta1) Ry(-alpha1) e_x``,
``T2 = Rx(-beta) Ry(-theta2) Rx(alpha1) e_y``; the closures are ``T_i . P_i = cos(alpha2)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from planner.errors import InvalidInput

__all__ = [
    "DEFAULT_WORKING_MODE",
    "PARAMETERS",
    "TABLE1",
    "Mechanism",
    "ParameterSpec",
    "WorkingMode",
]


@dataclass(frozen=True)
class WorkingMode:
    """The inverse-kinematics branch of each leg: +1 or -1.

    Leg i's closure reads ``rho cos(theta_i - delta) = c``; branch +1 takes
    ``theta_i = delta + arccos(c / rho)`` (the root where the closure decreases with theta_i),
    -1 takes ``delta - arccos(c / rho)``. With Table 1, (+1, +1) gives theta1 = theta2 > 0 at
    the home pose phi = 0.
    """

    leg1: int = 1
    leg2: int = 1

    def __post_init__(self) -> None:
        for name in ("leg1", "leg2"):
            if getattr(self, name) not in (1, -1):
                raise InvalidInput(
                    f"working mode {name} must be +1 or -1, got {getattr(self, name)!r}",
                    field="working_mode",
                )

    @property
    def signs(self) -> np.ndarray:
        """Branch signs, shape (2,)."""
        return np.array([self.leg1, self.leg2], dtype=float)


DEFAULT_WORKING_MODE = WorkingMode(1, 1)


@dataclass(frozen=True)
class ParameterSpec:
    """Unit and admissible range of one mechanism parameter."""

    unit: str
    lower: float
    upper: float
    lower_exclusive: bool
    upper_exclusive: bool
    description: str

    def admits(self, value: float) -> bool:
        """Whether ``value`` is finite and inside the range."""
        if not math.isfinite(value):
            return False
        above = value > self.lower if self.lower_exclusive else value >= self.lower
        below = value < self.upper if self.upper_exclusive else value <= self.upper
        return above and below

    def describe_range(self) -> str:
        """The range as text, angles in degrees: "(0, 90) deg", "> 0 kg"."""
        scale, unit = (180.0 / math.pi, "deg") if self.unit == "rad" else (1.0, self.unit)
        if math.isinf(self.upper):
            return f"{'>' if self.lower_exclusive else '>='} {self.lower * scale:g} {unit}"
        left, right = "(" if self.lower_exclusive else "[", ")" if self.upper_exclusive else "]"
        return f"{left}{self.lower * scale:g}, {self.upper * scale:g}{right} {unit}"


PARAMETERS: dict[str, ParameterSpec] = {
    "alpha1": ParameterSpec(
        "rad", 0.0, math.pi / 2, True, True, "angle of the lower (actuated) links"
    ),
    "alpha2": ParameterSpec("rad", 0.0, math.pi / 2, True, True, "angle of the upper links"),
    "beta": ParameterSpec(
        "rad", 0.0, math.pi / 2, True, True, "tilt of the actuator axes from the base plane"
    ),
    "mass": ParameterSpec("kg", 0.0, math.inf, True, True, "platform mass m"),
    "radius": ParameterSpec("m", 0.0, math.inf, True, True, "platform (thin disk) radius r"),
    "cog_height": ParameterSpec(
        "m", 0.0, math.inf, False, True, "height h of the centre of gravity above the pivot"
    ),
    "gravity": ParameterSpec(
        "m/s^2", 0.0, math.inf, False, True, "magnitude g0 of gravity, acting along -Z"
    ),
}


@dataclass(frozen=True)
class Mechanism:
    """Structural and inertial parameters, SI units. Defaults: paper Table 1.

    Units and admissible ranges of every field: ``PARAMETERS``.
    """

    alpha1: float = math.radians(25.0)  # [rad] angle of the lower (actuated) links
    alpha2: float = math.radians(30.0)  # [rad] angle of the upper links
    beta: float = math.radians(36.87)  # [rad] tilt of the actuator axes from the base plane
    mass: float = 27.0  # [kg] platform mass m
    radius: float = 0.3  # [m] platform (thin disk) radius r
    cog_height: float = 0.026  # [m] distance h of the centre of gravity above the pivot
    gravity: float = 9.8  # [m/s^2] magnitude g0 of gravity, acting along -Z

    def __post_init__(self) -> None:
        for name, spec in PARAMETERS.items():
            value = getattr(self, name)
            if not spec.admits(value):
                shown = f"{math.degrees(value):.6g} deg" if spec.unit == "rad" else f"{value!r}"
                raise InvalidInput(
                    f"mechanism {name} must be in {spec.describe_range()}, got {shown}",
                    field=f"mechanism.{name}",
                )
        # The working mode is defined at the home pose, so the home pose must be reachable.
        # There P1 = e_x, P2 = e_y and both closures read
        # sin(alpha1) sin(beta) cos(theta_i) = cos(alpha2) - cos(alpha1) cos(beta).
        lever = math.sin(self.alpha1) * math.sin(self.beta)  # > 0, but may underflow to 0
        offset = math.cos(self.alpha2) - math.cos(self.alpha1) * math.cos(self.beta)
        ratio = offset / lever if lever > 0.0 else math.copysign(math.inf, offset or 1.0)
        if not abs(ratio) < 1.0:
            a1, a2, b = (math.degrees(x) for x in (self.alpha1, self.alpha2, self.beta))
            raise InvalidInput(
                f"mechanism alpha1={a1:.6g}, alpha2={a2:.6g}, beta={b:.6g} deg: the home pose "
                "phi = 0 is unreachable, so no working mode can be defined (the closures need "
                f"|cos(theta_i)| < 1, got cos(theta_i) = {ratio:.6g})",
                field="mechanism",
            )

    def as_dict(self) -> dict[str, float]:
        """The parameters by name, SI units."""
        return asdict(self)


TABLE1 = Mechanism()
