"""What a plan request (``api.schemas.PlanRequest``) says about its actuators: their limits,
their drives and the duty cycle they run. Torques and the drive's terms are always SI; rates
follow the request's angle_unit."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BeforeValidator, Field, WithJsonSchema

from api.limits import MAX_DRIVE_TERM, MAX_DURATION, MAX_TORQUE
from api.schemas.base import Number, _Request
from planner.torque_speed import MAX_POINTS as MAX_CURVE_POINTS

__all__ = ["DriveTerm", "PlanDrive", "PlanDuty", "PlanLimits"]

PositiveNumber = Annotated[Number, Field(gt=0)]
PositivePair = tuple[PositiveNumber, PositiveNumber]
TorqueLimit = Annotated[Number, Field(gt=0, le=MAX_TORQUE)]


_CURVE_SCHEMA = {
    "type": "array",
    "items": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
    "minItems": 2,
    "maxItems": MAX_CURVE_POINTS,
}
# one curve for both actuators, or a pair (actuator 1, actuator 2); checked by the library
# (planner.torque_speed), which names the offending point
_TORQUE_SPEED_SCHEMA = {
    "anyOf": [
        _CURVE_SCHEMA,
        {"type": "array", "items": _CURVE_SCHEMA, "minItems": 2, "maxItems": 2},
    ]
}


class PlanLimits(_Request):
    """Symmetric limits per actuator, (actuator 1, actuator 2): |value_i| <= limit_i."""

    torque: tuple[TorqueLimit, TorqueLimit] = Field(
        description="[N m] actuator torque limits, in any angle_unit"
    )
    velocity: PositivePair = Field(description="[angle_unit/s] actuator rate limits")
    acceleration: PositivePair | None = Field(
        None, description="[angle_unit/s^2] actuator acceleration limits; default: none"
    )
    jerk: PositivePair | None = Field(
        None,
        description="[angle_unit/s^3] actuator jerk limits; default: none. Only methods whose "
        "trajectories know their jerk accept them",
    )
    rms_torque: tuple[TorqueLimit, TorqueLimit] | None = Field(
        None,
        description="[N m] limits of the RMS torque over the duty cycle (see duty), in any "
        "angle_unit; default: none. collocation imposes it in its solve; every method slows "
        "its plan down uniformly until it holds",
    )
    torque_speed: Annotated[list[Any], WithJsonSchema(_TORQUE_SPEED_SCHEMA)] | None = Field(
        None,
        description="the torque-speed envelope: [[speed, torque], ...] for both actuators, or "
        "a pair of such curves (actuator 1, actuator 2); speed [angle_unit/s] from 0, strictly "
        "increasing, torque [N m] > 0, non-increasing, the curve concave (flat, then falling "
        "ever faster). |tau_i| stays within the curve, piecewise linear, at |theta_dot_i|; "
        "its last speed is a velocity limit (the smaller of it and velocity holds). A curve "
        "that is not concave is refused (422 naming the point); default: none",
    )


def _both_actuators(value: Any) -> Any:
    """A number given for a per-actuator pair: the same for both actuators."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (value, value)
    return value


_DriveValue = Annotated[Number, Field(ge=0, le=MAX_DRIVE_TERM)]
_DRIVE_SCHEMA = {
    "anyOf": [
        {"type": "number", "minimum": 0, "maximum": MAX_DRIVE_TERM},
        {
            "type": "array",
            "items": {"type": "number", "minimum": 0, "maximum": MAX_DRIVE_TERM},
            "minItems": 2,
            "maxItems": 2,
        },
    ]
}
# a number for both actuators, or a pair (actuator 1, actuator 2)
DriveTerm = Annotated[
    tuple[_DriveValue, _DriveValue],
    BeforeValidator(_both_actuators),
    WithJsonSchema(_DRIVE_SCHEMA),
]


class PlanDrive(_Request):
    """The drive behind each actuator, reflected to the joint, always SI whatever angle_unit:
    the actuator's torque is the mechanism's + inertia theta_ddot + viscous theta_dot +
    coulomb sign(theta_dot). Each is a number for both actuators or a pair (actuator 1,
    actuator 2); 0 by default."""

    inertia: DriveTerm = Field((0.0, 0.0), description="[kg m^2] reflected rotor inertia")
    viscous: DriveTerm = Field((0.0, 0.0), description="[N m s/rad] viscous friction")
    coulomb: DriveTerm = Field(
        (0.0, 0.0), description="[N m] Coulomb friction, below the torque limit"
    )


class PlanDuty(_Request):
    """How the plan is repeated, for its RMS torque (stats.rms_torque, limits.rms_torque)."""

    dwell: Annotated[Number, Field(ge=0, le=MAX_DURATION)] = Field(
        0.0, description="[s] rest at the end pose before the plan is played again"
    )
