"""What ``python -m benchmarks.planners`` compares: the problems, the limit sets, the runs.

Every method plans the same problems under the same limits:

- Problems: the paper's two paths (eq. 29, the straight segment, as its 2 waypoints; eq. 30,
  the circle, as every EQ30_STRIDE-th of its 73 waypoints: 13, one every 30 deg, since the
  73-waypoint list makes the collocation NLP 144 intervals long), and ``--count`` seeded random
  waypoint lists (``random_problems``).
- Limit sets (``--limits``, names of LIMIT_SETS). Each method is given the limits it can hold:
  torque, velocity and acceleration for all; the jerk limit only to JERK_LIMITED_METHODS
  (``ruckig``, which needs it). ``toppra`` and ``socp`` cannot bound jerk (their acceleration
  jumps), and ``collocation`` is run without it so that its free path is compared with the fixed
  path under the same limits. Every trajectory is verified densely against the limits it was
  given.
- Runs per problem. Time-optimal: ``toppra``, ``socp``, ``collocation`` (free path between the
  waypoints), ``ruckig`` (jerk-limited, actuator space), and ``socp`` ``time_effort`` with
  EFFORT_WEIGHT. At equal duration ``T_eq = EQUAL_DURATION_FACTOR x`` the ``toppra`` time:
  ``collocation`` ``effort`` (minimum integral of |tau|^2 dt, free path), ``socp``
  ``peak_torque`` (minimax torque, fixed path) and the ``toppra`` motion slowed uniformly to
  ``T_eq`` (t -> t T_eq / T: the same path, every rate scaled by T / T_eq). The equal-duration
  runs are submitted when their problem's ``toppra`` run is done (benchmarks.planners.execute).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.model.kinematics import reachable
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.path import ActuatorPath, make_path
from planner.trajectory import Limits

__all__ = [
    "DEFAULT_COUNT",
    "DEFAULT_SEED",
    "DEFAULT_WORKERS",
    "EFFORT_WEIGHT",
    "EQ30_STRIDE",
    "EQUAL_DURATION_FACTOR",
    "JERK_LIMITED_METHODS",
    "LIMIT_SETS",
    "METHOD_ORDER",
    "PLAN_TIME_LIMIT",
    "RANDOM_BOX_DEG",
    "RANDOM_WAYPOINTS",
    "Problem",
    "paper_problems",
    "random_problems",
]

FloatArray = NDArray[np.float64]

LIMIT_SETS: dict[str, Limits] = {
    # torque [N m], velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3], per actuator
    "default": Limits((2.5, 2.5), (2.0, 2.0), (20.0, 20.0), (200.0, 200.0)),
    "strong": Limits((5.0, 5.0), (4.0, 4.0), (50.0, 50.0), (500.0, 500.0)),
    "gentle": Limits((2.0, 2.0), (1.0, 1.0), (10.0, 10.0), (100.0, 100.0)),
}
METHOD_ORDER = ("toppra", "socp", "collocation", "ruckig")
JERK_LIMITED_METHODS = (
    "ruckig",
)  # given the jerk limit (planner.problem.JERK_METHODS can keep one)
EQUAL_DURATION_FACTOR = 1.5  # T_eq = this x the toppra time, for the equal-duration runs
EFFORT_WEIGHT = 0.1  # [1/(N^2 m^2)] of socp time_effort: T + w integral |tau|^2 dt
EQ30_STRIDE = 6  # eq. 30's 73 waypoints (every 5 deg) taken every 30 deg: 13 waypoints
RANDOM_BOX_DEG = 12.0  # [deg] random waypoints lie in this square (static torque < 1.6 N m)
RANDOM_WAYPOINTS = 4  # waypoints per random problem (one collocation NLP serves them all)
MIN_CHORD_DEG = 4.0  # [deg] consecutive random waypoints at least this far apart
MAX_STATIC_TORQUE = 1.8  # [N m] gravity alone along a random path stays below this
MAX_DRAWS = 1000  # random waypoint lists drawn per accepted problem at the most
DEFAULT_COUNT = 4  # random problems of the default run
DEFAULT_SEED = 0
PLAN_TIME_LIMIT = 60.0  # [s] budget of one plan: 2 x planner.problem.DEFAULT_TIME_LIMIT
DEFAULT_WORKERS = 2


@dataclass(frozen=True)
class Problem:
    """A named waypoint list: ``waypoints`` (K, 2) [rad] as nested lists (plain data)."""

    name: str
    waypoints: list[list[float]]
    source: str


def paper_problems(names: Sequence[str] = ("eq29", "eq30")) -> list[Problem]:
    """The paper's paths as waypoint lists (module docstring)."""
    table = {
        "eq29": (EQ29_WAYPOINTS, "eq. 29: straight segment (10, -10) -> (-10, 10) deg"),
        "eq30": (
            EQ30_WAYPOINTS[::EQ30_STRIDE],
            f"eq. 30: circle of radius 10 deg, a waypoint every {5 * EQ30_STRIDE} deg",
        ),
    }
    return [Problem(n, table[n][0].tolist(), table[n][1]) for n in names]


def random_problems(
    count: int, seed: int, waypoints: int = RANDOM_WAYPOINTS, box_deg: float = RANDOM_BOX_DEG
) -> list[Problem]:
    """``count`` seeded random waypoint lists of ``waypoints`` reachable poses in a square of
    ``box_deg``, consecutive ones at least MIN_CHORD_DEG apart, whose spline stays in the
    workspace with a static torque below MAX_STATIC_TORQUE everywhere."""
    rng = np.random.default_rng(seed)
    problems: list[Problem] = []
    for k in range(count):
        for _ in range(MAX_DRAWS):
            phi = np.radians(rng.uniform(-box_deg, box_deg, (waypoints, 2)))
            if _acceptable(phi):
                break
        else:
            raise RuntimeError(f"no acceptable random problem in {MAX_DRAWS} draws")
        problems.append(Problem(f"random{k:02d}", phi.tolist(), f"seed {seed}, draw {k}"))
    return problems


def _acceptable(phi: FloatArray) -> bool:
    if not reachable(phi, TABLE1, DEFAULT_WORKING_MODE).all():
        return False
    if np.linalg.norm(np.diff(phi, axis=0), axis=1).min() < math.radians(MIN_CHORD_DEG):
        return False
    try:
        path = make_path(phi, "spline")
    except PlannerError:
        return False
    for piece in path.pieces:
        apath = ActuatorPath(piece, TABLE1, DEFAULT_WORKING_MODE, "rigid_body")
        s = np.linspace(0.0, piece.length, 400)
        if np.abs(apath.torque_coefficients(s).c).max() > MAX_STATIC_TORQUE:
            return False
    return True
