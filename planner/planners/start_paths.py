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

from planner.errors import Infeasible, SolverFailed, SolverTimeout
from planner.path import PathStart, paths_from
from planner.problem import PlanProblem
from planner.trajectory import Trajectory

__all__ = ["on_start_paths"]


def on_start_paths(problem: PlanProblem, solve: Callable[[PlanProblem], Trajectory]) -> Trajectory:
    """``solve(problem)``, or where it declines a moving start (Infeasible naming
    ``start.velocity``) or fails (SolverFailed, not a timeout), ``solve`` on the first other
    path of ``start_paths`` it plans, each built when it is tried (module docstring); the first
    error where none is planned."""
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
