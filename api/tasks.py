"""What the server hands to its solver processes (api.plan.pool), as picklable module functions.

- ``solve_and_render(job)``: a plan not in the cache: solve it (api.plan.worker) and render it, in one
  round trip; the ``PlanResult`` comes back too, for the server's cache (api.plan.cache).
- ``render_solved((result, job))``: another format of a cached plan: render only.
- ``warm_up()``: run once by every new solver process before it counts as ready: one small
  ``toppra`` plan, solved and rendered as JSON and as a PNG, so that imports (matplotlib
  included), first-call compilation and caches are paid at start-up, not by a user's plan.
"""

from __future__ import annotations

import dataclasses

from api.convert import PlanJob, plan_job
from api.plan.worker import PlanResult, Rendered, render_result, solve
from api.schemas import PlanRequest
from api.settings import Settings

__all__ = ["WARM_UP_REQUEST", "render_solved", "solve_and_render", "warm_up"]

# A small plan of the documented kind: three waypoints, toppra, rest to rest.
WARM_UP_REQUEST = {
    "waypoints": [[0.0, 0.0], [10.0, -10.0], [-5.0, 8.0]],
    "angle_unit": "deg",
    "method": "toppra",
    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    "sample_period": 0.01,
}


def solve_and_render(job: PlanJob) -> tuple[PlanResult, Rendered]:
    """Solve ``job`` and render it as ``job.output``."""
    result = solve(job)
    return result, render_result(result, job)


def render_solved(solved: tuple[PlanResult, PlanJob]) -> Rendered:
    """A plan solved before (the cache's), rendered as its job's ``output``."""
    result, job = solved
    return render_result(result, job)


def warm_up() -> None:
    """Plan and render WARM_UP_REQUEST once (see the module's docstring)."""
    job = plan_job(PlanRequest.model_validate(WARM_UP_REQUEST), Settings(), "json")
    result, _ = solve_and_render(job)
    render_result(result, dataclasses.replace(job, output="png"))
