"""Request and response bodies of the service (JSON), kept apart from the routes.

Angles are in the request's ``angle_unit`` (``"rad"``, the default, or ``"deg"``): every angle,
rate and angular acceleration of a request and of its response, including the mechanism's
alpha1, alpha2 and beta. Other quantities are SI: kg, m, m/s^2, N m. A pose is a pair
``[phi_y, phi_x]`` (platform orientation, ``R = Ry(phi_y) Rx(phi_x)``) or ``[theta1, theta2]``
(actuator angles). Numbers must be finite JSON numbers (``NaN`` and ``Infinity`` are refused);
every list holds 1 to ``MAX_LIST_LENGTH`` items; unknown members are refused.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from api.limits import MAX_COG_HEIGHT, MAX_GRAVITY, MAX_LIST_LENGTH, MAX_MASS, MAX_RADIUS

__all__ = [
    "AngleUnit",
    "DynamicsRequest",
    "DynamicsResponse",
    "FKRequest",
    "FKResponse",
    "Health",
    "IKRequest",
    "IKResponse",
    "JacobianRequest",
    "JacobianResponse",
    "MechanismInfo",
    "MechanismOverrides",
    "ModelName",
    "Problem",
    "WorkingModeName",
]

AngleUnit = Literal["rad", "deg"]
WorkingModeName = Literal["positive", "negative"]  # both legs +1, or both legs -1
ModelName = Literal["rigid_body", "paper"]  # = planner.MODEL_NAMES (tested)

# A JSON number, finite; strings and booleans are not numbers here.
Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Pair = tuple[Number, Number]
Pairs = Annotated[list[Pair], Field(min_length=1, max_length=MAX_LIST_LENGTH)]
OutPair = tuple[float, float]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")


class MechanismOverrides(_Request):
    """Any subset of the mechanism's parameters; the others keep their Table 1 values."""

    alpha1: Number | None = Field(None, description="[angle_unit] lower (actuated) link angle")
    alpha2: Number | None = Field(None, description="[angle_unit] upper link angle")
    beta: Number | None = Field(None, description="[angle_unit] tilt of the actuator axes")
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


class _MechanismRequest(_Request):
    angle_unit: AngleUnit = Field("rad", description="unit of every angle, rate, acceleration")
    mechanism: MechanismOverrides | None = Field(None, description="default: paper Table 1")


class _BranchRequest(_MechanismRequest):
    working_mode: WorkingModeName = Field(
        "positive", description="inverse-kinematics branch: both legs +1 or both -1"
    )


class IKRequest(_BranchRequest):
    orientations: Pairs = Field(description="[angle_unit] platform orientations (phi_y, phi_x)")


class FKRequest(_MechanismRequest):
    """Forward kinematics has no working mode: it returns the home pose's assembly mode."""

    actuators: Pairs = Field(description="[angle_unit] actuator angles (theta1, theta2)")


class JacobianRequest(_BranchRequest):
    orientations: Pairs = Field(description="[angle_unit] platform orientations (phi_y, phi_x)")


class DynamicsRequest(_BranchRequest):
    model: ModelName = Field("rigid_body", description="dynamics model")
    phi: Pairs = Field(description="[angle_unit] platform orientations (phi_y, phi_x)")
    phi_dot: Pairs = Field(description="[angle_unit/s] platform rates, as many as phi")
    phi_ddot: Pairs = Field(description="[angle_unit/s^2] accelerations, as many as phi")
    gravity: bool = Field(True, strict=True, description="include the gravity torque")


class IKResponse(BaseModel):
    actuators: list[OutPair] = Field(description="[angle_unit] (theta1, theta2) of each pose")
    angle_unit: AngleUnit


class FKResponse(BaseModel):
    orientations: list[OutPair] = Field(description="[angle_unit] (phi_y, phi_x) of each pose")
    angle_unit: AngleUnit


class JacobianResponse(BaseModel):
    jacobian: list[tuple[OutPair, OutPair]] = Field(
        description="[-] J[n][i][j] = d theta_i / d phi_j, the same in rad and deg"
    )
    condition_number: list[float] = Field(description="[-] 2-norm condition number of each J")


class DynamicsResponse(BaseModel):
    torque: list[OutPair] = Field(description="[N m] (tau1, tau2) of each state")


class Health(BaseModel):
    status: Literal["ok"]


class ParameterInfo(BaseModel):
    """One mechanism parameter: default (paper Table 1), unit and accepted range, SI."""

    default: float
    default_deg: float | None = Field(description="the default in deg, for angles; else null")
    unit: str
    minimum: float
    maximum: float
    exclusive_minimum: bool
    exclusive_maximum: bool
    description: str


class WorkingModeInfo(BaseModel):
    leg1: int
    leg2: int


class Limits(BaseModel):
    """The documented limits of one request (angles, rates, accelerations in SI)."""

    max_list_length: int = Field(description="[-] items in each list")
    max_body_bytes: int = Field(description="[B] request body; larger gets 413")
    max_abs_angle: float = Field(description="[rad] |angle| of any pose component")
    max_abs_angle_deg: float = Field(description="[deg] the same in deg")
    max_abs_rate: float = Field(description="[rad/s] |phi_dot| componentwise")
    max_abs_acceleration: float = Field(description="[rad/s^2] |phi_ddot| componentwise")


class MechanismInfo(BaseModel):
    parameters: dict[str, ParameterInfo]
    units: dict[str, str] = Field(description="SI unit of each request and response member")
    units_deg: dict[str, str] = Field(description="their units with angle_unit = deg")
    angle_units: list[AngleUnit]
    models: list[str]
    default_model: str
    working_modes: dict[str, WorkingModeInfo]
    default_working_mode: WorkingModeName
    limits: Limits


class ValidationIssue(BaseModel):
    pointer: str = Field(description="RFC 6901 pointer into the request body")
    type: str
    msg: str
    loc: list[str | int]
    position: int | None = Field(None, description="character offset of a JSON syntax error")


class Problem(BaseModel):
    """RFC 9457 problem details, media type application/problem+json."""

    model_config = ConfigDict(extra="allow")

    type: str
    title: str
    status: int
    detail: str
    field: str | None = Field(None, description="the offending input, e.g. orientations")
    index: int | None = Field(None, description="its row, where it has rows")
    errors: list[ValidationIssue] | None = Field(None, description="each schema violation")
    max_body_bytes: int | None = Field(None, description="the limit, on a 413")


def problem_schemas() -> dict[str, Any]:
    """JSON schemas of Problem and what it refers to, for the OpenAPI components."""
    schema = Problem.model_json_schema(ref_template="#/components/schemas/{model}")
    defs = schema.pop("$defs", {})
    return {"Problem": schema, **defs}
