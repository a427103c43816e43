"""Where a plan starts when the robot is moving: the actuators' measured state, in SI.

``StartState`` is what a controller measures: actuator angles, rates and accelerations. A plan
that starts from it begins at the platform orientation those angles assemble
(``platform_start``: forward kinematics, refined by Newton steps on the closures until the
inverse kinematics of the orientation gives the measured angles back to 1e-12 rad) with the
platform rates ``phi_dot = G theta_dot`` and ``phi_ddot = G (theta_ddot - H[phi_dot, phi_dot])``
(``G = J^-1``, paper eq. 22).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.kinematics import differential_kinematics, forward_kinematics, platform_rates
from planner.model.mechanism import DEFAULT_WORKING_MODE, Mechanism, WorkingMode

__all__ = ["BRANCH_TOLERANCE", "PlatformStart", "StartState", "platform_start"]

FloatArray = NDArray[np.float64]
BRANCH_TOLERANCE = 1e-6  # [rad] measured angles farther than this from the mode's IK: not of it
CLOSURE_TOLERANCE = 1e-12  # [rad] how well the start orientation reproduces the measured angles
NEWTON_STEPS = 4  # at most, refining the forward kinematics (each squares the error)


@dataclass(frozen=True)
class StartState:
    """The actuators' state a plan starts from: each a pair (actuator 1, actuator 2)."""

    position: tuple[float, float]  # [rad] theta
    velocity: tuple[float, float] = (0.0, 0.0)  # [rad/s] theta_dot
    acceleration: tuple[float, float] = (0.0, 0.0)  # [rad/s^2] theta_ddot

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "acceleration"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != 2 or not all(math.isfinite(v) for v in value):
                raise InvalidInput(
                    f"start.{name} must be two finite numbers, got {list(value)}",
                    field=f"start.{name}",
                )
            object.__setattr__(self, name, value)

    @property
    def at_rest(self) -> bool:
        """Whether velocity and acceleration are both zero."""
        return not any(self.velocity) and not any(self.acceleration)


@dataclass(frozen=True)
class PlatformStart:
    """The platform's state at the start: each (2,) as (phi_y, phi_x)."""

    phi: FloatArray  # [rad]
    phi_dot: FloatArray  # [rad/s]
    phi_ddot: FloatArray  # [rad/s^2]

    @property
    def speed(self) -> float:
        """|phi_dot| [rad/s]: the path speed of a path that leaves along phi_dot."""
        return float(np.linalg.norm(self.phi_dot))


def platform_start(
    start: StartState, mech: Mechanism, mode: WorkingMode = DEFAULT_WORKING_MODE
) -> PlatformStart:
    """The platform state of ``start`` (module docstring). Raises Unreachable (field
    ``start.position``) where the angles assemble no orientation, InvalidInput where they are
    not an assembly of ``mode``."""
    theta = np.array([start.position])
    phi = forward_kinematics(theta, mech, field="start.position")
    state = differential_kinematics(phi, mech, mode, field="start.position")
    gap = _wrapped(theta - state.theta)
    if not (np.abs(gap) <= BRANCH_TOLERANCE).all():
        raise InvalidInput(
            f"start.position = ({np.degrees(theta[0, 0]):.6g}, {np.degrees(theta[0, 1]):.6g}) "
            f"deg is not an assembly of working mode ({mode.leg1:+d}, {mode.leg2:+d}): that mode "
            f"reaches its orientation at ({np.degrees(state.theta[0, 0]):.6g}, "
            f"{np.degrees(state.theta[0, 1]):.6g}) deg",
            field="start.position",
        )
    for _ in range(NEWTON_STEPS):  # theta(phi) = measured theta, by phi += J^-1 (gap)
        if np.abs(gap).max() <= CLOSURE_TOLERANCE:
            break
        phi = phi + np.linalg.solve(state.jacobian, gap[..., None])[..., 0]
        state = differential_kinematics(phi, mech, mode, field="start.position")
        gap = _wrapped(theta - state.theta)
    phi_dot, phi_ddot = platform_rates(
        state, np.array([start.velocity]), np.array([start.acceleration])
    )
    return PlatformStart(phi[0], phi_dot[0], phi_ddot[0])


def _wrapped(angle: FloatArray) -> FloatArray:
    """``angle`` [rad] wrapped into (-pi, pi]."""
    return np.asarray(np.angle(np.exp(1j * angle)), dtype=float)
