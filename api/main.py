"""The service: ``app`` for ``uvicorn api.main:app``, built by ``create_app``.

Settings come from ``SPM_*`` environment variables (api.settings); tests build their own app
with ``create_app(Settings(...))``. The app's lifespan owns what answers the plans
(api.plan.service.PlanService): the solver processes (api.plan.pool), spawned and warmed up in the
background at start-up while ``/healthz`` already answers and ``/readyz`` says "starting"; the
result cache (api.plan.cache); the graceful stop on SIGTERM (api.drain). At shutdown the solver
processes are stopped.

Around the routes, outermost first: the request id (api.request_id), the client's address
(api.client), the security headers and CORS (api.browser), the rate limit (api.rate_limit), the
bearer token (api.access), the body size limit (api.body_limit), the JSON media type
(api.media_type); the rate limit, the token and CORS only where a setting asks for them.
``/docs`` and ``/redoc`` serve Swagger UI and ReDoc from the package ``fastapi-offline``
(nothing from another host).
"""

from __future__ import annotations

import asyncio
import gc
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from functools import partial
from typing import Any

from fastapi import FastAPI
from fastapi_offline import FastAPIOffline

from api.access import BearerToken
from api.body_limit import BodySizeLimit
from api.browser import SecurityHeaders, add_cors
from api.client import ClientAddress, is_api
from api.drain import Drain
from api.logs import LogFormat, configure_logging
from api.media_type import RequireJson
from api.metrics import PLAN_QUEUE, WORKER_RESTARTS
from api.plan.cache import PlanCache
from api.plan.clients import ClientPlans
from api.plan.pool import SolverPool
from api.plan.service import PlanService
from api.plan.worker import start_process
from api.problems import PROBLEM_MEDIA_TYPE, add_problem_handlers, internal_error_handler
from api.rate_limit import RateLimit, TokenBuckets
from api.request_id import RequestId
from api.routes import api_router
from api.schemas_problem import problem_schemas
from api.settings import Settings

__all__ = ["app", "create_app"]

log = logging.getLogger(__name__)

