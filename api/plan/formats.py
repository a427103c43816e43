"""The output formats of a plan, one row each, and which one a request gets.

``FORMATS`` is the one statement of a format: its media type, its renderer, whether it is
SI whatever the request's ``angle_unit`` (the ROS-shaped ones, REP 103: rad, rad/s, rad/s^2,
N m), the file name it is offered under, and whether an ``Accept`` header can choose it.
``preferred_output`` is the content negotiation of ``POST /v1/plan``: a format an ``Accept``
header prefers to JSON (RFC 9110, section 12.5.1), else the request's ``format`` member.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from api.media_type import JSON_MEDIA_TYPE
from api.plan import render
from api.plan.job import Output, PlanJob
from api.plan.result import PlanResult

__all__ = ["FORMATS", "OutputFormat", "preferred_output", "quality"]


@dataclass(frozen=True)
class OutputFormat:
    """How one format is served."""

    media_type: str  # of the response (Content-Type)
    render: Callable[[PlanResult, PlanJob], bytes]  # the body of a solved plan
    si_only: bool  # SI whatever the request's angle_unit (its Angle-Unit header says rad)
    filename: str | None = None  # offered as an attachment under this name
    negotiable: bool = False  # an Accept header that prefers its media type chooses it


def _json(result: PlanResult, job: PlanJob) -> bytes:
    return render.json_bytes(render.as_json(result, job.angle_unit))


def _joint_trajectory(result: PlanResult, job: PlanJob) -> bytes:
    return render.json_bytes(render.as_joint_trajectory(result, job.joint_names))


def _csv(result: PlanResult, job: PlanJob) -> bytes:
    return render.as_csv(result, job.angle_unit).encode()


def _png(result: PlanResult, job: PlanJob) -> bytes:
    from planner.plotting import plot_trajectory  # matplotlib's figure code only for a picture

    return plot_trajectory(
        result.sample,
        job.input.limits,
        result.waypoint_times,
        angle_unit=job.angle_unit,
        title=f"{result.method} ({result.objective}, {result.model}): {result.duration:.4g} s",
        waypoints=job.input.waypoints,
    )


def _mcap(result: PlanResult, job: PlanJob) -> bytes:
    from api.plan import rosbag  # rosbags only for a bag

    return rosbag.as_mcap(result, job.joint_names)


# The negotiable ones in the order that breaks a tie between equal Accept qualities.
FORMATS: dict[Output, OutputFormat] = {
    "json": OutputFormat(JSON_MEDIA_TYPE, _json, si_only=False),
    "joint_trajectory": OutputFormat(JSON_MEDIA_TYPE, _joint_trajectory, si_only=True),
    "csv": OutputFormat(render.CSV_MEDIA_TYPE, _csv, si_only=False, negotiable=True),
    "png": OutputFormat(render.PNG_MEDIA_TYPE, _png, si_only=False, negotiable=True),
    "mcap": OutputFormat(
        render.MCAP_MEDIA_TYPE, _mcap, si_only=True, filename="plan.mcap", negotiable=True
    ),
}
# The request's ``format`` member (api.schemas.PlanFormat) and the output it names
_BY_FORMAT: dict[str, Output] = {"default": "json", "joint_trajectory": "joint_trajectory"}


def quality(accept: str, media_type: str) -> float:
    """The q of ``media_type`` in an Accept header: that of its most specific range, 0 if none
    matches (RFC 9110, section 12.5.1; parameters other than q are ignored)."""
    main = media_type.split(";")[0].split("/")[0]
    exact = media_type.split(";")[0]
    best, q_best = -1, 0.0
    for item in accept.split(","):
        name, *params = (part.strip() for part in item.split(";"))
        rank = {exact: 2, f"{main}/*": 1, "*/*": 0}.get(name.lower(), -1)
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
        best, q_best = rank, q
    return q_best


def preferred_output(accept: str | None, json_format: str) -> Output:
    """The format an Accept header prefers to JSON (the first of equal ones, in FORMATS'
    order), else the one the request's ``format`` names (``default``: json)."""
    if accept:
        json_q = quality(accept, JSON_MEDIA_TYPE)
        offers = [
            (name, quality(accept, f.media_type)) for name, f in FORMATS.items() if f.negotiable
        ]
        best, best_q = max(offers, key=lambda offer: offer[1])
        if best_q > json_q:
            return best
    return _BY_FORMAT[json_format]
