"""The library's entry point: plan a trajectory through platform-orientation waypoints.

Problem (waypoints, limits, model, mechanism), method and objective are separate arguments;
every method returns the same ``Trajectory``:

- ``toppra``: time-optimal along the path (TOPP-RA);
- ``socp``: the same path problem as a convex program (Clarabel): time, time plus effort, or
  the smallest peak torque for a given duration; certifies ``toppra``;
- ``collocation``: CasADi direct collocation, the shape between waypoints free: minimum
  effort or peak torque for a duration, or minimum time;
- ``ruckig``: time-optimal jerk-limited motion in actuator space.

The methods' modules are imported when a method is first used (toppra's brings matplotlib).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable

from planner.errors import InvalidInput
from planner.model.dynamics import dynamics_model
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.path import make_path
from planner.problem import (
    DEFAULT_TIME_LIMIT,
    DEFAULT_TOLERANCE,
    OBJECTIVES,
    Deadline,
    PlanProblem,
    sampled_within_limits,
    validate_objective,
)
from planner.sampling import require_period
from planner.trajectory import Limits, Trajectory

__all__ = [
    "DEFAULT_TIME_LIMIT",
    "JERK_METHODS",
    "METHODS",
    "OBJECTIVES",
    "PATH_METHODS",
    "plan",
]


def _method(module: str, name: str) -> Callable[[PlanProblem], Trajectory]:
    """The planner ``name`` of ``planner.planners.<module>``, imported on its first call."""

    def run(problem: PlanProblem) -> Trajectory:
        planner: Callable[[PlanProblem], Trajectory] = getattr(
            importlib.import_module(f"planner.planners.{module}"), name
        )
        return planner(problem)

    run.__name__ = run.__qualname__ = name
    return run


METHODS: dict[str, Callable[[PlanProblem], Trajectory]] = {
    "toppra": _method("toppra", "plan_toppra"),
    "socp": _method("socp", "plan_socp"),
    "collocation": _method("collocation", "plan_collocation"),
    "ruckig": _method("ruckig", "plan_ruckig"),
}
JERK_METHODS = ("collocation", "ruckig")  # the methods whose trajectories keep jerk limits
# The methods whose motion, or whose initial guess (collocation), runs along the platform-space
# path: for them the path must stay in the workspace. ruckig moves in actuator space and checks
# the workspace along its own motion, by forward kinematics (planner.planners.ruckig).
PATH_METHODS = ("toppra", "socp", "collocation")
DURATION_OBJECTIVES = ("peak_torque", "effort")  # the objectives that take a duration


def _positive(value: float, name: str, allow_zero: bool = False) -> float:
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInput(f"{name} must be finite and {bound}, got {value!r}", field=name)
    return float(value)


TOLERANCE_RANGE = (1e-6, 0.1)  # the relative accuracies a plan may ask for


def _tolerance(value: float) -> float:
    low, high = TOLERANCE_RANGE
    if not (math.isfinite(value) and low <= value <= high):
        raise InvalidInput(
            f"tolerance must be between {low:g} and {high:g}, got {value!r}", field="tolerance"
        )
    return float(value)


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
    tolerance: float = DEFAULT_TOLERANCE,
    sample_period: float | None = None,
    max_samples: int | None = None,
) -> Trajectory:
    """Plan through ``waypoints`` (K, 2) [rad] under ``limits`` with ``method``.

    ``duration`` [s] for ``peak_torque`` and ``effort`` (and only those); ``effort_weight``
    [1/(N^2 m^2)] for ``time_effort``; ``start_speed``/``end_speed`` [rad/s] of the platform
    along the path at its two ends (path methods); ``tolerance`` the relative accuracy of a
    path method's duration against its grid limit (toppra, socp). ``sample_period`` [s]: also
    sample the trajectory every that long (``Trajectory.samples``), each sample within the limits
    (a limit a sample exceeds is tightened and the problem solved again:
    ``planner.problem.sampled_within_limits``), refusing more than ``max_samples`` of them.
    Raises InvalidInput, Unreachable, Infeasible or SolverFailed (planner.errors).
    """
    deadline = Deadline(time_limit)
    if method not in METHODS:
        raise InvalidInput(
            f"unknown method {method!r}: choose one of {', '.join(METHODS)}", field="method"
        )
    validate_objective(objective, method)
    if limits.jerk is not None and method not in JERK_METHODS:
        raise InvalidInput(
            f"method {method!r} cannot keep jerk limits (its path acceleration jumps between "
            f"gridpoints): use one of {', '.join(JERK_METHODS)}, or leave limits.jerk out",
            field="limits.jerk",
        )
    if duration is not None and objective not in DURATION_OBJECTIVES:
        raise InvalidInput(
            f"objective {objective!r} takes no duration (it is the result, or traded against "
            f"effort): duration goes with {', '.join(DURATION_OBJECTIVES)}",
            field="duration",
        )
    dynamics_model(model, mech)  # rejects an unknown model name before any work
    problem = PlanProblem(
        path=make_path(waypoints, path, mech, mode, check_workspace=method in PATH_METHODS),
        limits=limits,
        model=model,
        mech=mech,
        mode=mode,
        gravity=gravity,
        objective=objective,
        duration=None if duration is None else _positive(duration, "duration"),
        effort_weight=_positive(effort_weight, "effort_weight", allow_zero=True),
        start_speed=_positive(start_speed, "start_speed", allow_zero=True),
        end_speed=_positive(end_speed, "end_speed", allow_zero=True),
        time_limit=_positive(time_limit, "time_limit"),
        tolerance=_tolerance(tolerance),
    )
    if sample_period is not None:
        require_period(sample_period)  # before the solve, not after it
    trajectory = METHODS[method](problem)
    if sample_period is None:
        return trajectory
    return sampled_within_limits(
        problem, METHODS[method], trajectory, sample_period, deadline, max_samples
    )
