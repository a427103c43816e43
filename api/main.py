"""The service: ``app`` for ``uvicorn api.main:app``, built by ``create_app``.

Settings come from ``SPM_*`` environment variables (api.settings); tests build their own app
with ``create_app(Settings(...))``.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI

from api.body_limit import BodySizeLimit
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
    app = FastAPI(title="spm-planner", version="0.1.0", description=DESCRIPTION)
    app.state.settings = settings
    app.include_router(api_router)
    add_problem_handlers(app)
    app.add_middleware(BodySizeLimit, max_body_bytes=settings.max_body_bytes)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = FastAPI.openapi(app)
            schema.setdefault("components", {}).setdefault("schemas", {}).update(problem_schemas())
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app


app = create_app()
