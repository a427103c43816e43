"""The actuators of a plan in MuJoCo: the model options from the plan's input, and whether a run
stayed within the actuators' torque (its saturation).

A plan's input holds each actuator's drive (``PlanInput.drive``) and its torque limit
(``limits.torque``); ``plan_options`` writes them into the model (planner.mujoco.mjcf): the
drive as the actuator joints' armature, damping and frictionloss, the limit as the motors'
force range. A torque-speed envelope, ``[(speed [rad/s], torque [N m]), ...]`` piecewise linear
from speed 0 (the last torque held beyond the last speed), is the same for both actuators.
MuJoCo's force range is a constant, so the model takes the envelope's peak (the smaller of it
and the torque limit) and ``saturation`` checks the speed-dependent part on the run's samples:
``|tau| <= envelope(|theta_dot|)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.mujoco.mjcf import MjcfOptions
from planner.problem import PlanInput

__all__ = [
    "Envelope",
    "Saturation",
    "envelope_torque",
    "force_range",
    "plan_options",
    "saturation",
    "validate_envelope",
]

FloatArray = NDArray[np.float64]
Envelope = Sequence[tuple[float, float]]  # [(speed [rad/s], torque [N m]), ...] from speed 0


def validate_envelope(envelope: Envelope) -> FloatArray:
    """The envelope as an array (K, 2) of (speed, torque); raises InvalidInput (field
    ``envelope``, index the point) unless it starts at speed 0, its speeds increase and its
    torques are finite and > 0."""
    points = np.asarray(envelope, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) == 0:
        raise InvalidInput(
            f"envelope must be a list of (speed, torque) points, got shape {points.shape}",
            field="envelope",
        )
    for i, (speed, torque) in enumerate(points):
        if not (math.isfinite(speed) and math.isfinite(torque) and torque > 0):
            raise InvalidInput(
                f"envelope point {i} ({speed:g} rad/s, {torque:g} N m) must be finite with a "
                "torque > 0",
                field="envelope",
                index=i,
            )
        if (i == 0 and speed != 0.0) or (i > 0 and not speed > points[i - 1, 0]):
            raise InvalidInput(
                f"envelope point {i} at {speed:g} rad/s: the speeds must start at 0 and increase",
                field="envelope",
                index=i,
            )
    return points


def envelope_torque(envelope: Envelope, speed: FloatArray) -> FloatArray:
    """The torque [N m] the envelope allows at ``|speed|`` [rad/s], any shape."""
    points = validate_envelope(envelope)
    return np.asarray(np.interp(np.abs(speed), points[:, 0], points[:, 1]), dtype=float)


def force_range(
    torque: tuple[float, float], envelope: Envelope | None = None
) -> tuple[float, float]:
    """Each motor's constant force range [N m]: the torque limit, or the envelope's peak where
    that is smaller."""
    if envelope is None:
        return (float(torque[0]), float(torque[1]))
    peak = float(validate_envelope(envelope)[:, 1].max())
    return (min(float(torque[0]), peak), min(float(torque[1]), peak))


def plan_options(
    inp: PlanInput, envelope: Envelope | None = None, options: MjcfOptions = MjcfOptions()
) -> MjcfOptions:
    """``options`` with the drive of ``inp`` and the force range of its torque limit and of
    ``envelope`` (``force_range``): the model the plan of ``inp`` is replayed in."""
    return replace(options, drive=inp.drive, force_range=force_range(inp.limits.torque, envelope))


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
    envelope: Envelope | None = None,
) -> Saturation:
    """The saturation of commanded torques (N, 2) [N m] held from states of actuator rates
    ``theta_dot`` (N, 2) [rad/s] on (a ``TrackingRun``'s), against ``options.force_range``
    (None: unlimited) and ``envelope`` at each step's |theta_dot|."""
    allowed = np.full(torque.shape, np.inf)
    if options.force_range is not None:
        allowed = np.minimum(allowed, np.asarray(options.force_range, dtype=float))
    if envelope is not None:
        allowed = np.minimum(allowed, envelope_torque(envelope, theta_dot))
    ratio = np.abs(torque) / allowed
    steps = (ratio > 1.0).sum(axis=0)
    peak = ratio.max(axis=0) if len(ratio) else np.zeros(2)
    return Saturation((int(steps[0]), int(steps[1])), (float(peak[0]), float(peak[1])))
