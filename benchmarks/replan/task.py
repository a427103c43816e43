"""What the closed loop of ``benchmarks.replan`` is asked to do: the moving target, the limits,
the methods (one table) and the plan request a tick sends.

- The target is a seeded random walk of the platform orientation (phi_y, phi_x): every tick
  each coordinate moves by a normal step of WALK_STEP, reflected into the box of +-WALK_BOUND
  (``target_walk``). Every method sees the same walk.
- A tick's request (``plan_request``) is the body of ``POST /v1/plan`` in rad: ``start`` the
  actuators' measured state, ``waypoints`` the points still to reach (``waypoints_ahead``), the
  method's limits and options from METHODS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "HOME",
    "LEAD_TIME",
    "LIMITS",
    "METHODS",
    "PLAN_SAMPLE_PERIOD",
    "QUICK_METHODS",
    "REST_RATE",
    "TICK",
    "WALK_BOUND",
    "WALK_STEP",
    "MethodSetup",
    "at_rest",
    "method_limits",
    "plan_request",
    "target_walk",
    "waypoints_ahead",
]

FloatArray = NDArray[np.float64]

TICK = 0.05  # [s] control tick: the target moves and a re-plan is sent
WALK_STEP = math.radians(1.0)  # [rad] standard deviation of the target's step per tick and axis
# [rad] the target stays in |phi_y|, |phi_x| <= this: the workspace ends near (-18, -18) deg,
# and the robot overshoots a target by up to ~7 deg (docs/replan.md)
WALK_BOUND = math.radians(8.0)
HOME = (0.0, 0.0)  # [rad] where the robot starts, at rest, and the walk begins
# Per actuator: torque [N m], velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3] (the jerk
# only for the methods that keep it); those of benchmarks.simulate's plans.
LIMITS: dict[str, list[float]] = {
    "torque": [5.0, 5.0],
    "velocity": [2.0, 2.0],
    "acceleration": [20.0, 20.0],
    "jerk": [400.0, 400.0],
}
# [s] period of the plan's samples: the controller interpolates them at its 1 ms servo step
# (quintic, from position, velocity and acceleration); 1 ms samples cost ~4 ms more per answer
PLAN_SAMPLE_PERIOD = 0.01
# [rad/s] measured rates all below this are sent as 0, the robot at rest: within the splices'
# own tolerance (1e-6 rad/s), and the path methods build a path of absurd curvature from a start
# at MuJoCo's 1e-14 rad/s of noise at rest (docs/replan.md, "What does not meet its target")
REST_RATE = 1e-6
# [s] how far the platform's velocity reaches when placing the intermediate waypoints: they
# lie on the quadratic Bezier curve from the pose, bending along its velocity, to the target
LEAD_TIME = 0.1


@dataclass(frozen=True)
class MethodSetup:
    """How one method is asked to re-plan, and for how long the loop runs it."""

    waypoints: int  # [-] points ahead: the target, preceded by waypoints - 1 intermediate ones
    jerk: bool  # whether the request carries the jerk limit
    seconds: float  # [s] simulated time of the full run
    quick_seconds: float  # [s] of --quick
    time_limit: float  # [s] the plan's own budget (request member time_limit)
    tolerance: float | None = None  # [-] the path methods' duration tolerance (request member)
    objective: str = "time"


# The methods, in the order they run. toppra and socp follow a path through three points ahead
# with a duration tolerance of 1 % (a plan lives 50 ms, the next one replaces it); ruckig and
# collocation go straight to the target under the jerk limit.
METHODS: dict[str, MethodSetup] = {
    "toppra": MethodSetup(3, False, 600.0, 3.0, 1.0, tolerance=0.01),
    "ruckig": MethodSetup(1, True, 600.0, 3.0, 1.0),
    "collocation": MethodSetup(1, True, 60.0, 3.0, 5.0),
    "socp": MethodSetup(3, False, 60.0, 0.0, 1.0, tolerance=0.01),
}
QUICK_METHODS = ("toppra", "ruckig", "collocation")  # --quick leaves socp (optional) out


def method_limits(method: str) -> dict[str, list[float]]:
    """The limits ``method`` is given (the jerk limit only where METHODS says so)."""
    return {k: v for k, v in LIMITS.items() if k != "jerk" or METHODS[method].jerk}


def target_walk(seed: int, ticks: int) -> FloatArray:
    """The target [rad] at each of ``ticks`` ticks (ticks, 2): from HOME, one reflected normal
    step of WALK_STEP per tick and axis (the first tick's target has already moved)."""
    steps = np.random.default_rng(seed).normal(0.0, WALK_STEP, size=(ticks, 2))
    out = np.empty((ticks, 2))
    point = np.array(HOME, dtype=float)
    for k in range(ticks):  # the reflection depends on the previous point: sequential
        point = point + steps[k]
        point = np.where(point > WALK_BOUND, 2 * WALK_BOUND - point, point)
        point = np.where(point < -WALK_BOUND, -2 * WALK_BOUND - point, point)
        out[k] = point
    return out


def waypoints_ahead(
    phi: FloatArray, phi_dot: FloatArray, target: FloatArray, count: int
) -> FloatArray:
    """``count`` points [rad] (count, 2) from the pose ``phi`` (2,) moving at ``phi_dot`` (2,)
    [rad/s] to ``target`` (2,): the target last, before it points at s = k / count of the
    quadratic Bezier curve phi -> control -> target, control = phi + LEAD_TIME phi_dot kept in
    the walk's box (at rest the curve is the straight segment)."""
    control = np.clip(phi + LEAD_TIME * phi_dot, -WALK_BOUND, WALK_BOUND)
    s = (np.arange(1, count + 1) / count)[:, None]
    return (1 - s) ** 2 * phi + 2 * (1 - s) * s * control + s**2 * target


def at_rest(velocity: FloatArray) -> FloatArray:
    """``velocity`` (2,) [rad/s], or zeros where both rates are below REST_RATE."""
    return np.zeros(2) if np.abs(velocity).max() < REST_RATE else velocity


def plan_request(
    method: str,
    position: FloatArray,
    velocity: FloatArray,
    acceleration: FloatArray,
    waypoints: FloatArray,
) -> dict[str, Any]:
    """The request of a tick (rad): the measured actuator state [rad, rad/s, rad/s^2] (2,) each
    (rates all below REST_RATE as 0), and the waypoints ahead [rad] (K, 2)."""
    setup = METHODS[method]
    body: dict[str, Any] = {
        "method": method,
        "objective": setup.objective,
        "angle_unit": "rad",
        "start": {
            "position": position.tolist(),
            "velocity": at_rest(velocity).tolist(),
            "acceleration": acceleration.tolist(),
        },
        "waypoints": waypoints.tolist(),
        "limits": method_limits(method),
        "sample_period": PLAN_SAMPLE_PERIOD,
        "time_limit": setup.time_limit,
    }
    if setup.tolerance is not None:
        body["tolerance"] = setup.tolerance
    return body
