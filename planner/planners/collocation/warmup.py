"""``warm_up``: the common collocation NLPs built before the first request that needs them.

An NLP serves every problem of its structure (``structure``), whatever its waypoints, limits,
duration, mechanism or start; building one costs 0.1-0.3 s with an exact Hessian (effort, peak
torque: its derivatives through the points, ``derivatives``) and for minimum time with its
points compiled (0.8-2 s where its Jacobian comes from the expanded graph), once per process.
``warm_up`` first compiles the default model's point functions (``native``: some 30 s of
compiler time, 17 s on 2 cores, once per machine; then loaded from its cache in a second), then
builds ``WARM_UP_STRUCTURES``, those of a service solver process's start
(``api.plan.worker.warm_up``): the default model (rigid_body, gravity, working mode (+1, +1))
from rest, four waypoints (three segments), minimum time with and without acceleration and jerk
limits, and effort and peak torque under them (2.1 s and 224 MB in process with the points
compiled, 4.2 s and 345 MB without). Each is built by planning one small problem of it, so the
first request of each finds its solvers built and their first call made.
"""

from __future__ import annotations

import numpy as np

from planner.problem import PlanInput, PlanProblem
from planner.trajectory import Limits

__all__ = ["WARM_UP_LIMITS", "WARM_UP_STRUCTURES", "compile_points", "warm_up"]

# (waypoints, objective, limit kinds beyond torque and velocity): the structures built
WARM_UP_STRUCTURES: tuple[tuple[int, str, tuple[str, ...]], ...] = (
    (4, "time", ()),
    (4, "time", ("acceleration", "jerk")),
    (4, "effort", ("acceleration", "jerk")),
    (4, "peak_torque", ("acceleration", "jerk")),
)
# [N m], [rad/s], [rad/s^2], [rad/s^3]: the limits of the problems planned to build them
WARM_UP_LIMITS = Limits((2.5, 2.5), (2.0, 2.0), (35.0, 35.0), (700.0, 700.0))
WARM_UP_RADIUS = np.radians(8.0)  # [rad] the warm-up waypoints lie on a circle this wide
WARM_UP_TIME_LIMIT = 120.0  # [s] a budget no start-up load exhausts


def compile_points() -> None:
    """Compile the default model's point functions into the cache (``native``), waiting for
    the compiler: what an image's build runs once (``python -m planner.planners.collocation``),
    so that its containers load them: with and without jerk limits (``points.PointModel``).
    Nothing to do where compiling is off (``SPM_NATIVE=0``, or no compiler)."""
    from planner.planners.collocation.derivatives import point_derivatives
    from planner.planners.collocation.native import finish_builds
    from planner.planners.collocation.points import PointModel

    defaults = PlanInput(np.zeros((2, 2)), Limits(WARM_UP_LIMITS.torque, WARM_UP_LIMITS.velocity))
    for jerk in (True, False):  # every build started, two compiling at a time, then waited for
        point_derivatives(PointModel(defaults.model, defaults.mode, defaults.gravity, jerk), True)
    finish_builds()


def warm_up(structures: tuple[tuple[int, str, tuple[str, ...]], ...] = WARM_UP_STRUCTURES) -> None:
    """Compile the default model's point functions (``compile_points``, once per machine:
    ``native``) and build the NLPs of ``structures`` (WARM_UP_STRUCTURES) by planning
    one problem of each."""
    from planner.planners.collocation.native import build_in_background
    from planner.planners.collocation.plan import plan_collocation

    build_in_background()  # a long-lived process: the other point models compile as they come
    compile_points()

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
