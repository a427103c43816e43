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
from planner.warm_start import WarmStart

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
    # the solver's optimum, for a session's next plan to start from (planner.warm_start)
    warm_start: WarmStart | None = None

    @property
    def fallback(self) -> str | None:
        """What was returned instead of the method's own optimum (``stats["fallback"]``:
        toppra, toppra_slowed, ruckig, ruckig_slowed, uniform_slowdown), or None."""
        value = self.stats.get("fallback")
        return None if value is None else str(value)


@dataclass(frozen=True)
class Rendered:
    """A response body, its media type, and what a fallback returned instead of the method's
    own plan (``PlanResult.fallback``), for the response's header."""

    body: bytes
    media_type: str
    fallback: str | None = None
