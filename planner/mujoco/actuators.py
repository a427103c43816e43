"""The actuators of a plan in MuJoCo: the model options from the plan's input, and whether a run
stayed within the actuators' torque (its saturation).

A plan's input holds each actuator's drive (``PlanInput.drive``), its torque limit
(``limits.torque``) and, optionally, its torque-speed envelope (``limits.torque_speed``,
``planner.torque_speed.TorqueSpeed``); ``plan_options`` writes them into the model
(planner.mujoco.mjcf): the drive as the actuator joints' armature, damping and frictionloss,
the limit as the motors' force range. MuJoCo's force range is a constant, so the model takes
the smaller of the torque limit and the envelope's peak (its torque at speed 0), and
``saturation`` checks the speed-dependent part on the run's samples, ``|tau| <=
envelope(|theta_dot|)``, with the plan's own rule beyond the envelope's last speed: no torque
at all (``TorqueSpeed.torque_at``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.mujoco.mjcf import MjcfOptions
from planner.problem import PlanInput
from planner.torque_speed import TorqueSpeed

__all__ = ["Saturation", "force_range", "plan_options", "saturation"]

FloatArray = NDArray[np.float64]


def force_range(
    torque: tuple[float, float], envelope: TorqueSpeed | None = None
) -> tuple[float, float]:
    """Each motor's constant force range [N m]: the torque limit, or the envelope's peak where
    that is smaller."""
    if envelope is None:
        return (float(torque[0]), float(torque[1]))
    peak = envelope.peak
    return (min(float(torque[0]), float(peak[0])), min(float(torque[1]), float(peak[1])))


def plan_options(inp: PlanInput, options: MjcfOptions = MjcfOptions()) -> MjcfOptions:
    """``options`` with the drive of ``inp`` and the force range of its torque limit and its
    envelope (``force_range``): the model the plan of ``inp`` is replayed in."""
    limits = inp.limits
    return replace(
        options, drive=inp.drive, force_range=force_range(limits.torque, limits.torque_speed)
    )


@dataclass(frozen=True)
class Saturation:
    """Per actuator: ``steps``, how many of a run's steps commanded more torque than the
    actuator gives (the force range, or the envelope at the step's speed), and ``max_ratio``,
    the largest |tau| / that torque over the run (<= 1: never saturated)."""

    steps: tuple[int, int]
    max_ratio: tuple[float, float]

    @property
    def count(self) -> int:
        """Saturated steps of both actuators."""
        return self.steps[0] + self.steps[1]


def saturation(
    torque: FloatArray,
    theta_dot: FloatArray,
    options: MjcfOptions,
    envelope: TorqueSpeed | None = None,
) -> Saturation:
    """The saturation of commanded torques (N, 2) [N m] held from states of actuator rates
    ``theta_dot`` (N, 2) [rad/s] on (a ``TrackingRun``'s), against ``options.force_range``
    (None: unlimited) and ``envelope`` at each step's |theta_dot| (beyond its last speed, any
    torque saturates)."""
    allowed = np.full(torque.shape, np.inf)
    if options.force_range is not None:
        allowed = np.minimum(allowed, np.asarray(options.force_range, dtype=float))
    if envelope is not None:
        allowed = np.minimum(allowed, envelope.torque_at(theta_dot))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(np.abs(torque) == 0.0, 0.0, np.abs(torque) / allowed)
    steps = (ratio > 1.0).sum(axis=0)
    peak = ratio.max(axis=0) if len(ratio) else np.zeros(2)
    return Saturation((int(steps[0]), int(steps[1])), (float(peak[0]), float(peak[1])))
