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
from api.problems import DRAINING, PROBLEM_MEDIA_TYPE, STARTING, problem_response
from api.schemas import Health

__all__ = ["Readiness", "router"]

router = APIRouter(tags=["health"])


class Readiness(BaseModel):
    status: Literal["ready"] = Field(
        description="every solver process has started, imported the planners and run a warm-up plan"
    )
    workers: int = Field(description="[-] solver processes of the service")


@router.get("/healthz", operation_id="health")
def healthz() -> Health:
    """200 while the service can answer requests (liveness: restart it if this fails)."""
    return Health(status="ok")


@router.get(
    "/readyz",
    operation_id="ready",
    responses={
        503: {
            "description": "Not ready: starting (the solver processes are not all warm yet) "
            "or draining (stopping after SIGTERM); the problem's type says which",
            "headers": {"Retry-After": {"schema": {"type": "integer"}, "required": True}},
            "content": {PROBLEM_MEDIA_TYPE: {"schema": {"$ref": "#/components/schemas/Problem"}}},
        }
    },
)
def readyz(service: PlanServiceDep) -> Response:
    """200 once every solver process is warm, 503 before that and while draining
    (readiness: send plans here only while this is 200)."""
    workers = service.pool.size
    warm = service.pool.started or not service.settings.warm_up
    if warm and not service.drain.draining:
        return JSONResponse(Readiness(status="ready", workers=workers).model_dump())
    kind, detail = (
        (DRAINING, "the service is stopping (SIGTERM) and takes no new plans")
        if service.drain.draining
        else (STARTING, f"the {workers} solver processes are starting and warming up")
    )
    return problem_response(
        kind.status,
        kind.title,
        detail,
        kind.uri,
        {"workers": workers},
        headers={"Retry-After": str(RETRY_AFTER)},
    )


@router.get("/metrics", response_class=Response, include_in_schema=False)  # for Prometheus
def metrics(request: Request) -> Response:
    """Prometheus text format: plan durations, queue waits, plans in flight, worker restarts,
    plan sizes, cache hits, worker memory and the process metrics (docs/operations.md)."""
    service = getattr(request.app.state, "plans", None)
    workers = None if service is None else WorkerMemory(lambda: service.pool.pids)
    return Response(exposition(workers), media_type=CONTENT_TYPE)
