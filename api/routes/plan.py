"""Trajectory planning: ``POST /v1/plan``, and ``POST /v1/plan.csv``, ``.png``, ``.mcap``: the
same plan in one format each, for clients generated from the OpenAPI schema (one body schema
per operation).

The request is mapped to the library's input on the event loop (api.plan.request), then
planned, sampled, verified and rendered in a solver process (api.plan.worker, through
api.plan.service and its pool), awaited without blocking the loop. The body's format is the
one the Accept header prefers, else the request's ``format`` (api.plan.formats); the suffixed
operations share its handler (``_answer``) with their output fixed.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response

from api.accept import OCTET_STREAM
from api.deps import PlanServiceDep, SettingsDep
from api.plan.formats import FORMATS, preferred_output
from api.plan.job import Output
from api.plan.render import CSV_MEDIA_TYPE, MCAP_MEDIA_TYPE, PNG_MEDIA_TYPE, csv_header
from api.plan.request import plan_job
from api.plan.service import PlanService
from api.problems import PLAN_PROBLEM_RESPONSES
from api.schemas import JointTrajectory, PlanRequest, PlanResponse
from api.settings import Settings

__all__ = ["ANGLE_UNIT_HEADER", "CACHE_HEADER", "FALLBACK_HEADER", "router"]

router = APIRouter(prefix="/v1", tags=["plan"])
# The unit of every angle of a plan's body: the request's angle_unit, except for the SI-only
# formats (format joint_trajectory, the MCAP bag), which are SI by REP 103 and say rad.
ANGLE_UNIT_HEADER = "Angle-Unit"
CACHE_HEADER = "X-Plan-Cache"  # hit: answered from a plan solved before (api.plan.cache); else miss
# what a fallback returned instead of the method's own plan (PlanResponse.fallback); else "none"
FALLBACK_HEADER = "X-Plan-Fallback"

_HEADERS = {
    ANGLE_UNIT_HEADER: {
        "description": "rad or deg: the unit of every angle, rate and angular acceleration "
        "of the body",
        "schema": {"$ref": "#/components/schemas/AngleUnit"},
    },
    FALLBACK_HEADER: {
        "description": "none, or what was returned instead of the method's own plan "
        "(PlanResponse.fallback.returned): toppra, toppra_slowed, ruckig, ruckig_slowed, "
        "uniform_slowdown",
        "schema": {"type": "string"},
    },
}
_BINARY = {"schema": {"type": "string", "format": "binary"}}
_OK = {
    "description": "The trajectory as JSON: PlanResponse, or JointTrajectory with format "
    "joint_trajectory. CSV, a picture and a ROS 2 bag are the operations plan_csv, plan_png "
    "and plan_mcap (POST /v1/plan.csv, .png, .mcap); this operation also answers them, by "
    "content negotiation, to an Accept header that prefers "
    f"{CSV_MEDIA_TYPE.split(';')[0]}, {PNG_MEDIA_TYPE} or {MCAP_MEDIA_TYPE} to JSON, which a "
    f"client generated from this schema never sends. The {ANGLE_UNIT_HEADER} header names "
    "the unit of the body's angles: rad for the ROS-shaped ones (REP 103) whatever the "
    "request's angle_unit",
    "headers": _HEADERS,
}
# The outputs with an operation of their own, POST /v1/plan.<suffix>: what it answers, and
# how the 200 response is described (binary bodies also as application/octet-stream, so that
# a generated client reads them as bytes).
_SUFFIXED: dict[Output, tuple[str, dict[str, Any]]] = {
    "csv": (
        f"CSV, one row per sample (header: {csv_header('rad')}, ...), in the request's angle_unit",
        {CSV_MEDIA_TYPE.split(";")[0]: {"schema": {"type": "string"}}},
    ),
    "png": (
        "A picture of the plan: actuator angle, velocity, acceleration and torque against "
        "time, and the platform's path",
        {PNG_MEDIA_TYPE: _BINARY, OCTET_STREAM: _BINARY},
    ),
    "mcap": (
        "A ROS 2 bag (MCAP: /joint_trajectory, /joint_states, /tf), always SI (REP 103)",
        {MCAP_MEDIA_TYPE: _BINARY, OCTET_STREAM: _BINARY},
    ),
}


async def _answer(
    body: PlanRequest, settings: Settings, plans: PlanService, output: Output
) -> Response:
    """The plan of ``body`` rendered as ``output``, with its headers."""
    answer = await plans.answer(plan_job(body, settings, output))
    served = FORMATS[output]
    headers = {
        ANGLE_UNIT_HEADER: "rad" if served.si_only else body.angle_unit,
        CACHE_HEADER: "hit" if answer.cached else "miss",
        FALLBACK_HEADER: answer.rendered.fallback or "none",
    }
    if served.filename is not None:
        headers["Content-Disposition"] = f'attachment; filename="{served.filename}"'
    return Response(answer.rendered.body, media_type=answer.rendered.media_type, headers=headers)


@router.post(
    "/plan",
    operation_id="plan",
    response_model=PlanResponse | JointTrajectory,
    responses={200: _OK, **PLAN_PROBLEM_RESPONSES},
)
async def plan(
    body: PlanRequest, request: Request, settings: SettingsDep, plans: PlanServiceDep
) -> Response:
    """A time-optimal, minimum-torque or minimum-effort trajectory through the waypoints,
    verified against the limits. With ``Accept: text/csv``, ``image/png`` or
    ``application/x-mcap``, that format (also its own operation: ``POST /v1/plan.csv``, ...).

    Defaults: method toppra, objective time, model rigid_body, path spline, sample_period
    0.001 s, gravity on, rest to rest. Limits on velocity, acceleration and jerk and the path
    speeds are in the request's angle_unit per s, s^2, s^3; torque is N m. Samples are every
    sample_period from 0, plus the end (with end_on_grid, the end is on that grid too); a plan
    of more than 100000 samples is refused (field sample_period). An infeasible plan is a 422
    whose detail says which limit binds; a plan that does not finish within its own time_limit
    is a 422 naming time_limit. A 503 (with Retry-After) means: try again later (busy, a
    solver process failed, stopping). The same plan asked again, in any format, is not solved
    again (``X-Plan-Cache: hit``).
    """
    output = preferred_output(request.headers.get("accept"), body.format)
    return await _answer(body, settings, plans, output)


def _plan_as(output: Output, description: str) -> Any:
    """The endpoint of ``POST /v1/plan.<output>``: ``POST /v1/plan``'s, in that format."""

    async def endpoint(body: PlanRequest, settings: SettingsDep, plans: PlanServiceDep) -> Response:
        return await _answer(body, settings, plans, output)

    endpoint.__name__ = endpoint.__qualname__ = f"plan_{output}"
    endpoint.__doc__ = (
        f"The plan of POST /v1/plan as {description.split(',')[0].split(':')[0]}, whatever the "
        "request's format member and the Accept header: the same request, solved once for "
        "every format (the cache)."
    )
    return endpoint


for _output, (_description, _content) in _SUFFIXED.items():
    router.add_api_route(
        f"/plan.{_output}",
        _plan_as(_output, _description),
        methods=["POST"],
        operation_id=f"plan_{_output}",
        response_class=Response,
        responses={
            200: {"description": _description, "headers": _HEADERS, "content": _content},
            **PLAN_PROBLEM_RESPONSES,
        },
    )
