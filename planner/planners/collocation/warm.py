"""Collocation from a previous optimum (``planner.warm_start``): the point Ipopt starts from.

A re-plan whose NLP has the previous plan's structure, its start pose and targets each within
WARM_RADIUS of those the previous optimum was solved for, starts from that optimum (its start
knot set to the new start's state) instead of the toppra guide; the guide is still planned,
for what a failed solve falls back to. Only the primal point: Ipopt's multipliers too, with
its warm-start options (``options``, a tightening's re-solve), took more iterations here,
since the active set moves with the target.

Measured on 77 collocation re-plans of benchmarks.replan's loop (minimum time under the jerk
limit, one target moving by up to 0.11 rad between them, replayed in order in one process,
2026-12-21): 3,906 Ipopt iterations from the guide; 3,535 from the previous optimum alone;
2,954 from it and its limit factors (``warm_start_of``: most plans then need no tightened
re-solve), the durations within -1.4e-5 and +3.7e-5 of the cold plans'. From the previous
primal-dual point (Ipopt's warm start, mu 1e-6): mean 433 ms, p99 1,556 ms, against 224 ms
and 571 ms from the guide. docs/planners.md, "Re-planning from the last optimum".
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
from numpy.typing import NDArray

from planner.planners.collocation.structure import _Layout, _Structure
from planner.problem import PlanProblem
from planner.tightening import TIGHTEN_MARGIN, limit_ratios
from planner.trajectory import Trajectory
from planner.warm_start import WarmStart

__all__ = ["WARM_RADIUS"]

FloatArray = NDArray[np.float64]

METHOD = "collocation"
# [rad] how far a start pose or a target may lie from the previous optimum's for it to be
# started from: the loop's target moved by up to 0.11 rad between answered re-plans
WARM_RADIUS = 0.2


def warm_point(problem: PlanProblem, structure: _Structure) -> tuple[FloatArray, FloatArray] | None:
    """Where a solve of ``structure`` starts from ``problem.warm_start``, or None where it does
    not fit: its optimum as the decision vector (size,), the start's state at its first knot,
    and the limits' factors (5, 2) to solve under first (``WarmStart.limit_scale``)."""
    warm = problem.warm_start
    poses = np.asarray(problem.geometry.waypoints, dtype=float)
    if warm is None or not warm.near(METHOD, _shape(structure), poses, WARM_RADIUS):
        return None
    layout = _Layout.of(structure)
    blocks = layout.unpack(warm.x.copy())
    blocks["phi"][0] = poses[0]
    platform = problem.platform
    blocks["dphi"][0] = 0.0 if platform is None else platform.phi_dot
    if platform is not None and structure.jerk:
        blocks["u"][0] = platform.phi_ddot
    return layout.pack(blocks), warm.limit_scale.copy()


def warm_start_of(
    problem: PlanProblem, structure: _Structure, x: FloatArray, verified: Trajectory
) -> WarmStart:
    """The warm start a plan of ``problem`` hands on: its optimum ``x`` (size,) and, for the
    limits' factors, those its tightening ended at (``stats["limit_scale"]``), each eased by
    the room its check (``verified.verification``) found below where a tightening puts a
    peak (1 - TIGHTEN_MARGIN of its limit), at most to 1: a limit the motion stays well under
    takes no factor, and a factor is carried no tighter than the last plan needed (a session's
    factors do not ratchet down)."""
    assert verified.verification is not None
    scale = np.asarray(verified.stats["limit_scale"], dtype=float)
    ratios = limit_ratios(verified.verification)
    with np.errstate(divide="ignore", invalid="ignore"):
        room = (1.0 - TIGHTEN_MARGIN) / ratios  # 1 where the peak sits where a tightening puts it
        eased = np.where(np.isfinite(ratios) & (ratios > 0.0), scale * room, 1.0)
    poses = np.asarray(problem.geometry.waypoints, dtype=float)
    return WarmStart(METHOD, _shape(structure), x, poses, np.minimum(eased, 1.0))


def _shape(structure: _Structure) -> tuple[object, ...]:
    """``structure`` as a tuple of plain values: a warm start unpickles where this package
    (and CasADi) is not imported, in the service's own process."""
    return tuple(getattr(structure, f.name) for f in fields(structure))
