"""A plan request (``api.schemas.PlanRequest``) mapped to the library's one input.

``plan_job`` is the one place where the HTTP schema meets ``planner.problem.PlanInput``: angles,
rates and limits converted from the request's ``angle_unit`` to SI (each within the service's
limits, named by field and index), the service's ``time_limit`` setting applied, and the
rendering kept apart (``PlanJob``: the input, and how to render its result). Every other check
of the options is the library's, made once when the ``PlanInput`` is built.
"""

from __future__ import annotations

from typing import Any

from api.convert import (
    RAD_PER_UNIT,
    limit_pair_to_si,
    mechanism,
    pairs_to_si,
    scalar_to_si,
    working_mode,
)
from api.limits import (
    MAX_ABS_ACCELERATION,
    MAX_ABS_ANGLE,
    MAX_ABS_JERK,
    MAX_ABS_RATE,
    MAX_SAMPLES,
    MAX_TORQUE,
)
from api.plan.job import Output, PlanJob
from api.schemas import (
    AngleUnit,
    MechanismOverrides,
    PlanLimits,
    PlanMechanism,
    PlanRequest,
    PlanStart,
)
from api.settings import Settings
from planner.duty import NO_DWELL, Duty
from planner.errors import InvalidInput
from planner.model.drive import NO_DRIVE, Drive
from planner.model.mechanism import Mechanism
from planner.model.payload import RANGED, PayloadRange
from planner.problem import PlanInput
from planner.start import StartState
from planner.torque_speed import FIELD as TORQUE_SPEED
from planner.torque_speed import TorqueSpeed, torque_speed
from planner.trajectory import Limits

__all__ = ["plan_job"]


def plan_job(body: PlanRequest, settings: Settings, output: Output) -> PlanJob:
    """The job of ``body``, rendered as ``output``; InvalidInput naming the field if refused."""
    time_limit = settings.default_time_limit if body.time_limit is None else body.time_limit
    if time_limit > settings.max_time_limit:
        raise InvalidInput(
            f"time_limit = {time_limit:g} s is above this service's limit of "
            f"{settings.max_time_limit:g} s",
            field="time_limit",
        )
    if body.joint_names[0] == body.joint_names[1]:
        raise InvalidInput(
            f"joint_names[1] = {body.joint_names[1]!r} repeats joint_names[0]: the two "
            "actuators need distinct joint names",
            field="joint_names",
            index=1,
        )
    unit = body.angle_unit
    mech, payload = _mechanism_and_payload(body.mechanism, unit)
    request = PlanInput(
        pairs_to_si(body.waypoints, unit, "waypoints", MAX_ABS_ANGLE, "rad"),
        _limits(body.limits, unit),
        method=body.method,
        objective=body.objective,
        duration=body.duration,
        effort_weight=body.effort_weight,
        tolerance=body.tolerance,
        time_limit=time_limit,
        fallback=body.fallback,
        model=body.model,
        mech=mech,
        payload=payload,
        mode=working_mode(body.working_mode),
        gravity=body.gravity,
        drive=NO_DRIVE if body.drive is None else Drive(**body.drive.model_dump()),
        duty=NO_DWELL if body.duty is None else Duty(dwell=body.duty.dwell),
        start=None if body.start is None else _start(body.start, unit),
        path=body.path,
        start_speed=scalar_to_si(body.start_speed, unit, "start_speed", MAX_ABS_RATE, "rad/s"),
        end_speed=scalar_to_si(body.end_speed, unit, "end_speed", MAX_ABS_RATE, "rad/s"),
        sample_period=body.sample_period,
        max_samples=MAX_SAMPLES,
        end_on_grid=body.end_on_grid,
    )
    return PlanJob(request, output, unit, body.joint_names)


def _mechanism_and_payload(
    given: PlanMechanism | None, unit: AngleUnit
) -> tuple[Mechanism, PayloadRange | None]:
    """The request's mechanism, each ranged parameter at its upper end, and its ranges (None
    where every parameter is a number)."""
    if given is None:
        return mechanism(None, unit), None
    values = given.model_dump(exclude_none=True)
    ranges = {name: tuple(values.pop(name)) for name in RANGED if name in values}
    scalars = {name: pair[1] for name, pair in ranges.items()}
    mech = mechanism(MechanismOverrides(**values, **scalars), unit)
    wide = {name: pair for name, pair in ranges.items() if pair[0] != pair[1]}
    return mech, (PayloadRange(**wide) if wide else None)


def _start(start: PlanStart, unit: AngleUnit) -> StartState:
    """The request's start state in SI, each value within the service's limits."""

    def pair(values: tuple[float, float], name: str, limit: float, si: str) -> tuple[float, float]:
        return limit_pair_to_si(values, unit, f"start.{name}", limit, si)

    return StartState(
        position=pair(start.position, "position", MAX_ABS_ANGLE, "rad"),
        velocity=pair(start.velocity, "velocity", MAX_ABS_RATE, "rad/s"),
        acceleration=pair(start.acceleration, "acceleration", MAX_ABS_ACCELERATION, "rad/s^2"),
    )


def _limits(limits: PlanLimits, unit: AngleUnit) -> Limits:
    """The request's limits in SI, each rate within the service's limit."""

    def optional(
        values: tuple[float, float] | None, name: str, limit: float, si: str
    ) -> tuple[float, float] | None:
        return None if values is None else limit_pair_to_si(values, unit, name, limit, si)

    return Limits(
        torque=limits.torque,
        velocity=limit_pair_to_si(limits.velocity, unit, "limits.velocity", MAX_ABS_RATE, "rad/s"),
        acceleration=optional(
            limits.acceleration, "limits.acceleration", MAX_ABS_ACCELERATION, "rad/s^2"
        ),
        jerk=optional(limits.jerk, "limits.jerk", MAX_ABS_JERK, "rad/s^3"),
        rms_torque=limits.rms_torque,
        torque_speed=None if limits.torque_speed is None else _envelope(limits.torque_speed, unit),
    )


def _envelope(curves: list[Any], unit: AngleUnit) -> TorqueSpeed:
    """The request's torque-speed envelope in SI (planner.torque_speed checks its shape and
    order, naming the point), its speeds and torques within the service's limits."""
    envelope = torque_speed(curves, RAD_PER_UNIT[unit], f"{unit}/s")
    for i, points in enumerate(envelope.points):
        if points[-1, 0] > MAX_ABS_RATE or points[0, 1] > MAX_TORQUE:
            raise InvalidInput(
                f"{TORQUE_SPEED} (actuator {i + 1}): speeds up to "
                f"{MAX_ABS_RATE / RAD_PER_UNIT[unit]:.6g} {unit}/s and torques up to "
                f"{MAX_TORQUE:g} N m, got {points[-1, 0] / RAD_PER_UNIT[unit]:g} {unit}/s and "
                f"{points[0, 1]:g} N m",
                field=TORQUE_SPEED,
                index=len(points) - 1 if points[-1, 0] > MAX_ABS_RATE else 0,
            )
    return envelope
