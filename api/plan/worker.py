"""What a solver process (api.plan.pool) runs for ``POST /v1/plan``, as picklable functions.

- ``solve(job)``: ``planner.plan`` of the job's input, which samples the plan and checks the
  samples too, and the effort: a ``PlanResult`` of plain arrays, so that neither a
  ``Trajectory`` (a ruckig one holds C++ objects that do not pickle) nor the work of
  serialising a large response reaches the event loop.
- ``solve_and_render(job)``: a plan not in the cache, solved and rendered in one round trip; the
  ``PlanResult`` comes back too, for the server's cache (api.plan.cache).
- ``render_solved((result, job))``: another format of a cached plan: render only.
- ``warm_up(lane)``: one small ``toppra`` plan, solved and rendered as JSON and as a PNG, and
  a ``toppra`` and a ``ruckig`` re-plan from a moving start, so that imports (matplotlib
  included), first-call compilation and caches are paid at start-up, not by a user's plan;
  and, but for a process of the cheap lane (which never runs
  collocation), the common collocation NLPs built (``planner.planners.collocation.warm_up``).
- ``start_process(lane)``: what every new solver process runs before it counts as ready:
  ``warm_up``, then its heap frozen (``gc.freeze``): the ~190,000 objects that the imports and
  the warm-up made live as long as the process, and are left out of every later collection.
  Measured on 2026-12-21 in a warm process: a full collection took 125 to 140 ms, against
  0.002 ms once frozen; one that fell in a plan would delay a controller's re-plan by 3 ticks.

What comes back is data and ``Rendered`` bytes with their media type, or a ``PlannerError``.
"""

from __future__ import annotations

import dataclasses
import gc

import numpy as np

from api.plan.formats import FORMATS
from api.plan.job import PlanJob
from api.plan.lanes import CHEAP, GENERAL
from api.plan.request import plan_job
from api.plan.result import PlanResult, Rendered
from api.schemas import PlanRequest
from api.settings import Settings
from planner.plain import plain
from planner.planning import plan

__all__ = [
    "REPLAN_WARM_UPS",
    "WARM_UP_REQUEST",
    "render_result",
    "render_solved",
    "solve",
    "solve_and_render",
    "start_process",
    "warm_up",
]

# A small plan of the documented kind: three waypoints, toppra, rest to rest.
WARM_UP_REQUEST = {
    "waypoints": [[0.0, 0.0], [10.0, -10.0], [-5.0, 8.0]],
    "angle_unit": "deg",
    "method": "toppra",
    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    "sample_period": 0.01,
}
# ... and a controller's re-plans from a moving start, which run the compiled loops a plan from
# rest does not (a start's grid refinement, a ruckig chain's phases, forward kinematics): loaded
# (or, on a machine's first start, compiled) before the first user's plan. The toppra one is a
# re-plan of benchmarks.replan whose start the coarse grids cut off (start_grid refines them).
REPLAN_WARM_UPS = (
    {
        "method": "toppra",
        "start": {
            "position": [1.108179417160803, 0.8198743330889693],
            "velocity": [-0.061533460011021515, 0.6916567712462149],
            "acceleration": [-1.9455954959299764, -17.91215729526629],
        },
        "waypoints": [
            [0.0785187973603583, 0.07117698035335146],
            [0.08748870062697842, 0.07399311244760026],
            [0.10413515712381066, 0.09409733935791784],
        ],
        "limits": {"torque": [5.0, 5.0], "velocity": [2.0, 2.0], "acceleration": [20.0, 20.0]},
        "sample_period": 0.01,
    },
    {
        "method": "ruckig",
        "start": {"position": [0.98125751, 0.98125751], "velocity": [0.2, -0.1]},  # home pose
        "waypoints": [[0.035, -0.017], [0.07, 0.017]],
        "limits": {
            "torque": [5.0, 5.0],
            "velocity": [2.0, 2.0],
            "acceleration": [20.0, 20.0],
            "jerk": [400.0, 400.0],
        },
        "sample_period": 0.01,
    },
)


def solve(job: PlanJob) -> PlanResult:
    """Plan, sampled at the input's ``sample_period`` with every sample checked, and the
    effort."""
    trajectory = plan(job.input)
    # the samples and the planner's own dense check, which covers them (made once, here)
    sample, verification = trajectory.samples, trajectory.verification
    assert sample is not None and verification is not None and job.input.sample_period
    return PlanResult(
        method=trajectory.method,
        objective=trajectory.objective,
        model=trajectory.model,
        duration=float(trajectory.duration),
        waypoint_times=np.asarray(trajectory.waypoint_times, dtype=float),
        sample_period=job.input.sample_period,
        sample=sample,
        verification=verification,
        stats=plain(trajectory.stats),
        effort=float(trajectory.effort() if verification.effort is None else verification.effort),
        warm_start=trajectory.warm_start,
    )


def render_result(result: PlanResult, job: PlanJob) -> Rendered:
    """A solved plan's body as ``job.output`` (api.plan.formats)."""
    output = FORMATS[job.output]
    return Rendered(output.render(result, job), output.media_type, result.fallback)


def solve_and_render(job: PlanJob) -> tuple[PlanResult, Rendered]:
    """Solve ``job`` and render it as ``job.output``."""
    result = solve(job)
    return result, render_result(result, job)


def render_solved(solved: tuple[PlanResult, PlanJob]) -> Rendered:
    """A plan solved before (the cache's), rendered as its job's ``output``."""
    result, job = solved
    return render_result(result, job)


def warm_up(lane: str = GENERAL, collocation: bool = True) -> None:
    """Plan and render WARM_UP_REQUEST once, and in the GENERAL lane, with ``collocation``
    (``Settings.warm_up_collocation``), build the common collocation NLPs (see the module's
    docstring)."""
    job = plan_job(PlanRequest.model_validate(WARM_UP_REQUEST), Settings(), "json")
    result, _ = solve_and_render(job)
    render_result(result, dataclasses.replace(job, output="png"))
    for request in REPLAN_WARM_UPS:
        solve_and_render(plan_job(PlanRequest.model_validate(request), Settings(), "json"))
    if lane == CHEAP or not collocation:
        return  # collocation is never cheap (api.plan.cost): its NLPs would go unused here
    from planner.planners.collocation import warm_up as warm_collocation  # casadi: here only

    warm_collocation()  # the common collocation NLPs (planner.planners.collocation.warmup)


def start_process(lane: str = GENERAL, collocation: bool = True) -> None:
    """``warm_up(lane, collocation)``, then the process's heap frozen (see the module's
    docstring)."""
    warm_up(lane, collocation)
    gc.collect()  # what the warm-up left as garbage is not kept for good
    gc.freeze()
