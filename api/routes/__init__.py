"""The routers of the service, one module per resource group; every route refuses (406) an
Accept header it cannot serve (api.accept)."""

from fastapi import APIRouter, Depends

from api.accept import acceptable
from api.routes import (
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
