"""The mechanism's model: ``GET /v1/mechanism``, ``POST /v1/ik``, ``/v1/fk``, ``/v1/jacobian``,
``/v1/dynamics``. Each route converts its request to SI arrays, calls the planner library and
converts the result back (api.convert); errors become problems (api.problems).
"""

from __future__ import annotations

import dataclasses
import math
from typing import get_args

import numpy as np
from fastapi import APIRouter

from api import convert
from api.deps import SettingsDep
from api.limits import (
    MAX_ABS_ACCELERATION,
    MAX_ABS_ANGLE,
    MAX_ABS_RATE,
    MAX_COG_HEIGHT,
    MAX_GRAVITY,
    MAX_LIST_LENGTH,
    MAX_MASS,
    MAX_RADIUS,
)
from api.problems import PROBLEM_RESPONSES
from api.schemas import (
    AngleUnit,
    DynamicsRequest,
    DynamicsResponse,
    FKRequest,
    FKResponse,
    IKRequest,
    IKResponse,
    JacobianRequest,
    JacobianResponse,
    Limits,
    MechanismInfo,
    ParameterInfo,
    WorkingModeInfo,
)
from planner import (
    MODEL_NAMES,
    Mechanism,
    actuator_torque,
    condition_number,
    differential_kinematics,
    forward_kinematics,
    inverse_kinematics,
)

__all__ = ["router"]

router = APIRouter(prefix="/v1", tags=["model"])

# name: (SI unit, minimum, maximum, exclusive minimum, exclusive maximum, description)
_PARAMETERS: dict[str, tuple[str, float, float, bool, bool, str]] = {
    "alpha1": ("rad", 0.0, math.pi / 2, True, True, "angle of the lower (actuated) links"),
    "alpha2": ("rad", 0.0, math.pi / 2, True, True, "angle of the upper links"),
    "beta": ("rad", 0.0, math.pi / 2, True, True, "tilt of the actuator axes from the base"),
    "mass": ("kg", 0.0, MAX_MASS, True, False, "platform mass m"),
    "radius": ("m", 0.0, MAX_RADIUS, True, False, "platform (thin disk) radius r"),
    "cog_height": ("m", 0.0, MAX_COG_HEIGHT, False, False, "height h of the COG above the pivot"),
    "gravity": ("m/s^2", 0.0, MAX_GRAVITY, False, False, "magnitude g0 of gravity, along -Z"),
}
_UNITS = {
    "orientations": ("rad", "deg"),
    "actuators": ("rad", "deg"),
    "phi": ("rad", "deg"),
    "phi_dot": ("rad/s", "deg/s"),
    "phi_ddot": ("rad/s^2", "deg/s^2"),
    "mechanism.alpha1": ("rad", "deg"),
    "mechanism.alpha2": ("rad", "deg"),
    "mechanism.beta": ("rad", "deg"),
    "mechanism.mass": ("kg", "kg"),
    "mechanism.radius": ("m", "m"),
    "mechanism.cog_height": ("m", "m"),
    "mechanism.gravity": ("m/s^2", "m/s^2"),
    "jacobian": ("1", "1"),
    "condition_number": ("1", "1"),
    "torque": ("N m", "N m"),
}


@router.get("/mechanism")
def mechanism_info(settings: SettingsDep) -> MechanismInfo:
    """Defaults (paper Table 1), units, model names, working modes and the request limits."""
    defaults = Mechanism().as_dict()
    parameters = {
        name: ParameterInfo(
            default=defaults[name],
            default_deg=math.degrees(defaults[name]) if name in convert.ANGLE_PARAMETERS else None,
            unit=unit,
            minimum=low,
            maximum=high,
            exclusive_minimum=open_low,
            exclusive_maximum=open_high,
            description=text,
        )
        for f in dataclasses.fields(Mechanism)
        for name in [f.name]
        for unit, low, high, open_low, open_high, text in [_PARAMETERS[name]]
    }
    return MechanismInfo(
        parameters=parameters,
        units={name: si for name, (si, _) in _UNITS.items()},
        units_deg={name: deg for name, (_, deg) in _UNITS.items()},
        angle_units=list(get_args(AngleUnit)),
        models=list(MODEL_NAMES),
        default_model=MODEL_NAMES[0],
        working_modes={
            name: WorkingModeInfo(leg1=mode.leg1, leg2=mode.leg2)
            for name, mode in convert.WORKING_MODES.items()
        },
        default_working_mode="positive",
        limits=Limits(
            max_list_length=MAX_LIST_LENGTH,
            max_body_bytes=settings.max_body_bytes,
            max_abs_angle=MAX_ABS_ANGLE,
            max_abs_angle_deg=math.degrees(MAX_ABS_ANGLE),
            max_abs_rate=MAX_ABS_RATE,
            max_abs_acceleration=MAX_ABS_ACCELERATION,
        ),
    )


