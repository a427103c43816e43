"""A sizing request (``api.schemas.sizing.SizingRequest``) mapped to the library and back.

``sizing_input`` is the one place where the request meets ``planner.sizing``: the plan request
mapped as ``POST /v1/plan`` maps it (api.plan.request.plan_job), each candidate made a
``planner.sizing.Candidate`` (a refusal named ``candidates.<member>`` with the candidate's
index). ``sized`` checks the plan request once (``planner.sizing.check_request``: its errors
are the whole request's) and plans every candidate, both in the service's solver processes: each
candidate one plan,
bounded as a plan is (the plan's ``time_limit`` plus the service's margin), at most as many at
once as the pool has workers for plans, so that a sizing queues behind other requests no longer
than a plan; a candidate past its bound is a candidate that does not work (``time_limit``).
``sizing_response`` gives the body of the results, each refusal as the problem POST /v1/plan
would answer.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Sequence

from api.client import current_client
from api.plan.pool import WorkerTimeout
from api.plan.request import plan_job
from api.plan.service import PlanService
from api.problems import problem_of
from api.schemas import AngleUnit
from api.schemas.sizing import (
    CandidateSizing,
    JointLimits,
    SizingCandidate,
    SizingReason,
    SizingRequest,
    SizingResponse,
)
from api.settings import Settings
from planner.errors import InvalidInput, SolverTimeout
from planner.problem import PlanInput
from planner.sizing import (
    RPM,
    Candidate,
    SizingResult,
    check_candidates,
    check_request,
    size_candidate,
)

__all__ = ["size_in_worker", "sized", "sizing_input", "sizing_response"]

log = logging.getLogger(__name__)


def sizing_input(body: SizingRequest, settings: Settings) -> tuple[PlanInput, list[Candidate]]:
    """The plan's input and the candidates of ``body``; InvalidInput naming the field if
    refused."""
    request = plan_job(body.plan, settings, "json").input
    candidates = [_candidate(c, i) for i, c in enumerate(body.candidates)]
    check_candidates(candidates)
    return request, candidates


def _candidate(given: SizingCandidate, index: int) -> Candidate:
    where = f"candidates[{index}]"
    if (given.max_speed is None) == (given.max_speed_rpm is None):
        raise InvalidInput(
            f"{where}: give the motor's maximum speed once, as max_speed [rad/s] or "
            "max_speed_rpm [rpm]",
            field="candidates.max_speed",
            index=index,
        )
    speed = given.max_speed if given.max_speed is not None else given.max_speed_rpm * RPM  # type: ignore[operator]
    try:
        return Candidate(
            given.gear_ratio,
            given.rotor_inertia,
            given.peak_torque,
            given.continuous_torque,
            speed,
            efficiency=given.efficiency,
            viscous=given.viscous,
            coulomb=given.coulomb,
            name=given.name if given.name is not None else str(index),
        )
    except InvalidInput as exc:
        raise InvalidInput(
            f"{where}: {exc.message}", field=f"candidates.{exc.field}", index=index
        ) from None


def size_in_worker(job: tuple[PlanInput, Candidate]) -> SizingResult:
    """``planner.sizing.size_candidate`` of one candidate, in a solver process."""
    return size_candidate(*job)


async def sized(
    plans: PlanService, request: PlanInput, candidates: Sequence[Candidate]
) -> list[SizingResult]:
    """Each candidate's result, in order (module docstring); counted as one plan in flight."""
    pool, settings = plans.pool, plans.settings
    bound = request.time_limit + settings.solve_margin
    slots = asyncio.Semaphore(max(1, pool.size - pool.reserved))

    async def one(candidate: Candidate) -> SizingResult:
        async with slots:
            try:
                return await pool.run(size_in_worker, (request, candidate), bound)
            except WorkerTimeout:
                late = SolverTimeout(
                    f"method {request.method!r} did not finish within the plan's time_limit of "
                    f"{request.time_limit:g} s, nor within the service's margin of "
                    f"{settings.solve_margin:g} s after it",
                    field="time_limit",
                )
                return SizingResult(candidate, False, None, None, None, None, None, late)

    started = time.perf_counter()
    with plans.drain.plan(), plans.clients.hold(current_client()):
        try:
            await pool.run(check_request, request, bound, cheap=True)
        except WorkerTimeout:
            raise SolverTimeout(
                f"the plan's path was not checked within its time_limit of "
                f"{request.time_limit:g} s and the service's margin",
                field="time_limit",
            ) from None
        results = list(await asyncio.gather(*(one(c) for c in candidates)))
    log.info(
        "sizing %s of %d candidates: %d work, in %.1f ms",
        request.method,
        len(results),
        sum(r.works for r in results),
        1e3 * (time.perf_counter() - started),
        extra={"method": request.method, "candidates": len(results)},
    )
    return results


def _reason(result: SizingResult, unit: AngleUnit) -> SizingReason | None:
    if result.reason is None:
        return None
    problem = problem_of(result.reason, unit)
    return SizingReason(**{k: problem[k] for k in SizingReason.model_fields})


def sizing_response(
    request: PlanInput, results: Sequence[SizingResult], unit: AngleUnit
) -> SizingResponse:
    """The body of ``results``, the sizing of ``request`` (problems' details in ``unit``)."""
    rows = [
        CandidateSizing(
            name=r.candidate.name,
            gear_ratio=r.candidate.gear_ratio,
            joint=JointLimits(
                torque=r.candidate.joint_torque,
                velocity=r.candidate.joint_velocity,
                rms_torque=r.candidate.joint_rms_torque,
                inertia=r.candidate.joint_inertia,
            ),
            works=r.works,
            duration=r.duration,
            torque_ratio=r.torque_ratio,
            speed_ratio=r.speed_ratio,
            rms_ratio=r.rms_ratio,
            rms_torque=r.rms_torque,
            reason=_reason(r, unit),
        )
        for r in results
    ]
    working = [(r.duration, k) for k, r in enumerate(results) if r.works and r.duration]
    return SizingResponse(
        method=request.method,
        objective="time",
        required_duration=request.duration,
        fastest=min(working)[1] if working else None,
        candidates=rows,
    )
