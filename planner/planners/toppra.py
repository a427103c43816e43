"""``toppra``: time-optimal motion along the path with TOPP-RA (the ``toppra`` package).

The limits enter as one ``LinearConstraint`` of our own whose ``compute_constraint_params``
evaluates the whole grid's coefficients at once (no per-gridpoint inverse-dynamics callback),
in toppra's interpolation discretisation; the seidel solver wrapper solves it. The result
(squared path speeds on the grid) is evaluated exactly by ``PathTiming``.

Grid: the path length per interval is halved from GRID_STEP until the verified duration changes
by less than CONVERGED. The grid limit is estimated by Richardson extrapolation of the last three
durations (TOPP-RA converges at first order here), and the coarsest grid whose duration is
within SELECT of that estimate is returned.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np
import toppra.algorithm as ta_algorithm
from numpy.typing import NDArray
from toppra.constraint import DiscretizationType, LinearConstraint
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate
from toppra.interpolator import AbstractGeometricPath

from planner.errors import Infeasible
from planner.path import ActuatorPath
from planner.path_timing import PathTiming
from planner.planners.path_problem import (
    GRID_STEP,
    GridData,
    assemble,
    check_rest_points,
    grid_data,
    static_torque_excess,
    uniform_grid,
)
from planner.problem import Deadline, PlanProblem, solve_verified, validate_objective
from planner.trajectory import Limits, Trajectory

__all__ = ["SpmPathConstraint", "ToppraActuatorPath", "plan_toppra", "solve_on_grids"]

FloatArray = NDArray[np.float64]

CONVERGED = 2e-4  # relative change of the duration between two grid halvings that ends refinement
SELECT = 8e-4  # the returned grid's duration is within this of the extrapolated optimum
MAX_GRIDPOINTS = 40_000  # per path piece: refinement stops here
NEXT_LEVEL_COST = 2.5  # a grid halving costs about this many times the previous level
SLACK = 1e-5  # [rad^2/s^2] tolerance of toppra's controllable sets on a boundary speed

logging.getLogger("toppra").setLevel(logging.ERROR)


class ToppraActuatorPath(AbstractGeometricPath):  # type: ignore[misc]
    """toppra's view of a path piece: theta(s) and its s-derivatives, vectorised."""

    def __init__(self, actuator_path: ActuatorPath) -> None:
        self.actuator_path = actuator_path

    def __call__(self, path_positions: Any, order: int = 0) -> FloatArray:
        s = np.atleast_1d(np.asarray(path_positions, dtype=float))
        values = self.actuator_path.actuators(s)[order]
        return values if np.ndim(path_positions) else values[0]

    @property
    def dof(self) -> int:
        return 2

    @property
    def path_interval(self) -> FloatArray:
        return np.array([0.0, self.actuator_path.piece.length])


class SpmPathConstraint(LinearConstraint):  # type: ignore[misc]
    """|tau_i| <= torque_i, |theta_ddot_i| <= acceleration_i (rows of ``F v <= g``) and
    |theta_dot_i| <= velocity_i (as an upper bound on x), for the whole grid at once."""

    def __init__(self, actuator_path: ActuatorPath, limits: Limits) -> None:
        super().__init__()
        self.actuator_path = actuator_path
        self.limits = limits
        self.identical = True
        self.set_discretization_type(DiscretizationType.Interpolation)
        self.last_data: GridData | None = None

    def compute_constraint_params(
        self, path: Any, gridpoints: FloatArray, *args: Any, **kwargs: Any
    ) -> tuple[Any, ...]:
        data = grid_data(self.actuator_path, np.asarray(gridpoints, dtype=float))
        self.last_data = data
        a, b, c = data.a, data.b, data.c
        bound = np.asarray(self.limits.torque, dtype=float)
        if self.limits.acceleration is not None:
            a = np.hstack([a, data.dtheta])
            b = np.hstack([b, data.ddtheta])
            c = np.hstack([c, np.zeros_like(c)])
            bound = np.concatenate([bound, np.asarray(self.limits.acceleration, dtype=float)])
        m = len(bound)
        f = np.vstack([np.eye(m), -np.eye(m)])
        g = np.concatenate([bound, bound])
        xbound = np.column_stack([np.zeros(len(gridpoints)), data.max_x(self.limits)])
        # The helper returns (..., xbound, ubound) while toppra reads (..., ubound, xbound):
        # convert only the linear rows with it and return the bounds in toppra's order.
        a, b, c, f, g, _, _ = canlinear_colloc_to_interpolate(
            a, b, c, f, g, None, None, gridpoints, identical=True
        )
        return a, b, c, f, g, None, xbound


FORWARD_RETRIES = 10  # times a numerically failed forward step is retried with x_i reduced
FORWARD_REDUCTION = 1e-7  # relative reduction of x_i per retry


