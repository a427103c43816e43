"""What a solver process runs for ``POST /v1/plan``: plan, sample, verify, render.

``PlanJob`` (SI inputs, how to render) goes to a worker process (api.plan.pool); there ``render_plan``
calls ``planner.plan.plan``, which samples the plan and checks the samples too, integrates
the effort (``solve``, giving a ``PlanResult`` of plain arrays) and renders the response body
(api.plan.render), so that neither a ``Trajectory`` (a ruckig one holds C++ objects that do not
pickle) nor the work of serialising a large response reaches the event loop. What comes back is
bytes and a media type, or a ``PlannerError``.
"""

from __future__ import annotations

import numpy as np

from api.plan import render, rosbag
from api.convert import PlanJob
from api.limits import MAX_SAMPLES
from api.plan.result import PlanResult, Rendered
from planner.plain import plain
from planner.plan import plan
from planner.plotting import plot_trajectory

# PlanResult and Rendered live in api.plan.result (re-exported here for the callers of solve)
__all__ = ["PlanResult", "Rendered", "render_plan", "render_result", "solve"]


def solve(job: PlanJob) -> PlanResult:
    """Plan, sampled at ``job.sample_period`` with every sample checked, and the effort."""
    trajectory = plan(
        job.waypoints,
        job.limits,
        method=job.method,
        objective=job.objective,
        model=job.model,
        mech=job.mech,
        mode=job.mode,
        path=job.path,
        duration=job.duration,
        effort_weight=job.effort_weight,
        start_speed=job.start_speed,
        end_speed=job.end_speed,
        gravity=job.gravity,
        time_limit=job.time_limit,
        tolerance=job.tolerance,
        sample_period=job.sample_period,
        max_samples=MAX_SAMPLES,
    )
    # the samples and the planner's own dense check, which covers them (made once, in the worker)
    sample, verification = trajectory.samples, trajectory.verification
    assert sample is not None and verification is not None
    return PlanResult(
        method=trajectory.method,
        objective=trajectory.objective,
        model=trajectory.model,
        duration=float(trajectory.duration),
        waypoint_times=np.asarray(trajectory.waypoint_times, dtype=float),
        sample_period=job.sample_period,
        sample=sample,
        verification=verification,
        stats=plain(trajectory.stats),
        effort=float(trajectory.effort() if verification.effort is None else verification.effort),
    )


def render_plan(job: PlanJob) -> Rendered:
    """``solve(job)`` rendered as ``job.output``: the worker's task."""
    return render_result(solve(job), job)


def render_result(result: PlanResult, job: PlanJob) -> Rendered:
    """A solved plan's body as ``job.output`` (the CLI's batch renders its own results)."""
    if job.output == "csv":
        return Rendered(render.as_csv(result, job.angle_unit).encode(), render.CSV_MEDIA_TYPE)
    if job.output == "mcap":
        return Rendered(rosbag.as_mcap(result, job.joint_names), rosbag.MCAP_MEDIA_TYPE)
    if job.output == "png":
        picture = plot_trajectory(
            result.sample,
            job.limits,
            result.waypoint_times,
            angle_unit=job.angle_unit,
            title=f"{result.method} ({result.objective}, {result.model}): {result.duration:.4g} s",
            waypoints=job.waypoints,
        )
        return Rendered(picture, render.PNG_MEDIA_TYPE)
    body = (
        render.as_joint_trajectory(result, job.joint_names)
        if job.output == "joint_trajectory"
        else render.as_json(result, job.angle_unit)
    )
    return Rendered(render.json_bytes(body), "application/json")
