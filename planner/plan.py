"""The library's entry point: plan a trajectory through platform-orientation waypoints.

Problem (waypoints, limits, model, mechanism), method (``toppra``, ``socp``) and objective are
separate arguments; every method returns the same ``Trajectory``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from planner.dynamics import dynamics_model
from planner.errors import InvalidInput
from planner.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.path import make_path
from planner.planners.ruckig import plan_ruckig
from planner.planners.socp import OBJECTIVES as SOCP_OBJECTIVES
from planner.planners.socp import plan_socp
from planner.planners.toppra import plan_toppra
from planner.problem import PlanProblem
from planner.trajectory import Limits, Trajectory

__all__ = ["DEFAULT_TIME_LIMIT", "METHODS", "OBJECTIVES", "plan"]

DEFAULT_TIME_LIMIT = 30.0  # [s] wall-clock budget of one plan

METHODS: dict[str, Callable[[PlanProblem], Trajectory]] = {
    "toppra": plan_toppra,
    "socp": plan_socp,
    "ruckig": plan_ruckig,
}
OBJECTIVES: dict[str, tuple[str, ...]] = {
    "toppra": ("time",),
    "socp": SOCP_OBJECTIVES,
    "ruckig": ("time",),
}


def _positive(value: float | None, name: str, allow_zero: bool = False) -> None:
    if value is None:
        return
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInput(f"{name} must be finite and {bound}, got {value!r}", field=name)


def plan(
    waypoints: object,
    limits: Limits,
    method: str = "toppra",
    objective: str = "time",
    model: str = "rigid_body",
    mech: Mechanism = TABLE1,
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    path: str = "spline",
    duration: float | None = None,
    effort_weight: float = 0.0,
    start_speed: float = 0.0,
    end_speed: float = 0.0,
    gravity: bool = True,
    time_limit: float = DEFAULT_TIME_LIMIT,
) -> Trajectory:
    """Plan through ``waypoints`` (K, 2) [rad] under ``limits`` with ``method``.

    ``duration`` [s] for ``peak_torque``; ``effort_weight`` [1/(N^2 m^2)] for ``time_effort``;
    ``start_speed``/``end_speed`` [rad/s] of the platform along the path at its two ends.
    Raises InvalidInput, Unreachable, Infeasible or SolverFailed (planner.errors).
    """
    if method not in METHODS:
        raise InvalidInput(
            f"unknown method {method!r}: choose one of {', '.join(METHODS)}", field="method"
        )
    if objective not in OBJECTIVES[method]:
        raise InvalidInput(
            f"method {method!r} does not support objective {objective!r}: "
            f"choose one of {', '.join(OBJECTIVES[method])}",
            field="objective",
        )
    dynamics_model(model, mech)  # rejects an unknown model name before any work
    _positive(duration, "duration")
    _positive(effort_weight, "effort_weight", allow_zero=True)
    _positive(start_speed, "start_speed", allow_zero=True)
    _positive(end_speed, "end_speed", allow_zero=True)
    _positive(time_limit, "time_limit")
    problem = PlanProblem(
        path=make_path(waypoints, path, mech, mode),
        limits=limits,
        model=model,
        mech=mech,
        mode=mode,
        gravity=gravity,
        objective=objective,
        duration=duration,
        effort_weight=effort_weight,
        start_speed=start_speed,
        end_speed=end_speed,
        time_limit=time_limit,
    )
    return METHODS[method](problem)
