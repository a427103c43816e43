"""Where the links are: ``POST /v1/linkage``, the mechanism's unit vectors at given poses.

For drawing the mechanism (the playground animates it along a plan): the actuators' axes, the
legs' joints between lower and upper links, and the platform's axes, as unit vectors from the
spherical centre, computed by planner.model.kinematics.linkage (the working mode's inverse
kinematics placed on the legs). The request and response bodies are this route's alone, so
they are declared here.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter
from pydantic import BaseModel, Field, WithJsonSchema

from api import convert
from api.limits import MAX_ABS_ANGLE
from api.problems import PROBLEM_RESPONSES
from api.schemas import AngleUnit, OutPair, Pairs, _BranchRequest
from planner.model.kinematics import linkage as linkage_of

__all__ = ["LinkageRequest", "LinkageResponse", "router"]

router = APIRouter(prefix="/v1", tags=["model"])

_VECTOR_SCHEMA = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
UnitVector = Annotated[tuple[float, float, float], WithJsonSchema(_VECTOR_SCHEMA)]


class LinkageRequest(_BranchRequest):
    """Platform orientations to place the mechanism at."""

    orientations: Pairs = Field(description="[angle_unit] platform orientations (phi_y, phi_x)")


class LinkageResponse(BaseModel):
    """The mechanism at each pose, as unit vectors [-] from the spherical centre in base
    coordinates (Z up, the platform's normal at the home pose)."""

    actuator_axes: tuple[UnitVector, UnitVector] = Field(
        description="the actuators' axes A_1, A_2, fixed in the base (the lower links turn "
        "about them)"
    )
    joints: list[tuple[UnitVector, UnitVector]] = Field(
        description="per pose, each leg's joint T_i between its lower link (A_i . T_i = "
        "cos(alpha1)) and its upper link (T_i . P_i = cos(alpha2))"
    )
    platform: list[tuple[UnitVector, UnitVector, UnitVector]] = Field(
        description="per pose, the platform's axes R e_x (= P_1), R e_y (= P_2) and R e_z "
        "(its normal), R = Ry(phi_y) Rx(phi_x)"
    )
    actuators: list[OutPair] = Field(description="[angle_unit] (theta1, theta2) of each pose")
    angle_unit: AngleUnit


@router.post("/linkage", operation_id="linkage", responses=PROBLEM_RESPONSES)
def linkage(body: LinkageRequest) -> LinkageResponse:
    """The actuator axes, leg joints and platform axes at each orientation (for drawing the
    mechanism); an unreachable orientation is a 422 naming its index."""
    unit = body.angle_unit
    mech = convert.mechanism(body.mechanism, unit)
    mode = convert.working_mode(body.working_mode)
    phi = convert.pairs_to_si(body.orientations, unit, "orientations", MAX_ABS_ANGLE, "rad")
    links = linkage_of(phi, mech, mode, "orientations")
    return LinkageResponse.model_validate(
        {
            "actuator_axes": links.actuator_axes.tolist(),
            "joints": links.joints.tolist(),
            "platform": links.platform.tolist(),
            "actuators": convert.angles_from_si(links.theta, unit),
            "angle_unit": unit,
        }
    )
