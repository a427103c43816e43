"""The planning problem every method's plan in ``benchmarks.simulate`` solves, with or without
a drive."""

from __future__ import annotations

import numpy as np

from planner.model.drive import NO_DRIVE, Drive
from planner.problem import JERK_METHODS, PlanInput
from planner.trajectory import Limits

__all__ = ["PLANS", "PLAN_LIMITS", "PLAN_WAYPOINTS_DEG", "plan_input"]

# Three waypoints [deg] and the limits the plans keep.
PLAN_WAYPOINTS_DEG = ((10.0, -10.0), (0.0, 5.0), (-10.0, 10.0))
PLAN_LIMITS = Limits(
    torque=(5.0, 5.0), velocity=(2.0, 2.0), acceleration=(20.0, 20.0), jerk=(400.0, 400.0)
)  # [N m], [rad/s], [rad/s^2], [rad/s^3]; the jerk limit for the methods that keep it
PLANS: dict[str, tuple[str, float | None]] = {  # method: (objective, duration [s])
    "toppra": ("time", None),
    "socp": ("time", None),
    "collocation": ("effort", 2.0),
    "ruckig": ("time", None),
}


def plan_input(method: str, drive: Drive = NO_DRIVE) -> PlanInput:
    """The plan of ``method`` through PLAN_WAYPOINTS_DEG under PLAN_LIMITS (the jerk limit only
    for the methods that keep it), with ``drive``."""
    objective, duration = PLANS[method]
    limits = PLAN_LIMITS
    if method not in JERK_METHODS:
        limits = Limits(PLAN_LIMITS.torque, PLAN_LIMITS.velocity, PLAN_LIMITS.acceleration)
    return PlanInput(
        np.radians(PLAN_WAYPOINTS_DEG), limits, method=method, objective=objective,
        duration=duration, drive=drive,
    )  # fmt: skip
