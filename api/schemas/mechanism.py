"""The mechanism of a request: any subset of its parameters (``MechanismOverrides``, every
route), and a plan's, whose mass, radius and cog height may be ranges (``PlanMechanism``)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BeforeValidator, Field, WithJsonSchema

from api.limits import MAX_COG_HEIGHT, MAX_GRAVITY, MAX_MASS, MAX_RADIUS, MIN_MECHANISM_ANGLE
from api.schemas.base import Number, _Request

__all__ = ["MechanismOverrides", "PlanMechanism"]

_MechanismAngle = Annotated[Number, Field(ge=MIN_MECHANISM_ANGLE, lt=90)]


class MechanismOverrides(_Request):
    """Any subset of the mechanism's parameters; the others keep their Table 1 values."""

    # [1e-6, 90) holds in both units; the tighter (0, pi/2) rad is checked after conversion.
    alpha1: _MechanismAngle | None = Field(
        None, description="[angle_unit] lower (actuated) link angle, in (0, 90) deg, at least 1e-6"
    )
    alpha2: _MechanismAngle | None = Field(
        None, description="[angle_unit] upper link angle, in (0, 90) deg, at least 1e-6"
    )
    beta: _MechanismAngle | None = Field(
        None, description="[angle_unit] tilt of the actuator axes, in (0, 90) deg, at least 1e-6"
    )
    mass: Annotated[Number, Field(gt=0, le=MAX_MASS)] | None = Field(
        None, description="[kg] platform mass"
    )
    radius: Annotated[Number, Field(gt=0, le=MAX_RADIUS)] | None = Field(
        None, description="[m] platform (thin disk) radius"
    )
    cog_height: Annotated[Number, Field(ge=0, le=MAX_COG_HEIGHT)] | None = Field(
        None, description="[m] height of the centre of gravity above the pivot"
    )
    gravity: Annotated[Number, Field(ge=0, le=MAX_GRAVITY)] | None = Field(
        None, description="[m/s^2] magnitude of gravity, acting along -Z"
    )


def _range_of_one(value: Any) -> Any:
    """A number given where a range may be: the range [value, value]."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (value, value)
    return value


def _ranged(low: float, high: float, exclusive: bool, unit: str) -> Any:
    """A parameter of a plan's mechanism: a number, or a range [low, high] of it."""
    bound = Field(gt=low, le=high) if exclusive else Field(ge=low, le=high)
    item = Annotated[Number, bound]
    limit = {"exclusiveMinimum" if exclusive else "minimum": low, "maximum": high}
    schema = {
        "anyOf": [
            {"type": "number", **limit},
            {"type": "array", "items": {"type": "number", **limit}, "minItems": 2, "maxItems": 2},
        ],
        "description": f"[{unit}] a number, or a range [low, high]: every limit then holds for "
        "every value in it (docs/model.md#payload-ranges)",
    }
    return Annotated[tuple[item, item], BeforeValidator(_range_of_one), WithJsonSchema(schema)]


class PlanMechanism(MechanismOverrides):
    """A plan's mechanism: as MechanismOverrides, and the mass, radius and cog height each a
    number or a range [low, high] (a payload known within bounds)."""

    mass: _ranged(0.0, MAX_MASS, True, "kg") | None = None  # type: ignore[valid-type]
    radius: _ranged(0.0, MAX_RADIUS, True, "m") | None = None  # type: ignore[valid-type]
    cog_height: _ranged(0.0, MAX_COG_HEIGHT, False, "m") | None = None  # type: ignore[valid-type]
