"""The collocation NLP's starting point, the ``toppra`` guide, and the ``ruckig`` chain.

``_guide`` is the toppra motion on the spline through the waypoints (time-optimal along the
path, jerk not limited); it is the starting point, what the free path is measured against
(``plan``) and what a failed solve without a jerk limit falls back to (``fallback``).
``_initial_guess`` samples it at the collocation knots as a decision vector
(``structure._Layout``), with the start's rates where the motion leaves a moving start.

Under a jerk limit the guide's acceleration jumps, so its jerk at the knots is far above the
limit; ``_chain``, the ruckig chain through the same waypoints, keeps every limit, but started
from it Ipopt takes as many iterations as from the guide (on 10 seeded jerk-limited problems
of benchmarks.perf.collocation 626 against 603 for minimum time, 150 against 148 for peak
torque, 80 against 82 for effort: an interior-point method leaves a feasible start's
neighbourhood at once, and L-BFGS learns its curvature anew either way), at 40-130 ms more a
plan; so the chain is what a failed jerk-limited solve falls back to, not where it starts.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.errors import PlannerError, SolverTimeout
from planner.planners.collocation.structure import MIN_SEGMENT_TIME, _Layout, _Structure
from planner.planners.toppra import plan_toppra
from planner.problem import PlanProblem
from planner.trajectory import Trajectory

__all__: list[str] = []

FloatArray = NDArray[np.float64]


def _guide(problem: PlanProblem, deadline: Deadline) -> Trajectory:
    """The toppra motion on the spline through the waypoints (jerk is not limited there)."""
    return plan_toppra(
        replace(
            problem,
            method="toppra",
            objective="time",
            duration=None,
            limits=replace(problem.limits, jerk=None),
            deadline=deadline,
        )
    )


def _chain(problem: PlanProblem) -> Trajectory | None:
    """The ruckig chain through ``problem``'s waypoints, time-optimal (it needs acceleration
    and jerk limits: None without them, or where ruckig finds no chain). A timeout is raised."""
    if problem.limits.acceleration is None or problem.limits.jerk is None:
        return None
    from planner.planners.ruckig import plan_ruckig

    try:
        return plan_ruckig(replace(problem, method="ruckig", objective="time", duration=None))
    except SolverTimeout:
        raise
    except PlannerError:
        return None


def _initial_guess(
    guide: Trajectory, structure: _Structure, duration: float | None, problem: PlanProblem
) -> FloatArray:
    """``guide`` sampled at the collocation times (uniformly slowed or sped up to ``duration``
    when one is given): the decision vector (size,) of ``structure``'s layout, each segment
    split into its equal intervals, p = 1; the path speed zero at the end and, at the start,
    the start's platform rate (zero at rest) and, under a jerk limit, its acceleration."""
    layout = _Layout(structure.intervals, structure.segments)
    n = structure.per_segment
    scale = 1.0 if duration is None else duration / guide.duration
    seg_t = np.diff(guide.waypoint_times) * scale
    knots = np.concatenate(
        [[0.0]]
        + [
            guide.waypoint_times[j] * scale + seg_t[j] * np.arange(1, n + 1) / n
            for j in range(len(seg_t))
        ]
    )
    at_knots = guide.at(knots / scale)
    blocks = {
        "phi": at_knots.phi,
        "dphi": at_knots.phi_dot / scale,
        "u": at_knots.phi_ddot / scale**2,
        "T": np.maximum(seg_t, 2 * MIN_SEGMENT_TIME),
        "p": np.array([1.0]),
    }
    platform = problem.platform
    blocks["dphi"][0] = 0.0 if platform is None else platform.phi_dot
    blocks["dphi"][-1] = 0.0
    if platform is not None and structure.jerk:
        blocks["u"][0] = platform.phi_ddot
    return layout.pack(blocks)
