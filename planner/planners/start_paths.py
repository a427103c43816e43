"""A path method from a moving start: where it cannot take the start on the preferred path, it
plans on the next path that leaves the start as well.

``planner.path.start_paths`` lists the splines that leave a moving start along its velocity
with its curvature (``PathStart``: leads that carry the path along the velocity for longer or
shorter before it bends to the targets, and splines with an extra breakpoint). Which one a
start's speed can follow depends on the limits: the turn towards the targets can come too soon
for the speed on one and late enough on another. The path method is run on each in turn, the
problem's own path first, until one is planned; where none is, the answer is the preferred
path's (Infeasible naming ``start.velocity``, with the largest speed it can take). So it is
where the preferred path's solve fails otherwise (SolverFailed: measured in benchmarks.replan's
loop, 2026-12-21, starts near a limit whose excess between gridpoints no tightening removed
on the preferred path, planned on another). Its cost is a plan per path tried, and only where
the preferred one declines or fails.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from planner.errors import Infeasible, SolverFailed, SolverTimeout, StartTooFast
from planner.path import PathStart, paths_from
from planner.problem import PlanProblem
from planner.trajectory import LIMIT_TOLERANCE, Trajectory

__all__ = ["SLOWED_MARGIN", "on_start_paths"]

SLOWED_MARGIN = 1e-6  # [-] how far below the velocity limit a start over it is slowed to try


def on_start_paths(problem: PlanProblem, solve: Callable[[PlanProblem], Trajectory]) -> Trajectory:
    """``solve(problem)``, or where it declines a moving start (Infeasible naming
    ``start.velocity``) or fails (SolverFailed, not a timeout), ``solve`` on the first other
    path of ``start_paths`` it plans, each built when it is tried (module docstring); the first
    error where none is planned. A start whose actuator rates are above their limit is
    refused, with the largest speed its direction can take (``_over_the_velocity_limit``)."""
    over = _over_the_velocity_limit(problem, solve)
    if over is not None:
        raise over
    return _on_paths(problem, solve)


def _on_paths(problem: PlanProblem, solve: Callable[[PlanProblem], Trajectory]) -> Trajectory:
    """``on_start_paths`` of a start within the velocity limits (or none)."""
    declined: Infeasible | SolverFailed
    try:
        return solve(problem)
    except Infeasible as error:
        if error.field != "start.velocity" or problem.platform is None:
            raise
        declined = error
    except SolverFailed as error:  # e.g. a limit the start's path keeps exceeding, tightened
        if isinstance(error, SolverTimeout) or problem.platform is None:
            raise
        declined = error
    platform = problem.platform
    start = PathStart.moving(platform.phi, platform.phi_dot, platform.phi_ddot)
    paths = paths_from(problem.waypoints, problem.path, problem.mech, problem.mode, True, start)
    next(paths)  # the problem's own (make_path's), declined
    for path in paths:
        problem.deadline.check("a path method on the next path from the start")
        try:
            return solve(replace(problem, geometry=path))
        except (Infeasible, SolverFailed) as error:
            if isinstance(error, SolverTimeout):
                raise
    raise declined


def _over_the_velocity_limit(
    problem: PlanProblem, solve: Callable[[PlanProblem], Trajectory]
) -> StartTooFast | None:
    """Where an actuator's start rate is above its velocity limit, no path from the start can
    be followed (a path method times the path at the start's own speed; it cannot brake off
    it): the StartTooFast naming ``start.velocity`` (and the actuator, ``index``) with the
    largest platform speed [rad/s] the start's direction can take: the speed at which the
    worst rate meets its limit (the rates scale with it) where the start slowed to just below
    it is planned, else the largest the slowed start's path takes (0 where it has no timing at
    all); else None. Measured in benchmarks.replan's loop (2026-12-21): a start at 2.137 rad/s
    against 2 rad/s, after the robot overshot, whose spline from the start swung through poses
    whose gravity is above the torque limit, was answered as the torque limit's error, after up
    to a second's search."""
    start, platform = problem.start, problem.platform
    if start is None or platform is None:
        return None
    rates = np.abs(np.asarray(start.velocity, dtype=float))
    limits = np.asarray(problem.limits.velocity, dtype=float)
    ratios = rates / limits
    worst = int(np.argmax(ratios))
    if ratios[worst] <= 1.0 + LIMIT_TOLERANCE:
        return None
    scale = (1.0 - SLOWED_MARGIN) / ratios[worst]
    slowed = replace(start, velocity=tuple(scale * np.asarray(start.velocity)))
    within = replace(PlanProblem.of(replace(problem, start=slowed)), deadline=problem.deadline)
    fastest = scale * platform.speed
    try:
        _on_paths(within, solve)
    except StartTooFast as error:
        fastest = error.fastest
    except Infeasible:
        fastest = 0.0
    return StartTooFast(
        f"start.velocity[{worst}] (actuator {worst + 1}) = {start.velocity[worst]:.6g} rad/s "
        f"is above its limit of {limits[worst]:g} rad/s: the start leaves the start pose at "
        f"{platform.speed:.6g} rad/s, the path can take at most {fastest:.6g} rad/s there "
        "(a path method cannot brake off the path: use ruckig or collocation, which brake "
        "first, or a start.velocity at most that fast)",
        fastest,
        index=worst,
    )
