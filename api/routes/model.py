"""The mechanism's model: ``GET /v1/mechanism``, ``POST /v1/ik``, ``/v1/fk``, ``/v1/jacobian``,
``/v1/dynamics``. Each route converts its request to SI arrays, calls the planner library and
converts the result back (api.convert); errors become problems (api.problems).
"""

from __future__ import annotations

import math
from typing import TypeVar, get_args

import numpy as np
from fastapi import APIRouter
from numpy.typing import NDArray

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
    MechanismInfo,
    ParameterInfo,
    ServiceMaxima,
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
from planner.model.kinematics import reachable
from planner.model.mechanism import PARAMETERS
from planner.model.workspace import classify

__all__ = ["router"]

router = APIRouter(prefix="/v1", tags=["model"])
T = TypeVar("T")

# The service's own maxima of the parameters the library leaves unbounded above.
_SERVICE_MAXIMA = {
    "mass": MAX_MASS,
    "radius": MAX_RADIUS,
    "cog_height": MAX_COG_HEIGHT,
    "gravity": MAX_GRAVITY,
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


def _parameter_info(name: str, default: float) -> ParameterInfo:
    """The library's spec of a parameter (planner.model.mechanism.PARAMETERS) within the service's
    maximum, if it has one below the library's bound."""
    spec = PARAMETERS[name]
    maximum, exclusive = spec.upper, spec.upper_exclusive
    if name in _SERVICE_MAXIMA and _SERVICE_MAXIMA[name] < maximum:
        maximum, exclusive = _SERVICE_MAXIMA[name], False
    return ParameterInfo(
        default=default,
        default_deg=math.degrees(default) if spec.unit == "rad" else None,
        unit=spec.unit,
        minimum=spec.lower,
        maximum=maximum,
        exclusive_minimum=spec.lower_exclusive,
        exclusive_maximum=exclusive,
        description=spec.description,
    )


@router.get("/mechanism", operation_id="mechanism")
def mechanism_info(settings: SettingsDep) -> MechanismInfo:
    """Defaults (paper Table 1), units, model names, working modes and the request limits."""
    defaults = Mechanism().as_dict()
    parameters = {name: _parameter_info(name, defaults[name]) for name in PARAMETERS}
    return MechanismInfo(
        parameters=parameters,
        units={name: si for name, (si, _) in _UNITS.items()},
        units_deg={name: deg for name, (_, deg) in _UNITS.items()},
        angle_units=list(get_args(AngleUnit.__value__)),
        models=list(MODEL_NAMES),
        default_model=MODEL_NAMES[0],
        working_modes={
            name: WorkingModeInfo(leg1=mode.leg1, leg2=mode.leg2)
            for name, mode in convert.WORKING_MODES.items()
        },
        default_working_mode="positive",
        limits=ServiceMaxima(
            max_list_length=MAX_LIST_LENGTH,
            max_body_bytes=settings.max_body_bytes,
            max_abs_angle=MAX_ABS_ANGLE,
            max_abs_angle_deg=math.degrees(MAX_ABS_ANGLE),
            max_abs_rate=MAX_ABS_RATE,
            max_abs_acceleration=MAX_ABS_ACCELERATION,
        ),
    )


def _scatter(mask: NDArray[np.bool_], rows: list[T]) -> list[T | None]:
    """``rows`` (one per True of ``mask``) in their places of ``mask``, None elsewhere."""
    out: list[T | None] = [None] * len(mask)
    for i, row in zip(np.flatnonzero(mask).tolist(), rows, strict=True):
        out[i] = row
    return out


@router.post(
    "/ik", operation_id="ik", responses=PROBLEM_RESPONSES, response_model_exclude_none=True
)
def ik(body: IKRequest) -> IKResponse:
    """Inverse kinematics: actuator angles of platform orientations. With ``on_unreachable:
    null``, an unreachable pose gets a null row and ``reachable`` says which rows are."""
    unit = body.angle_unit
    mech = convert.mechanism(body.mechanism, unit)
    mode = convert.working_mode(body.working_mode)
    phi = convert.pairs_to_si(body.orientations, unit, "orientations", MAX_ABS_ANGLE, "rad")
    if body.on_unreachable == "null":
        ok = reachable(phi, mech, mode)
        theta = inverse_kinematics(phi[ok], mech, mode, "orientations") if ok.any() else phi[ok]
        rows = _scatter(ok, convert.angles_from_si(theta, unit))
        return IKResponse(actuators=rows, angle_unit=unit, reachable=ok.tolist())
    theta = inverse_kinematics(phi, mech, mode, "orientations")
    return IKResponse(actuators=convert.angles_from_si(theta, unit), angle_unit=unit)


@router.post("/fk", operation_id="fk", responses=PROBLEM_RESPONSES)
def fk(body: FKRequest) -> FKResponse:
    """Forward kinematics: platform orientations of actuator angles (home assembly mode)."""
    unit = body.angle_unit
    mech = convert.mechanism(body.mechanism, unit)
    theta = convert.pairs_to_si(body.actuators, unit, "actuators", MAX_ABS_ANGLE, "rad")
    phi = forward_kinematics(theta, mech, "actuators")
    return FKResponse(orientations=convert.angles_from_si(phi, unit), angle_unit=unit)


@router.post(
    "/jacobian",
    operation_id="jacobian",
    responses=PROBLEM_RESPONSES,
    response_model_exclude_none=True,
)
def jacobian(body: JacobianRequest) -> JacobianResponse:
    """``J = d theta / d phi`` and its condition number at each orientation. With
    ``on_unreachable: null``, a pose outside the workspace or on its boundary (J unbounded)
    gets null rows and ``reachable`` says which rows are."""
    unit = body.angle_unit
    mech = convert.mechanism(body.mechanism, unit)
    phi = convert.pairs_to_si(body.orientations, unit, "orientations", MAX_ABS_ANGLE, "rad")
    if body.on_unreachable == "null":
        mode = convert.working_mode(body.working_mode)
        ok = classify(phi, mech, mode) == 0
        jac = (
            differential_kinematics(phi[ok], mech, mode).jacobian
            if ok.any()
            else np.empty((0, 2, 2))
        )
        cond = condition_number(jac) if ok.any() else np.empty(0)
        finite = np.isfinite(cond) & np.isfinite(jac.reshape(len(cond), 4)).all(axis=1)
        ok[ok] = finite
        matrices = [((a, b), (c, d)) for (a, b), (c, d) in jac[finite].tolist()]
        return JacobianResponse(
            jacobian=_scatter(ok, matrices),
            condition_number=_scatter(ok, [float(x) for x in cond[finite]]),
            reachable=ok.tolist(),
        )
    state = differential_kinematics(
        phi, mech, convert.working_mode(body.working_mode), "orientations"
    )
    cond = condition_number(state.jacobian)
    convert.require_finite(cond, "condition number", "orientations")
    return JacobianResponse(
        jacobian=[((a, b), (c, d)) for (a, b), (c, d) in state.jacobian.tolist()],
        condition_number=[float(x) for x in cond],
    )


@router.post("/dynamics", operation_id="dynamics", responses=PROBLEM_RESPONSES)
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
