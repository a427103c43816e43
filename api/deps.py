"""Dependencies of the routes, as ``Annotated`` aliases.

Each is ``async``: FastAPI runs a plain function dependency in a worker thread, two thread hops
per plan for what is an attribute lookup. Each takes the ``HTTPConnection``, so that a WebSocket
route (api.routes.stream) has them too.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends
from starlette.requests import HTTPConnection

from api.plan.service import PlanService
from api.rate_limit import TokenBuckets
from api.settings import Settings

__all__ = [
    "PlanServiceDep",
    "RateLimitDep",
    "SettingsDep",
    "get_plan_service",
    "get_rate_limit",
    "get_settings",
]


async def get_settings(connection: HTTPConnection) -> Settings:
    """The settings the running app was built with."""
    settings: Settings = connection.app.state.settings
    return settings


async def get_plan_service(connection: HTTPConnection) -> PlanService:
    """What answers the plans of the running app (created by its lifespan)."""
    service: PlanService | None = getattr(connection.app.state, "plans", None)
    if service is None:
        raise RuntimeError("the app's solver pool is not running: serve the app with its lifespan")
    return service


async def get_rate_limit(connection: HTTPConnection) -> TokenBuckets | None:
    """The app's token buckets of the rate limit (api.rate_limit), None without a limit."""
    buckets: TokenBuckets | None = connection.app.state.rate_limit
    return buckets


SettingsDep = Annotated[Settings, Depends(get_settings)]
PlanServiceDep = Annotated[PlanService, Depends(get_plan_service)]
RateLimitDep = Annotated[TokenBuckets | None, Depends(get_rate_limit)]
