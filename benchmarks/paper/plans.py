"""The paper's two paths planned optimally (benchmarks.paper's ``optimal`` section).

Time-optimal under the torque and velocity the paper's own motion needed (``toppra``, with
``socp`` as certificate), and minimum-effort in the paper's 2 s, rest to rest (``collocation``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from benchmarks.paper.replay import MOTIONS, pair_list
from planner.errors import PlannerError
from planner.model.mechanism import TABLE1, Mechanism
from planner.paper_motions import PAPER_DURATION
from planner.planning import plan
from planner.problem import PlanInput
from planner.trajectory import Limits, Trajectory

__all__ = [
    "BOUNDARY_SPEED_FRACTION",
    "PAPER_TORQUE_BOUND",
    "PLAN_MODEL",
    "PLAN_TIME_LIMIT",
    "optimal_numbers",
]

FloatArray = NDArray[np.float64]

PAPER_TORQUE_BOUND = 2.5  # [N m] Section 5: "the maximum torque of both actuators is less"
BOUNDARY_SPEED_FRACTION = 0.99  # of the paper's end speeds: exactly 1 sits on its own limits
PLAN_TIME_LIMIT = 120.0  # [s] budget of each plan: 4 x planner.problem.DEFAULT_TIME_LIMIT
PLAN_MODEL = "rigid_body"  # the model the optimal plans and their limits use


def _attempt(run: Callable[[], Trajectory]) -> tuple[Trajectory | None, dict[str, Any]]:
    started = time.perf_counter()
    try:
        trajectory = run()
    except PlannerError as error:
        return None, {
            "error": f"{type(error).__name__}: {error}",
            "wall_time": time.perf_counter() - started,
        }
    return trajectory, {"duration": trajectory.duration, "wall_time": time.perf_counter() - started}


def _min_effort(waypoints: FloatArray, limits: Limits, mech: Mechanism) -> Trajectory:
    return plan(PlanInput(
        waypoints, limits, method="collocation", objective="effort", model=PLAN_MODEL,
        mech=mech, duration=PAPER_DURATION, time_limit=PLAN_TIME_LIMIT,
    ))  # fmt: skip


def optimal_numbers(
    name: str, numbers: dict[str, Any], certificate: bool, mech: Mechanism = TABLE1
) -> tuple[dict[str, Any], dict[str, Trajectory], dict[str, Limits]]:
    """Time-optimal and minimum-effort plans along motion ``name``'s path.

    (a) ``toppra`` (and ``socp`` when ``certificate``) under the peak |tau_i| the paper's motion
    needs (PLAN_MODEL, with gravity) and its peak |theta_dot_i|, rest to rest and with the paper's
    end speeds (times BOUNDARY_SPEED_FRACTION); (b) ``collocation``, minimum effort in the
    paper's 2 s, rest to rest, under PAPER_TORQUE_BOUND and the same velocity limit.
    """
    waypoints = MOTIONS[name][1]
    own = numbers[PLAN_MODEL]
    time_limits = Limits(
        torque=(own["peak_abs_torque"][0], own["peak_abs_torque"][1]),
        velocity=(own["peak_abs_theta_dot"][0], own["peak_abs_theta_dot"][1]),
    )
    effort_limits = replace(time_limits, torque=(PAPER_TORQUE_BOUND, PAPER_TORQUE_BOUND))
    ends = {
        "rest_to_rest": (0.0, 0.0),
        "paper_end_speeds": (
            BOUNDARY_SPEED_FRACTION * numbers["start"]["path_speed"],
            BOUNDARY_SPEED_FRACTION * numbers["end"]["path_speed"],
        ),
    }
    trajectories: dict[str, Trajectory] = {}
    time_optimal: dict[str, Any] = {}
    for label, (start, end) in ends.items():
        entry: dict[str, Any] = {"start_speed": start, "end_speed": end}
        for method in ("toppra", "socp") if certificate else ("toppra",):

            def run(method: str = method, start: float = start, end: float = end) -> Trajectory:
                return plan(PlanInput(
                    waypoints, time_limits, method=method, model=PLAN_MODEL, mech=mech,
                    start_speed=float(start), end_speed=float(end), time_limit=PLAN_TIME_LIMIT,
                ))  # fmt: skip

            trajectory, info = _attempt(run)
            if trajectory is not None:
                info["speedup"] = PAPER_DURATION / trajectory.duration
                info["time_saved_fraction"] = 1.0 - trajectory.duration / PAPER_DURATION
                info["effort"] = trajectory.effort()
                gap = (trajectory.stats.get("certificate") or {}).get("relative_gap")
                if gap is not None:
                    info["certificate_relative_gap"] = float(gap)
                trajectories[f"time_{label}_{method}"] = trajectory
            entry[method] = info
        time_optimal[label] = entry

    trajectory, effort = _attempt(lambda: _min_effort(waypoints, effort_limits, mech))
    paper_effort = own["effort"]
    effort["paper_effort"] = paper_effort
    if trajectory is not None:
        value = trajectory.effort()
        effort.update(
            effort=value,
            effort_ratio=value / paper_effort,
            effort_saved_fraction=1.0 - value / paper_effort,
            peak_abs_torque=pair_list(  # dense, knots included: the largest ratio times the limit
                np.asarray(trajectory.verify(effort_limits).max_torque_ratio)
                * np.asarray(effort_limits.torque)
            ),
            solver_iterations=int(trajectory.stats.get("iterations", 0)),
        )
        trajectories["min_effort"] = trajectory
    result = {
        "limits_time": {"torque": list(time_limits.torque), "velocity": list(time_limits.velocity)},
        "limits_effort": {
            "torque": list(effort_limits.torque),
            "velocity": list(effort_limits.velocity),
        },
        "time_optimal": time_optimal,
        "min_effort": effort,
    }
    return result, trajectories, {"time": time_limits, "effort": effort_limits}
