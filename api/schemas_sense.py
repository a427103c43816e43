"""Request and response bodies of the sensor modes and the MuJoCo model export.

Units as everywhere in the service (api.schemas): angles, rates and angular accelerations in
the request's ``angle_unit``; torques and moments [N m]; masses [kg]; times [s].
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, Field, WithJsonSchema

from api.limits import (
    MAX_COG_HEIGHT,
    MAX_DRIVE_TERM,
    MAX_GRAVITY,
    MAX_MASS,
    MAX_RADIUS,
    MAX_TORQUE,
    MIN_MECHANISM_ANGLE,
)
from api.schemas import (
    AngleUnit,
    ModelName,
    OutPair,
    Pairs,
    WorkingModeName,
    _BranchRequest,
)

__all__ = ["MjcfQuery", "SenseRequest", "SenseResponse"]

_TRIPLE_SCHEMA = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
OutTriple = Annotated[tuple[float, float, float], WithJsonSchema(_TRIPLE_SCHEMA)]
MAX_LINK_MASS = 1.0e3  # [kg] of each link in an exported model
MIN_TIMESTEP, MAX_TIMESTEP = 1e-5, 0.1  # [s] of an exported model
# one value for both actuators or two (actuator 1, actuator 2), a query parameter repeated
DriveQuery = Annotated[
    list[Annotated[float, Field(ge=0, le=MAX_DRIVE_TERM)]], Field(min_length=1, max_length=2)
]
TorqueQuery = Annotated[
    list[Annotated[float, Field(gt=0, le=MAX_TORQUE)]], Field(min_length=1, max_length=2)
]


class SenseRequest(_BranchRequest):
    """N measured samples of the actuators; accelerations and torques optional."""

    actuators: Pairs = Field(description="[angle_unit] measured (theta1, theta2)")
    rates: Pairs = Field(description="[angle_unit/s] measured (theta1_dot, theta2_dot)")
    accelerations: Pairs | None = Field(
        None,
        description="[angle_unit/s^2] measured (theta1_ddot, theta2_ddot); needed with torques",
    )
    torques: Pairs | None = Field(
        None, description="[N m] measured actuator torques (tau1, tau2): the torque sensor"
    )
    model: ModelName = Field("rigid_body", description="dynamics model the moment is read with")
    gravity: bool = Field(True, strict=True, description="the model includes gravity")


class SenseResponse(BaseModel):
    """Per sample; the moment fields are null without torques, euler_accelerations without
    accelerations."""

    orientations: list[OutPair] = Field(description="[angle_unit] (phi_y, phi_x) by FK")
    euler_rates: list[OutPair] = Field(description="[angle_unit/s] (phi_y_dot, phi_x_dot)")
    angular_velocity_body: list[OutTriple] = Field(
        description="[angle_unit/s] platform angular velocity in platform coordinates"
    )
    angular_velocity_base: list[OutTriple] = Field(
        description="[angle_unit/s] platform angular velocity in base coordinates"
    )
    condition_number: list[float] = Field(
        description="[-] 2-norm condition number of J; discard samples where it is large"
    )
    euler_accelerations: list[OutPair] | None = Field(
        None, description="[angle_unit/s^2] (phi_y_ddot, phi_x_ddot), with accelerations"
    )
    model_torque: list[OutPair] | None = Field(
        None, description="[N m] the model's actuator torques for the sensed motion"
    )
    external_moment_platform: list[OutTriple] | None = Field(
        None,
        description="[N m] external moment on the platform, platform coordinates (its part "
        "normal to both universal-joint axes is carried by the joint and reads 0)",
    )
    external_moment_base: list[OutTriple] | None = Field(
        None, description="[N m] the same moment in base coordinates"
    )
    angle_unit: AngleUnit


class MjcfQuery(BaseModel):
    """Query parameters of ``GET /v1/mechanism/mjcf``: the mechanism (Table 1 by default)."""

    model_config = {"extra": "forbid"}

    angle_unit: AngleUnit = Field("rad", description="unit of alpha1, alpha2, beta")
    alpha1: float | None = Field(
        None, ge=MIN_MECHANISM_ANGLE, lt=90, description="[angle_unit] lower link angle"
    )
    alpha2: float | None = Field(
        None, ge=MIN_MECHANISM_ANGLE, lt=90, description="[angle_unit] upper link angle"
    )
    beta: float | None = Field(
        None, ge=MIN_MECHANISM_ANGLE, lt=90, description="[angle_unit] actuator axis tilt"
    )
    mass: float | None = Field(None, gt=0, le=MAX_MASS, description="[kg] platform mass")
    radius: float | None = Field(None, gt=0, le=MAX_RADIUS, description="[m] platform radius")
    cog_height: float | None = Field(
        None, ge=0, le=MAX_COG_HEIGHT, description="[m] height of the centre of gravity"
    )
    gravity: float | None = Field(
        None, ge=0, le=MAX_GRAVITY, description="[m/s^2] gravity, along -Z"
    )
    working_mode: WorkingModeName = Field("positive", description="inverse-kinematics branch")
    link_mass: float = Field(
        0.0, ge=0, le=MAX_LINK_MASS, description="[kg] of each link; 0: negligible, as the model"
    )
    timestep: float = Field(
        1e-3, ge=MIN_TIMESTEP, le=MAX_TIMESTEP, description="[s] simulation time step"
    )
    inertia: DriveQuery | None = Field(
        None, description="[kg m^2] the plan's drive.inertia: the actuator joints' armature"
    )
    viscous: DriveQuery | None = Field(
        None, description="[N m s/rad] the plan's drive.viscous: the actuator joints' damping"
    )
    coulomb: DriveQuery | None = Field(
        None, description="[N m] the plan's drive.coulomb: the actuator joints' frictionloss"
    )
    torque: TorqueQuery | None = Field(
        None,
        description="[N m] the plan's limits.torque: the motors' force range (none: unlimited)",
    )
