"""What one plan gives the service: ``PlanResult`` (its numbers) and ``Rendered`` (a body).

Both are plain data shared by the worker (api.plan.worker), the renderers (api.plan.render,
api.plan.rosbag), the cache (api.plan.cache) and the service (api.plan.service); this module
imports none of them, so none of them imports another to name these types.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.trajectory import TrajectorySample, Verification

__all__ = ["PlanResult", "Rendered"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlanResult:
    """A plan's numbers, SI, in plain arrays: what crosses back from the worker, rendered."""

    method: str
    objective: str
    model: str
    duration: float  # [s]
    waypoint_times: FloatArray  # (K,) [s]
    sample_period: float  # [s]
    sample: TrajectorySample  # (N,) and (N, 2) arrays
    verification: Verification
    stats: dict[str, Any]  # JSON-safe
    effort: float  # [N^2 m^2 s]


@dataclass(frozen=True)
class Rendered:
    """A response body and its media type."""

    body: bytes
    media_type: str
