"""Sizing the drives, ``POST /v1/sizing``: one plan request and candidate drives, each
candidate planned time-optimally with its joint limits in the service's solver processes
(api.plan.sizing; the physics is planner.sizing's)."""

from __future__ import annotations

from fastapi import APIRouter

from api.deps import PlanServiceDep, SettingsDep
from api.plan.sizing import sized, sizing_input, sizing_response
from api.problems import PLAN_PROBLEM_RESPONSES
from api.schemas.sizing import SizingRequest, SizingResponse

__all__ = ["router"]

router = APIRouter(prefix="/v1", tags=["plan"])


@router.post("/sizing", operation_id="sizing", responses=PLAN_PROBLEM_RESPONSES)
async def sizing(
    body: SizingRequest, settings: SettingsDep, plans: PlanServiceDep
) -> SizingResponse:
    """Which candidate drives can make the plan, and how fast: for each, its joint limits
    (torque N eta peak_torque, velocity max_speed / N, RMS torque N eta continuous_torque, the
    smaller of these and the plan's own), its reflected inertia N^2 rotor_inertia and friction
    added to the plan's drive, the plan's method's time-optimal duration, the ratios of the
    plan's peak torque, peak speed and RMS torque (over the plan's duty) to the candidate's
    limits, and whether it works: a plan exists within every limit and, where the plan gives a
    duration, within it. A candidate without a plan does not work and says why (the problem
    POST /v1/plan would answer); only invalid input is a 422 for the whole request, naming the
    field and index (e.g. candidates.gear_ratio, 2). At most 16 candidates, each one plan under
    the plan's time_limit; sizing results are not cached."""
    request, candidates = sizing_input(body, settings)
    results = await sized(plans, request, candidates)
    return sizing_response(request, results, body.plan.angle_unit)
