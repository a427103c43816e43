"""The service: ``app`` for ``uvicorn api.main:app``, built by ``create_app``.

Settings come from ``SPM_*`` environment variables (api.settings); tests build their own app
with ``create_app(Settings(...))``. The app's lifespan owns the solver processes of
``POST /v1/plan`` (api.pool): created at startup (each process starts on its first plan),
killed at shutdown.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI

from api.body_limit import BodySizeLimit
from api.pool import SolverPool
from api.problems import add_problem_handlers
from api.routes import api_router
from api.schemas import problem_schemas
from api.settings import Settings

__all__ = ["app", "create_app"]

DESCRIPTION = (
    "Kinematics and dynamics of the paper's 2-DOF spherical parallel manipulator. "
    "phi = (phi_y, phi_x) with R = Ry(phi_y) Rx(phi_x); theta = (theta1, theta2). "
    'SI units (rad); every angle, rate and acceleration in deg with "angle_unit": "deg". '
    "Errors are RFC 9457 application/problem+json."
)


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new app with ``settings`` (default: from the environment)."""
    settings = Settings.from_env() if settings is None else settings

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.pool = SolverPool(settings.workers, settings.queue_timeout)
        try:
            yield
        finally:
            app.state.pool.close()
            app.state.pool = None

    app = FastAPI(title="spm-planner", version="0.1.0", description=DESCRIPTION, lifespan=lifespan)
    app.state.settings = settings
    app.include_router(api_router)
    add_problem_handlers(app)
    app.add_middleware(BodySizeLimit, max_body_bytes=settings.max_body_bytes)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = FastAPI.openapi(app)
            schemas = schema.setdefault("components", {}).setdefault("schemas", {})
            schemas.update(problem_schemas())
            _state_time_limit(schemas["PlanRequest"], settings)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app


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
