"""Liveness: ``GET /healthz``."""

from __future__ import annotations

from fastapi import APIRouter

from api.schemas import Health

__all__ = ["router"]

router = APIRouter(tags=["health"])


@router.get("/healthz")
def healthz() -> Health:
    """200 while the service can answer requests."""
    return Health(status="ok")
