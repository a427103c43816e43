"""The RMS torque of a plan played over and over (a duty cycle).

A duty cycle plays the plan (duration T) and then rests ``dwell`` at its end pose, again and
again. Per actuator:

    ``RMS_i = sqrt((integral of tau_i^2 dt + tau_static_i^2 dwell) / (T + dwell))``

with tau_static the torque that holds the end pose: the mechanism's static (gravity) torque,
the drive adding nothing at rest. The integral is ``Trajectory.torque_squared``'s Simpson rule
on the dense check's segments (``rms_torque``).

``limits.rms_torque`` bounds it (``planner.rms_limit``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.dynamics import actuator_forces, dynamics_model, generalized_forces
from planner.model.kinematics import differential_kinematics
from planner.trajectory import Trajectory

__all__ = ["NO_DWELL", "Duty", "holding_torque", "rms_torque", "static_torque_at"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Duty:
    """How a plan is repeated: ``dwell`` [s] at rest at its end pose before the next time."""

    dwell: float = 0.0  # [s]

    def __post_init__(self) -> None:
        if isinstance(self.dwell, bool) or not (
            isinstance(self.dwell, int | float) and math.isfinite(self.dwell) and self.dwell >= 0
        ):
            raise InvalidInput(
                f"duty.dwell must be a finite number >= 0 [s], got {self.dwell!r}",
                field="duty.dwell",
            )


NO_DWELL = Duty()  # the plan repeated at once


def static_torque_at(trajectory: Trajectory, phi: FloatArray) -> FloatArray:
    """The mechanism's torque [N m] (N, 2) holding poses phi (N, 2) [rad] at rest."""
    state = differential_kinematics(phi, trajectory.mech, trajectory.mode, field="trajectory")
    zero = np.zeros_like(phi)
    model = dynamics_model(trajectory.model, trajectory.mech)
    return actuator_forces(state, generalized_forces(model, phi, zero, zero, trajectory.gravity))


def holding_torque(trajectory: Trajectory) -> FloatArray:
    """The torque (2,) [N m] that holds ``trajectory``'s end pose at rest."""
    end = trajectory.motion.platform_state(np.array([trajectory.duration]), left=True)[0]
    return static_torque_at(trajectory, end)[0]


def rms_torque(trajectory: Trajectory, dwell: float = 0.0) -> FloatArray:
    """RMS torque (2,) [N m] per actuator of ``trajectory`` repeated with ``dwell`` [s] at rest
    at its end pose (module docstring)."""
    squares = trajectory.torque_squared()
    held = holding_torque(trajectory) ** 2 * dwell
    out: FloatArray = np.sqrt((squares + held) / (trajectory.duration + dwell))
    return out
