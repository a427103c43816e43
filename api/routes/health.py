"""Probes and metrics: ``GET /healthz`` (liveness), ``GET /readyz`` (readiness),
``GET /metrics`` (Prometheus, api.metrics)."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Request, Response
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from api.deps import PlanServiceDep
from api.limits import RETRY_AFTER
from api.metrics import CONTENT_TYPE, WorkerMemory, exposition
from api.schemas import Health

__all__ = ["Readiness", "router"]

router = APIRouter(tags=["health"])


class Readiness(BaseModel):
    status: Literal["ready", "starting", "draining"] = Field(
        description="ready: every solver process has started, imported the planners and run a "
        "warm-up plan; starting: not yet; draining: stopping after SIGTERM"
    )
    workers: int = Field(description="[-] solver processes of the service")


@router.get("/healthz")
def healthz() -> Health:
    """200 while the service can answer requests (liveness: restart it if this fails)."""
    return Health(status="ok")


@router.get(
    "/readyz",
    responses={503: {"model": Readiness, "description": "starting or draining"}},
)
def readyz(service: PlanServiceDep) -> JSONResponse:
    """200 once every solver process is warm, 503 before that and while draining
    (readiness: send plans here only while this is 200)."""
    if service.drain.draining:
        status: Literal["ready", "starting", "draining"] = "draining"
    else:
        status = "ready" if service.pool.started else "starting"
    body = Readiness(status=status, workers=service.pool.size).model_dump()
    if status == "ready":
        return JSONResponse(body)
    return JSONResponse(body, status_code=503, headers={"Retry-After": str(RETRY_AFTER)})


@router.get("/metrics", response_class=Response, include_in_schema=False)  # for Prometheus
def metrics(request: Request) -> Response:
    """Prometheus text format: plan durations, queue waits, plans in flight, worker restarts,
    plan sizes, cache hits, worker memory and the process metrics (docs/operations.md)."""
    service = getattr(request.app.state, "plans", None)
    workers = None if service is None else WorkerMemory(lambda: service.pool.pids)
    return Response(exposition(workers), media_type=CONTENT_TYPE)