@router.post("/ik", responses=PROBLEM_RESPONSES)
def ik(body: IKRequest) -> IKResponse:
    """Inverse kinematics: actuator angles of platform orientations."""
    unit = body.angle_unit
    mech = convert.mechanism(body.mechanism, unit)
    phi = convert.pairs_to_si(body.orientations, unit, "orientations", MAX_ABS_ANGLE, "rad")
    theta = inverse_kinematics(phi, mech, convert.working_mode(body.working_mode), "orientations")
    return IKResponse(actuators=convert.angles_from_si(theta, unit), angle_unit=unit)


@router.post("/fk", responses=PROBLEM_RESPONSES)
def fk(body: FKRequest) -> FKResponse:
    """Forward kinematics: platform orientations of actuator angles (home assembly mode)."""
    unit = body.angle_unit
    mech = convert.mechanism(body.mechanism, unit)
    theta = convert.pairs_to_si(body.actuators, unit, "actuators", MAX_ABS_ANGLE, "rad")
    phi = forward_kinematics(theta, mech, "actuators")
    return FKResponse(orientations=convert.angles_from_si(phi, unit), angle_unit=unit)


@router.post("/jacobian", responses=PROBLEM_RESPONSES)
def jacobian(body: JacobianRequest) -> JacobianResponse:
    """``J = d theta / d phi`` and its condition number at each orientation."""
    unit = body.angle_unit
    mech = convert.mechanism(body.mechanism, unit)
    phi = convert.pairs_to_si(body.orientations, unit, "orientations", MAX_ABS_ANGLE, "rad")
    state = differential_kinematics(
        phi, mech, convert.working_mode(body.working_mode), "orientations"
    )
    cond = condition_number(state.jacobian)
    convert.require_finite(cond, "condition number", "orientations")
    return JacobianResponse(
        jacobian=[((a, b), (c, d)) for (a, b), (c, d) in state.jacobian.tolist()],
        condition_number=[float(x) for x in cond],
    )


@router.post("/dynamics", responses=PROBLEM_RESPONSES)
def dynamics(body: DynamicsRequest) -> DynamicsResponse:
    """Actuator torques [N m] of platform motions (phi, phi_dot, phi_ddot)."""
    unit = body.angle_unit
    convert.require_equal_lengths(
        "phi", {"phi": len(body.phi), "phi_dot": len(body.phi_dot), "phi_ddot": len(body.phi_ddot)}
    )
    mech = convert.mechanism(body.mechanism, unit)
    phi = convert.pairs_to_si(body.phi, unit, "phi", MAX_ABS_ANGLE, "rad")
    phi_dot = convert.pairs_to_si(body.phi_dot, unit, "phi_dot", MAX_ABS_RATE, "rad/s")
    phi_ddot = convert.pairs_to_si(body.phi_ddot, unit, "phi_ddot", MAX_ABS_ACCELERATION, "rad/s^2")
    torque = actuator_torque(
        phi,
        phi_dot,
        phi_ddot,
        model=body.model,
        mech=mech,
        mode=convert.working_mode(body.working_mode),
        gravity=body.gravity,
    )
    convert.require_finite(torque, "torque", "phi")
    return DynamicsResponse(torque=[(float(a), float(b)) for a, b in np.asarray(torque).tolist()])
