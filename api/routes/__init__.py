"""The routers of the service, one module per resource group; every route refuses (406) an
Accept header it cannot serve (api.accept)."""

from fastapi import APIRouter, Depends

import api.schemas.sizing  # noqa: F401  # every body's model, before build_deferred
from api.accept import acceptable
from api.schemas.base import build_deferred

build_deferred()  # before a route declares a body (api.schemas.base)

from api.routes import (  # noqa: E402
    health,
    linkage,
    model,
    plan,
    playground,
    sim,
    sizing,
    stream,
    workspace,
)

__all__ = ["api_router"]

api_router = APIRouter(dependencies=[Depends(acceptable)])
api_router.include_router(health.router)
api_router.include_router(model.router)
api_router.include_router(linkage.router)
api_router.include_router(plan.router)
api_router.include_router(sizing.router)
api_router.include_router(stream.router)
api_router.include_router(workspace.router)
api_router.include_router(playground.router)
api_router.include_router(sim.router)
