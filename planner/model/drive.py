"""The drive behind each actuator: reflected rotor inertia and friction, SI.

The torque actuator i must deliver is the mechanism's (``planner.model.dynamics``) plus

    ``inertia_i theta_ddot_i + viscous_i theta_dot_i + coulomb_i sign(theta_dot_i)``

with ``sign(0) = 0``: at rest Coulomb friction holds what it must and needs no torque. Every
quantity is per actuator and reflected to the joint (a gearbox's ratio already applied).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput

__all__ = ["NO_DRIVE", "Drive"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Drive:
    """Per actuator (actuator 1, actuator 2), each >= 0, default 0 (no drive terms); a number
    given for a pair applies to both actuators."""

    inertia: tuple[float, float] = (0.0, 0.0)  # [kg m^2] rotor inertia reflected to the joint
    viscous: tuple[float, float] = (0.0, 0.0)  # [N m s/rad] viscous friction
    coulomb: tuple[float, float] = (0.0, 0.0)  # [N m] Coulomb (dry) friction

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            pair = (value, value) if isinstance(value, int | float) else tuple(value)
            if len(pair) != 2:
                raise InvalidInput(
                    f"drive.{f.name} must be a number or a pair (actuator 1, actuator 2), got "
                    f"{list(pair)}",
                    field=f"drive.{f.name}",
                )
            for i, v in enumerate(pair):
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise InvalidInput(
                        f"drive.{f.name}[{i}] (actuator {i + 1}) must be a finite number, "
                        f"got {v!r}",
                        field=f"drive.{f.name}",
                        index=i,
                    )
                if v < 0:
                    raise InvalidInput(
                        f"drive.{f.name}[{i}] (actuator {i + 1}) must be >= 0, got {v!r}",
                        field=f"drive.{f.name}",
                        index=i,
                    )
            object.__setattr__(self, f.name, (float(pair[0]), float(pair[1])))

    @property
    def is_zero(self) -> bool:
        """Whether every term is 0: the mechanism's torque alone."""
        return not any(any(getattr(self, f.name)) for f in fields(self))

    def torque(self, theta_dot: FloatArray, theta_ddot: FloatArray) -> FloatArray:
        """The drive's torque (N, 2) [N m] at actuator rates theta_dot [rad/s] and
        accelerations theta_ddot [rad/s^2], each (N, 2)."""
        inertia, viscous, coulomb = self.as_arrays()
        return inertia * theta_ddot + viscous * theta_dot + coulomb * np.sign(theta_dot)

    def as_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """inertia [kg m^2], viscous [N m s/rad], coulomb [N m], each (2,)."""
        return (
            np.asarray(self.inertia, dtype=float),
            np.asarray(self.viscous, dtype=float),
            np.asarray(self.coulomb, dtype=float),
        )


NO_DRIVE = Drive()
