"""The fuzz's payload ranges (``--payloads``): drawn, and audited on points of
the box."""

from __future__ import annotations

import itertools
from dataclasses import replace
from typing import Any

import numpy as np

from planner.model.dynamics import actuator_torque
from planner.model.mechanism import Mechanism
from planner.problem import PlanInput

__all__ = ["PAYLOAD_LOW", "PAYLOAD_POINTS", "box_points", "payload_problems", "with_payload"]

PAYLOAD_POINTS = 3  # per parameter: the box is audited on PAYLOAD_POINTS^3 (27) points
PAYLOAD_LOW = {"mass": 0.6, "radius": 0.8, "cog_height": 0.0}  # a range's low end, at least


def with_payload(request: dict[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """``request`` with its mass, radius and cog height as ranges up to Table 1's values."""
    table = Mechanism()
    ranges = {
        name: [float(getattr(table, name) * rng.uniform(low, 1.0)), float(getattr(table, name))]
        for name, low in PAYLOAD_LOW.items()
    }
    return {**request, "mechanism": {**request.get("mechanism", {}), **ranges}}


def box_points(request: PlanInput) -> list[Mechanism]:
    """The request's mechanism at PAYLOAD_POINTS^3 points of its payload box, or alone."""
    box = request.payload
    if box is None or box.is_empty:
        return [request.mech]
    axes = [np.linspace(*box.interval(n, request.mech), PAYLOAD_POINTS) for n in PAYLOAD_LOW]
    return [
        replace(request.mech, mass=float(m), radius=float(r), cog_height=float(h))
        for m, r, h in itertools.product(*axes)
    ]


def payload_problems(request: PlanInput, s: Any, tol: float) -> list[str]:
    """The torque limits on PAYLOAD_POINTS^3 points of the request's payload box."""
    if request.payload is None or request.payload.is_empty:
        return []
    limit = np.asarray(request.limits.torque)
    drive = request.drive.torque(s.theta_dot, s.theta_ddot)
    worst = 0.0
    for mech in box_points(request):
        tau = actuator_torque(
            s.phi, s.phi_dot, s.phi_ddot, request.model, mech, request.mode, request.gravity
        )
        worst = max(worst, float((np.abs(tau + drive) / limit).max()))
    return [] if worst <= tol else [f"torque reaches {worst:.9g} x its limit in the box"]
