"""Trajectory planning: ``POST /v1/plan``.

The request is mapped to the library's input on the event loop (api.plan.request), then
planned, sampled, verified and rendered in a solver process (api.plan.worker, through
api.plan.service and its pool), awaited without blocking the loop. The body's format is the
one the Accept header prefers, else the request's ``format`` (api.plan.formats).
"""

from __future__ import annotations

from fastapi import APIRouter, Request, Response

from api.deps import PlanServiceDep, SettingsDep
from api.plan.formats import FORMATS, preferred_output
from api.plan.render import CSV_MEDIA_TYPE, PNG_MEDIA_TYPE, csv_header
from api.plan.request import plan_job
from api.plan.rosbag import MCAP_MEDIA_TYPE
from api.problems import PLAN_PROBLEM_RESPONSES
from api.schemas import JointTrajectory, PlanRequest, PlanResponse

__all__ = ["ANGLE_UNIT_HEADER", "CACHE_HEADER", "FALLBACK_HEADER", "router"]

router = APIRouter(prefix="/v1", tags=["plan"])
# The unit of every angle of a plan's body: the request's angle_unit, except for the SI-only
# formats (format joint_trajectory, the MCAP bag), which are SI by REP 103 and say rad.
ANGLE_UNIT_HEADER = "Angle-Unit"
CACHE_HEADER = "X-Plan-Cache"  # hit: answered from a plan solved before (api.plan.cache); else miss
# what a fallback returned instead of the method's own plan (PlanResponse.fallback); else "none"
FALLBACK_HEADER = "X-Plan-Fallback"

_OK = {
    "description": "The trajectory: JSON (PlanResponse, or JointTrajectory with format "
    f"joint_trajectory), CSV with Accept: text/csv (header: {csv_header('rad')}, ...), a "
    f"picture with Accept: {PNG_MEDIA_TYPE}, or a ROS 2 bag (MCAP: /joint_trajectory, "
    f"/joint_states, /tf) with Accept: {MCAP_MEDIA_TYPE} or format mcap. The "
    f"{ANGLE_UNIT_HEADER} header names the unit of the body's angles: rad for the ROS-shaped "
    "ones (REP 103) whatever the request's angle_unit",
    "headers": {
        ANGLE_UNIT_HEADER: {
            "description": "rad or deg: the unit of every angle, rate and angular acceleration "
            "of the body",
            "schema": {"type": "string", "enum": ["rad", "deg"]},
        },
        FALLBACK_HEADER: {
            "description": "none, or what was returned instead of the method's own plan "
            "(PlanResponse.fallback.returned): toppra, toppra_slowed, ruckig, ruckig_slowed, "
            "uniform_slowdown",
            "schema": {"type": "string"},
        },
    },
    "content": {
        CSV_MEDIA_TYPE.split(";")[0]: {"schema": {"type": "string"}},
        PNG_MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}},
        MCAP_MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}},
    },
}


@router.post(
    "/plan",
    response_model=PlanResponse | JointTrajectory,
    responses={200: _OK, **PLAN_PROBLEM_RESPONSES},
)
async def plan(
    body: PlanRequest, request: Request, settings: SettingsDep, plans: PlanServiceDep
) -> Response:
    """A time-optimal, minimum-torque or minimum-effort trajectory through the waypoints,
    verified against the limits. With ``Accept: image/png``, a picture of it.

    Defaults: method toppra, objective time, model rigid_body, path spline, sample_period
    0.001 s, gravity on, rest to rest. Limits on velocity, acceleration and jerk and the path
    speeds are in the request's angle_unit per s, s^2, s^3; torque is N m. Samples are every
    sample_period from 0, plus the end; a plan of more than 100000 samples is refused
    (field sample_period). An infeasible plan is a 422 whose detail says which limit binds;
    a plan that does not finish within its own time_limit is a 422 naming time_limit. A 503
    (with Retry-After) means: try again later (busy, a solver process failed, stopping).
    The same plan asked again, in any format, is not solved again (``X-Plan-Cache: hit``).
    """
    output = preferred_output(request.headers.get("accept"), body.format)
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
