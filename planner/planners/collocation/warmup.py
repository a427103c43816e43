"""``warm_up``: the common collocation NLPs built before the first request that needs them.

An NLP serves every problem of its structure (``structure``), whatever its waypoints, limits,
duration, mechanism or start; building one costs 0.2-10 s (most for jerk limits with an exact
Hessian), once per process. ``WARM_UP_STRUCTURES`` lists the structures built at a service
solver process's start (``api.plan.worker.warm_up``): the default model (rigid_body, gravity,
working mode (+1, +1)) from rest, four waypoints (three segments), minimum time with and without
acceleration and jerk limits (~260 MB, 4-6 s); ``WARM_UP_LATER`` says which common ones are left
out, and why. Each is built by planning one small problem of it, so the first request of each
finds its solvers built and their first call made.
"""

from __future__ import annotations

import numpy as np

from planner.problem import PlanInput, PlanProblem
from planner.trajectory import Limits

__all__ = ["WARM_UP_LATER", "WARM_UP_LIMITS", "WARM_UP_STRUCTURES", "warm_up"]

# (waypoints, objective, limit kinds beyond torque and velocity): the structures built
WARM_UP_STRUCTURES: tuple[tuple[int, str, tuple[str, ...]], ...] = (
    (4, "time", ()),
    (4, "time", ("acceleration", "jerk")),
)
# ... and not: effort and peak torque under acceleration and jerk limits (an exact Hessian of
# the jerk: ~420 MB each; with them a solver process is at 1.25 GB, past the service's default
# SPM_WORKER_MAX_RSS_MB of 1024, and would be replaced after every plan). Either builds in
# 5-9 s on the first request that needs it.
WARM_UP_LATER: tuple[tuple[int, str, tuple[str, ...]], ...] = (
    (4, "effort", ("acceleration", "jerk")),
    (4, "peak_torque", ("acceleration", "jerk")),
)
# [N m], [rad/s], [rad/s^2], [rad/s^3]: the limits of the problems planned to build them
WARM_UP_LIMITS = Limits((2.5, 2.5), (2.0, 2.0), (35.0, 35.0), (700.0, 700.0))
WARM_UP_RADIUS = np.radians(8.0)  # [rad] the warm-up waypoints lie on a circle this wide
WARM_UP_TIME_LIMIT = 120.0  # [s] a budget no start-up load exhausts


def warm_up(structures: tuple[tuple[int, str, tuple[str, ...]], ...] = WARM_UP_STRUCTURES) -> None:
    """Build the NLPs of ``structures`` (WARM_UP_STRUCTURES) by planning one problem of each."""
    from planner.planners.collocation.plan import plan_collocation

    for count, objective, kinds in structures:
        angles = np.linspace(0.0, 1.5 * np.pi, count)
        waypoints = WARM_UP_RADIUS * np.column_stack([np.cos(angles), np.sin(angles)])
        limits = Limits(
            WARM_UP_LIMITS.torque,
            WARM_UP_LIMITS.velocity,
            WARM_UP_LIMITS.acceleration if "acceleration" in kinds else None,
            WARM_UP_LIMITS.jerk if "jerk" in kinds else None,
        )
        duration = None if objective == "time" else 2.0  # [s]
        request = PlanInput(
            waypoints,
            limits,
            method="collocation",
            objective=objective,
            duration=duration,
            time_limit=WARM_UP_TIME_LIMIT,
        )
        plan_collocation(PlanProblem.of(request))
