"""The mechanism as a sensor, ``POST /v1/sense``, and as a MuJoCo model,
``GET /v1/mechanism/mjcf``. Conversions in and out as in api.routes.model; the physics is the
library's (planner.model.sensing, planner.mujoco.mjcf).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from fastapi import APIRouter, Query, Response

from api import convert
from api.limits import MAX_ABS_ACCELERATION, MAX_ABS_ANGLE, MAX_ABS_RATE, MAX_TORQUE
from api.problems import PROBLEM_RESPONSES
from api.schemas import MechanismOverrides
from api.schemas_sense import MjcfQuery, SenseRequest, SenseResponse
from planner.model.drive import Drive
from planner.model.sensing import sense
from planner.mujoco.mjcf import MjcfOptions, mjcf

__all__ = ["MJCF_MEDIA_TYPE", "router"]

router = APIRouter(prefix="/v1", tags=["sensor", "simulation"])
MJCF_MEDIA_TYPE = "application/xml"


def _triples(array: np.ndarray, scale: float = 1.0) -> list[tuple[float, float, float]]:
    return [(float(a), float(b), float(c)) for a, b, c in (np.asarray(array) / scale).tolist()]


def _torques(values: list[tuple[float, float]] | None) -> np.ndarray | None:
    if values is None:
        return None
    return convert.pairs_to_si(values, "rad", "torques", MAX_TORQUE, "N m")


def _both(values: list[float]) -> tuple[float, float]:
    """A query's one value for both actuators, or its two."""
    return (values[0], values[-1])


@router.post("/sense", operation_id="sense", responses=PROBLEM_RESPONSES)
def sense_route(body: SenseRequest) -> SenseResponse:
    """Orientation (FK), Euler-angle rates, angular velocity and, with accelerations and
    torques, the external moment on the platform, from measured actuator samples."""
    unit = body.angle_unit
    lengths = {"actuators": len(body.actuators), "rates": len(body.rates)}
    for name in ("accelerations", "torques"):
        values = getattr(body, name)
        if values is not None:
            lengths[name] = len(values)
    convert.require_equal_lengths("actuators", lengths)
    mech = convert.mechanism(body.mechanism, unit)
    theta = convert.pairs_to_si(body.actuators, unit, "actuators", MAX_ABS_ANGLE, "rad")
    rates = convert.pairs_to_si(body.rates, unit, "rates", MAX_ABS_RATE, "rad/s")
    accelerations = (
        None
        if body.accelerations is None
        else convert.pairs_to_si(
            body.accelerations, unit, "accelerations", MAX_ABS_ACCELERATION, "rad/s^2"
        )
    )
    sensed = sense(
        theta,
        rates,
        accelerations,
        _torques(body.torques),
        model=body.model,
        mech=mech,
        mode=convert.working_mode(body.working_mode),
        gravity=body.gravity,
    )
    convert.require_finite(sensed.phi_dot, "Euler-angle rate", "actuators")
    scale = convert.RAD_PER_UNIT[unit]
    moment = sensed.moment_base is not None and sensed.moment_platform is not None
    if moment:
        convert.require_finite(np.asarray(sensed.moment_base), "external moment", "actuators")
    return SenseResponse(
        orientations=convert.angles_from_si(sensed.phi, unit),
        euler_rates=convert.angles_from_si(sensed.phi_dot, unit),
        angular_velocity_body=_triples(sensed.omega_body, scale),
        angular_velocity_base=_triples(sensed.omega_base, scale),
        condition_number=[float(x) for x in sensed.condition_number],
        euler_accelerations=None
        if sensed.phi_ddot is None
        else convert.angles_from_si(sensed.phi_ddot, unit),
        model_torque=None
        if sensed.model_torque is None
        else [(float(a), float(b)) for a, b in sensed.model_torque.tolist()],
        external_moment_platform=None
        if sensed.moment_platform is None
        else _triples(sensed.moment_platform),
        external_moment_base=None if sensed.moment_base is None else _triples(sensed.moment_base),
        angle_unit=unit,
    )


@router.get(
    "/mechanism/mjcf",
    operation_id="mechanism_mjcf",
    response_class=Response,
    responses={
        200: {
            "description": "The mechanism as a MuJoCo model (MJCF), assembled at the home pose",
            # text/xml too (RFC 7303: the same XML), which generated clients read as text
            "content": {
                MJCF_MEDIA_TYPE: {"schema": {"type": "string"}},
                "text/xml": {"schema": {"type": "string"}},
            },
        },
        **PROBLEM_RESPONSES,
    },
)
def mechanism_mjcf(query: Annotated[MjcfQuery, Query()]) -> Response:
    """The MJCF text of the mechanism (Table 1, or the parameters given), for MuJoCo."""
    params = query.model_dump(
        include={"alpha1", "alpha2", "beta", "mass", "radius", "cog_height", "gravity"},
        exclude_none=True,
    )
    mech = convert.mechanism(MechanismOverrides(**params), query.angle_unit)
    drive = Drive(**{
        name: _both(value) for name in ("inertia", "viscous", "coulomb")
        if (value := getattr(query, name)) is not None
    })  # fmt: skip
    options = MjcfOptions(
        link_mass=query.link_mass,
        timestep=query.timestep,
        drive=drive,
        force_range=None if query.torque is None else _both(query.torque),
    )
    text = mjcf(mech, convert.working_mode(query.working_mode), options)
    return Response(
        text,
        media_type=MJCF_MEDIA_TYPE,
        headers={"Content-Disposition": 'attachment; filename="spm_2dof.xml"'},
    )