def solve_piece(
    actuator_path: ActuatorPath, grid: FloatArray, limits: Limits, x0: float, x1: float
) -> PathTiming | None:
    """TOPP-RA on one piece; the squared path speeds, or None when no timing exists.

    toppra computes the controllable sets; the forward pass is ours. toppra's own pass lowers
    every x_{i+1} by 0.01% to absorb rounding, and on long accelerating stretches those losses
    compound (0.1% on a fine grid of the paper's eq. 29); here x_{i+1} is only clamped into the
    controllable set, and x_i is lowered by FORWARD_REDUCTION only where a step fails.
    """
    constraint = SpmPathConstraint(actuator_path, limits)
    algo = ta_algorithm.TOPPRA(
        [constraint], ToppraActuatorPath(actuator_path), gridpoints=grid, solver_wrapper="seidel"
    )
    sets = algo.compute_controllable_sets(np.sqrt(x1), np.sqrt(x1))
    if not np.all(np.isfinite(sets)) or not sets[0, 0] - SLACK <= x0 <= sets[0, 1] + SLACK:
        return None
    deltas = algo.solver_wrapper.get_deltas()
    x = np.empty(len(grid))
    x[0] = min(max(x0, sets[0, 0]), sets[0, 1])
    algo.solver_wrapper.setup_solver()
    try:
        for i in range(len(grid) - 1):
            for _ in range(FORWARD_RETRIES):
                step = algo._forward_step(i, x[i], sets[i + 1])
                if np.isfinite(step[0]):
                    break
                x[i] *= 1.0 - FORWARD_REDUCTION
            else:
                return None
            x[i + 1] = min(max(x[i] + 2.0 * deltas[i] * step[0], sets[i + 1, 0]), sets[i + 1, 1])
    finally:
        algo.solver_wrapper.close_solver()
    x[0], x[-1] = x0, x1
    return PathTiming(actuator_path.piece, grid, x)


def solve_on_grids(
    problem: PlanProblem, grids: list[FloatArray], limits: Limits
) -> list[PathTiming]:
    """Time-optimal timings of every piece on the given grids, under ``limits``."""
    timings = []
    for k, (apath, grid, (x0, x1)) in enumerate(
        zip(problem.actuator_paths(), grids, problem.boundary_speeds(), strict=True)
    ):
        timing = solve_piece(apath, grid, limits, x0, x1)
        if timing is None:
            raise _explain_failure(problem, k)
        timings.append(timing)
    return timings


def _explain_failure(problem: PlanProblem, piece: int) -> Infeasible:
    reason = static_torque_excess(problem, rest_only=False)
    if reason is not None:
        reason.message += ", and no motion along the path carries the platform through it"
        reason.args = (reason.message,)
        return reason
    if problem.start_speed or problem.end_speed:
        return Infeasible(
            f"no timing of path piece {piece} meets the limits with start path speed "
            f"{problem.start_speed:g} rad/s and end path speed {problem.end_speed:g} rad/s: "
            "lower them",
            field="start_speed" if problem.start_speed else "end_speed",
        )
    return Infeasible(
        f"no timing of path piece {piece} meets the torque limits "
        f"{list(problem.limits.torque)} N m",
        field="limits.torque",
    )


def extrapolated_duration(durations: list[float]) -> float:
    """The grid limit of durations on successively halved grids (Richardson, observed order)."""
    if len(durations) < 3:
        return durations[-1]
    d1, d2 = durations[-2] - durations[-3], durations[-1] - durations[-2]
    if d1 == 0.0 or d2 / d1 <= 0.0:
        return durations[-1]
    ratio = float(np.clip(d1 / d2, 1.5, 4.0))  # 2 for first order, 4 for second
    return durations[-1] + d2 / (ratio - 1.0)


def plan_toppra(problem: PlanProblem) -> Trajectory:
    """The time-optimal trajectory along ``problem.path``, verified against its limits.

    If the time budget ends before the grid has converged, the finest verified trajectory is
    returned with ``stats["grid_converged"] = False``.
    """
    validate_objective(problem, ("time",), "toppra")
    check_rest_points(problem)
    deadline = Deadline(problem.time_limit)
    started = time.perf_counter()
    step = GRID_STEP
    history: list[tuple[float, Trajectory]] = []
    grid_converged = False
    while True:
        grids = [uniform_grid(piece, step) for piece in problem.path.pieces]

        def solve(limits: Limits, grids: list[FloatArray] = grids) -> Trajectory:
            return assemble(problem, solve_on_grids(problem, grids, limits), "toppra", {})

        level_started = time.perf_counter()
        trajectory = solve_verified(problem, solve, "toppra", deadline)
        level_time = time.perf_counter() - level_started
        history.append((step, trajectory))
        points = max(len(g) for g in grids)
        if len(history) >= 2:
            previous, latest = history[-2][1].duration, history[-1][1].duration
            if abs(previous - latest) <= CONVERGED * latest:
                grid_converged = True
                break
        if 2 * points > MAX_GRIDPOINTS:
            break
        # a level costs about twice the one before: stop refining rather than overrun the budget
        if deadline.remaining() < NEXT_LEVEL_COST * level_time:
            break  # return the verified finest grid; stats say it has not converged
        step /= 2
    converged = extrapolated_duration([t.duration for _, t in history])
    close = [(s, t) for s, t in history if abs(t.duration - converged) <= SELECT * converged]
    chosen_step, chosen = close[0] if close else history[-1]
    gridpoints = sum(len(uniform_grid(p, chosen_step)) for p in problem.path.pieces)
    chosen.stats.update(
        solve_time=time.perf_counter() - started,
        gridpoints=gridpoints,
        iterations=len(history),
        objective_value=chosen.duration,
        solver_status="optimal",
        converged_duration=converged,
        grid_converged=grid_converged,
        grid_step=chosen_step,
        refinement=[
            {
                "gridpoints": sum(len(uniform_grid(p, s)) for p in problem.path.pieces),
                "duration": t.duration,
            }
            for s, t in history
        ],
    )
    return chosen
