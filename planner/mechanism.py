"""Mechanism parameters of the 2-DOF SPM (paper Table 1) and the working mode.

Geometry (paper eqs. 4-9, ERRATA.md): with ``R = Ry(phi_y) Rx(phi_x)``,
``P1 = R e_x``, ``P2 = R e_y``, ``T1 = Ry(beta) Rx(theta1) Ry(-alpha1) e_x``,
``T2 = Rx(-beta) Ry(-theta2) Rx(alpha1) e_y``; the closures are ``T_i . P_i = cos(alpha2)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from planner.errors import InvalidInput

__all__ = ["DEFAULT_WORKING_MODE", "TABLE1", "Mechanism", "WorkingMode"]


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
class Mechanism:
    """Structural and inertial parameters, SI units. Defaults: paper Table 1."""

    alpha1: float = math.radians(25.0)  # [rad] angle of the lower (actuated) links
    alpha2: float = math.radians(30.0)  # [rad] angle of the upper links
    beta: float = math.radians(36.87)  # [rad] tilt of the actuator axes from the base plane
    mass: float = 27.0  # [kg] platform mass m
    radius: float = 0.3  # [m] platform (thin disk) radius r
    cog_height: float = 0.026  # [m] distance h of the centre of gravity above the pivot
    gravity: float = 9.8  # [m/s^2] magnitude g0 of gravity, acting along -Z

    def __post_init__(self) -> None:
        for name in ("alpha1", "alpha2", "beta"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 < value < math.pi / 2):
                raise InvalidInput(
                    f"mechanism {name} must lie in (0, 90) deg, got {math.degrees(value):.6g} deg",
                    field=f"mechanism.{name}",
                )
        for name in ("mass", "radius", "cog_height", "gravity"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InvalidInput(
                    f"mechanism {name} must be finite and >= 0, got {value!r}",
                    field=f"mechanism.{name}",
                )
        for name in ("mass", "radius"):
            if getattr(self, name) == 0.0:
                raise InvalidInput(
                    f"mechanism {name} must be > 0, got 0", field=f"mechanism.{name}"
                )
        # The working mode is defined at the home pose, so the home pose must be reachable.
        # There P1 = e_x, P2 = e_y and both closures read
        # sin(alpha1) sin(beta) cos(theta_i) = cos(alpha2) - cos(alpha1) cos(beta).
        ratio = (math.cos(self.alpha2) - math.cos(self.alpha1) * math.cos(self.beta)) / (
            math.sin(self.alpha1) * math.sin(self.beta)
        )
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
