"""Trajectory planning: ``POST /v1/plan``.

The request is checked and converted to SI on the event loop (api.convert), then planned,
sampled, verified and rendered in a solver process (api.plan.worker, through api.plan.pool), awaited
without blocking the loop. ``Accept: text/csv`` gets CSV, ``Accept: image/png`` a picture
(planner.plotting), ``Accept: application/x-mcap`` a ROS 2 bag (api.plan.rosbag), otherwise the
request's ``format``.
"""

from __future__ import annotations

from fastapi import APIRouter, Request, Response

from api import convert
from api.deps import PlanServiceDep, SettingsDep
from api.plan.render import CSV_MEDIA_TYPE, PNG_MEDIA_TYPE, csv_header
from api.plan.rosbag import MCAP_MEDIA_TYPE
from api.problems import PLAN_PROBLEM_RESPONSES
from api.schemas import JointTrajectory, PlanRequest, PlanResponse

__all__ = [
    "ANGLE_UNIT_HEADER",
    "CACHE_HEADER",
    "MCAP_FILENAME",
    "preferred_output",
    "router",
]

router = APIRouter(prefix="/v1", tags=["plan"])
# The unit of every angle of a plan's body: the request's angle_unit, except for the ROS-shaped
# outputs (format joint_trajectory, the MCAP bag), which are SI by REP 103 and say rad.
ANGLE_UNIT_HEADER = "Angle-Unit"
MCAP_FILENAME = "plan.mcap"
CACHE_HEADER = "X-Plan-Cache"  # hit: answered from a plan solved before (api.plan.cache); else miss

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
        }
    },
    "content": {
        CSV_MEDIA_TYPE.split(";")[0]: {"schema": {"type": "string"}},
        PNG_MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}},
        MCAP_MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}},
    },
}


def _quality(accept: str, media_type: str) -> float:
    """The q of ``media_type`` in an Accept header: that of its most specific range, 0 if none
    matches (RFC 9110, section 12.5.1; parameters other than q are ignored)."""
    main = media_type.split("/")[0]
    best, quality = -1, 0.0
    for item in accept.split(","):
        name, *params = (part.strip() for part in item.split(";"))
        rank = {media_type: 2, f"{main}/*": 1, "*/*": 0}.get(name.lower(), -1)
        if rank <= best:
            continue
        q = 1.0
        for param in params:
            key, _, value = param.partition("=")
            if key.strip().lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
        best, quality = rank, q
    return quality


def preferred_output(accept: str | None, json_format: str) -> convert.Output:
    """CSV, PNG or the MCAP bag where the Accept header prefers it to JSON (on a tie, in that
    order), else the request's ``format``."""
    if accept:
        json_q = _quality(accept, "application/json")
        offers: list[tuple[convert.Output, float]] = [
            ("csv", _quality(accept, "text/csv")),
            ("png", _quality(accept, PNG_MEDIA_TYPE)),
            ("mcap", _quality(accept, MCAP_MEDIA_TYPE)),
        ]
        best, best_q = max(offers, key=lambda offer: offer[1])  # the first of equal ones
        if best_q > json_q:
            return best
    return (
        "mcap"
        if json_format == "mcap"
        else ("joint_trajectory" if json_format == "joint_trajectory" else "json")
    )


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
    job = convert.plan_job(body, settings, output)
    answer = await plans.answer(job)
    rendered = answer.rendered
    unit = "rad" if output in convert.ROS_OUTPUTS else body.angle_unit
    headers = {ANGLE_UNIT_HEADER: unit, CACHE_HEADER: "hit" if answer.cached else "miss"}
    if output == "mcap":
        headers["Content-Disposition"] = f'attachment; filename="{MCAP_FILENAME}"'
    return Response(rendered.body, media_type=rendered.media_type, headers=headers)
