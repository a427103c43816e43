"""The routers of the service, one module per resource group."""

from fastapi import APIRouter

from api.routes import health, linkage, model, plan, playground, sim, stream, workspace

__all__ = ["api_router"]

api_router = APIRouter()
api_router.include_router(health.router)
api_router.include_router(model.router)
api_router.include_router(linkage.router)
api_router.include_router(plan.router)
api_router.include_router(stream.router)
api_router.include_router(workspace.router)
api_router.include_router(playground.router)
api_router.include_router(sim.router)