DESCRIPTION = (
    "Kinematics and dynamics of the paper's 2-DOF spherical parallel manipulator. "
    "phi = (phi_y, phi_x) with R = Ry(phi_y) Rx(phi_x); theta = (theta1, theta2). "
    'SI units (rad); every angle, rate and acceleration in deg with "angle_unit": "deg". '
    "Errors are RFC 9457 application/problem+json."
)
# Swagger UI must not call its online validator (validator.swagger.io): nothing leaves the host.
SWAGGER_UI_PARAMETERS = {"validatorUrl": None}


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new app with ``settings`` (default: from the environment)."""
    settings = Settings.from_env() if settings is None else settings

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        log_format: LogFormat = "json" if settings.log_format == "json" else "text"
        configure_logging(log_format)
        pool = SolverPool(
            settings.workers,
            settings.queue_timeout,
            warm_up=(
                partial(start_process, collocation=settings.warm_up_collocation)
                if settings.warm_up
                else None
            ),
            on_restart=lambda cause: WORKER_RESTARTS.labels(cause).inc(),
            on_queue=PLAN_QUEUE.observe,
            reserved=settings.reserved_workers,
            max_rss=settings.worker_max_rss,
        )
        drain = Drain(settings.grace_period, on_grace_over=pool.close)
        cache, clients = PlanCache(settings.cache_bytes), ClientPlans(settings.client_max_inflight)
        app.state.plans = PlanService(settings, pool, cache, drain, clients)
        drain.install()
        # Without warm-up (tests) each process starts on its first plan, as it is needed.
        starting = asyncio.ensure_future(_start(pool) if settings.warm_up else asyncio.sleep(0))
        try:
            yield
        finally:
            drain.uninstall()
            starting.cancel()
            pool.close()
            app.state.plans = None

    app = FastAPIOffline(
        title="spm-planner",
        version="0.1.0",
        description=DESCRIPTION,
        lifespan=lifespan,
        swagger_ui_parameters=SWAGGER_UI_PARAMETERS,
    )
    app.state.settings = settings
    app.state.plans = None
    # one bucket per client, shared by the middleware and the stream's frames (api.rate_limit)
    app.state.rate_limit = (
        TokenBuckets(settings.rate_limit, settings.burst) if settings.rate_limit > 0 else None
    )
    app.include_router(api_router)
    add_problem_handlers(app)
    _add_middleware(app, settings)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = FastAPI.openapi(app)
            schemas = schema.setdefault("components", {}).setdefault("schemas", {})
            schemas.update(problem_schemas())
            _state_time_limit(schemas["PlanRequest"], settings)
            if settings.api_token is not None or settings.api_token_file is not None:
                _state_bearer(schema)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app


def _add_middleware(app: FastAPI, settings: Settings) -> None:
    """Around the routes, innermost first: Starlette runs the one added last outermost."""
    app.add_middleware(RequireJson)
    app.add_middleware(BodySizeLimit, max_body_bytes=settings.max_body_bytes)
    token = settings.token()  # read once; a token file that cannot be read stops the start
    if token is not None:
        app.add_middleware(BearerToken, token=token, metrics_public=settings.metrics_public)
    buckets = app.state.rate_limit
    if buckets is not None:  # outside the token: a wrong token costs a request too
        app.add_middleware(RateLimit, buckets=buckets, trusted_proxies=settings.trusted_proxies)
    add_cors(app, settings.cors_origin_list)  # outside both: preflights carry no token
    app.add_middleware(SecurityHeaders)
    app.add_middleware(ClientAddress, trusted_proxies=settings.trusted_proxies)
    # Added last: outermost, so every answer carries the id, a 500 included.
    app.add_middleware(RequestId, on_error=internal_error_handler)


async def _start(pool: SolverPool) -> None:
    """Spawn and warm up the solver processes; log how long it took, or why it failed. Then
    the server's own heap is frozen, as each solver process's is (api.plan.worker): the objects
    its imports and start made (the app, the model, numpy's and pydantic's) are left out of
    every later collection. Measured in a 60 s toppra loop of benchmarks.replan (2026-12-21):
    a full collection of the server process took 66 ms and freed nothing, the event loop held
    up as long and the frames in flight late by as much."""
    loop = asyncio.get_running_loop()
    started = loop.time()
    try:
        await pool.start()
    except Exception:
        log.exception("the solver processes did not start; /readyz stays 503")
        return
    log.info("%d solver processes ready in %.2f s", pool.size, loop.time() - started)
    gc.collect()  # what the start left as garbage is not kept for good
    gc.freeze()


def _state_bearer(schema: dict[str, Any]) -> None:
    """The bearer token (api.access) in the schema: its scheme, required by every /v1 operation,
    each of which may then answer 401."""
    components = schema.setdefault("components", {})
    components.setdefault("securitySchemes", {})["bearer"] = {"type": "http", "scheme": "bearer"}
    unauthorized = {
        "description": "No bearer token, or not the service's (WWW-Authenticate: Bearer)",
        "content": {PROBLEM_MEDIA_TYPE: {"schema": {"$ref": "#/components/schemas/Problem"}}},
    }
    for path, operations in schema.get("paths", {}).items():
        if is_api(path):
            for operation in operations.values():
                operation["security"] = [{"bearer": []}]
                operation.setdefault("responses", {})["401"] = unauthorized


def _state_time_limit(plan_request: dict[str, Any], settings: Settings) -> None:
    """Write this app's largest time_limit (a setting) into the PlanRequest schema."""
    prop = plan_request["properties"]["time_limit"]
    for branch in prop["anyOf"]:
        if branch.get("type") == "number":
            branch["maximum"] = settings.max_time_limit
    prop["description"] += (
        f"; here the default is {settings.default_time_limit:g} s and the largest "
        f"{settings.max_time_limit:g} s"
    )


app = create_app()
