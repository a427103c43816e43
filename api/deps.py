"""Dependencies of the routes, as ``Annotated`` aliases."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from api.pool import SolverPool
from api.settings import Settings

__all__ = ["PoolDep", "SettingsDep", "get_pool", "get_settings"]


def get_settings(request: Request) -> Settings:
    """The settings the running app was built with."""
    settings: Settings = request.app.state.settings
    return settings


def get_pool(request: Request) -> SolverPool:
    """The solver processes of the running app (created by its lifespan)."""
    pool: SolverPool | None = getattr(request.app.state, "pool", None)
    if pool is None:
        raise RuntimeError("the app's solver pool is not running: serve the app with its lifespan")
    return pool


SettingsDep = Annotated[Settings, Depends(get_settings)]
PoolDep = Annotated[SolverPool, Depends(get_pool)]
