"""The playground: ``GET /``, a single page that plans in the browser (and re-plans live over
``/v1/stream``; ``/?live=demo`` runs a scripted drag), its assets under ``/static/``, and the
paper's two paths as ready-made plan requests under ``/playground/examples/``.

Every asset is a file of the package (``api/static``): the page loads nothing from another host,
so it works on a machine without internet access. None of these routes is in the OpenAPI schema.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import numpy as np
from fastapi import APIRouter, HTTPException
from fastapi.responses import HTMLResponse, Response

from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS

__all__ = ["ASSETS", "EXAMPLES", "router"]

router = APIRouter(include_in_schema=False)

# The files of api/static that are served, and their media types.
ASSETS = {
    "playground.js": "text/javascript; charset=utf-8",
    "plots.js": "text/javascript; charset=utf-8",
    "motion.js": "text/javascript; charset=utf-8",
    "mechanism.js": "text/javascript; charset=utf-8",
    "animation.js": "text/javascript; charset=utf-8",
    "live.js": "text/javascript; charset=utf-8",
    "token.js": "text/javascript; charset=utf-8",
    "playground.css": "text/css; charset=utf-8",
}
PAGE = "index.html"
PAPER_VELOCITY_LIMIT = float(np.degrees(2.0))  # [deg/s] 2 rad/s, the paper's motor class
PAPER_TORQUE_LIMIT = 2.5  # [N m]


def _example(waypoints: np.ndarray) -> dict[str, Any]:
    """A plan request (the body of POST /v1/plan, in deg) through ``waypoints`` (K, 2) [rad]."""
    return {
        "waypoints": np.degrees(waypoints).tolist(),
        "angle_unit": "deg",
        "method": "toppra",
        "objective": "time",
        "model": "rigid_body",
        "path": "spline",
        "limits": {
            "torque": [PAPER_TORQUE_LIMIT, PAPER_TORQUE_LIMIT],
            "velocity": [PAPER_VELOCITY_LIMIT, PAPER_VELOCITY_LIMIT],
        },
        "sample_period": 0.01,
    }


EXAMPLES = {"eq29": _example(EQ29_WAYPOINTS), "eq30": _example(EQ30_WAYPOINTS)}


def _read(name: str) -> bytes:
    return resources.files("api").joinpath("static", name).read_bytes()


@router.get("/", response_class=HTMLResponse)
def page() -> HTMLResponse:
    """The playground page."""
    return HTMLResponse(_read(PAGE))


@router.get("/static/{name}")
def asset(name: str) -> Response:
    """One of the page's assets (ASSETS); anything else is a 404."""
    if name not in ASSETS:
        raise HTTPException(404, f"/static/{name} is not an asset of the playground")
    return Response(_read(name), media_type=ASSETS[name])


@router.get("/playground/examples/{name}")
def example(name: str) -> dict[str, Any]:
    """The plan request of one of the paper's paths: eq29 (the segment) or eq30 (the circle)."""
    if name not in EXAMPLES:
        raise HTTPException(404, f"no example {name!r}: choose one of {', '.join(EXAMPLES)}")
    return EXAMPLES[name]
