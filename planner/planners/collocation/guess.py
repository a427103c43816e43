"""The collocation NLP's starting point: the ``toppra`` motion on the spline through the waypoints.

``_guide`` is that motion (time-optimal along the path, jerk not limited); it is also what the
free path is measured against (``plan``) and what a failed solve falls back to (``fallback``).
``_initial_guess`` samples it at the collocation knots as a decision vector (``nlp._Layout``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.planners.collocation.nlp import MIN_SEGMENT_TIME, _Layout, _Structure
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


def _initial_guess(guide: Trajectory, structure: _Structure, duration: float | None) -> FloatArray:
    """``guide`` sampled at the collocation times (uniformly slowed or sped up to ``duration``
    when one is given): the decision vector (size,) of ``structure``'s layout, each segment
    split into its equal intervals, the path speed zero at both ends and p = 1."""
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
    blocks["dphi"][[0, -1]] = 0.0
    return layout.pack(blocks)
