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
    slowed_uniformly,
    static_torque_excess,
    uniform_grid,
)
from planner.problem import Deadline, PlanProblem, solve_verified, validate_objective
from planner.trajectory import Limits, Trajectory

__all__ = ["SpmPathConstraint", "ToppraActuatorPath", "plan_toppra", "solve_on_grids"]

FloatArray = NDArray[np.float64]

TOLERANCE_SHARE = 0.5  # of the tolerance the predicted grid aims at (the rest: the estimate's own)
MARGIN_SAFETY = 2.0  # limits tightened by this times the predicted rise between gridpoints
MAX_REFINEMENTS = 3  # predicted grids solved at the most (the first nearly always suffices)
MIN_STEP = 1e-5  # [rad] the finest grid step
MAX_GROWTH = 8.0  # a predicted grid has at most this many times the intervals of the last one
GRID_SEARCH_ROUNDS = 6  # rescalings of the nominal step towards a mean interval
ORDER_MIN, ORDER_MAX = 0.5, 3.0  # range of the observed convergence order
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


# Relative disagreement of the bounds on u that counts as the controllable sets' rounding
# (toppra's LP tolerance leaves x up to ~1e-8 relative outside the exact set): there u is the
# midpoint, an excess of that order, far inside LIMIT_TOLERANCE and caught by verify if not.
CROSSING_TOL = 1e-7
# The forward pass aims this far (relative) inside the upper boundary of the controllable sets,
# which toppra's rounding can place slightly outside the exact set: from outside, a fine grid
# needs decelerations beyond the limits to get back (a gap of dx needs du = dx / (2 delta)).
SET_SHRINK = 1e-7
NO_BOUND = 1e300  # a row that does not bound u


def solve_piece(
    actuator_path: ActuatorPath, grid: FloatArray, limits: Limits, x0: float, x1: float
) -> PathTiming | None:
    """TOPP-RA on one piece; the squared path speeds, or None when no timing exists.

    toppra computes the controllable sets (its backward pass, the core of the method); the
    forward pass is ours (``forward_pass``).
    """
    constraint = SpmPathConstraint(actuator_path, limits)
    algo = ta_algorithm.TOPPRA(
        [constraint], ToppraActuatorPath(actuator_path), gridpoints=grid, solver_wrapper="seidel"
    )
    sets = algo.compute_controllable_sets(np.sqrt(x1), np.sqrt(x1))
    if not np.all(np.isfinite(sets)) or not sets[0, 0] - SLACK <= x0 <= sets[0, 1] + SLACK:
        return None
    assert constraint.last_data is not None
    x = forward_pass(constraint.last_data, limits, sets, min(max(x0, sets[0, 0]), sets[0, 1]))
    if x is None:
        return None
    x[0], x[-1] = x0, x1
    return PathTiming(actuator_path.piece, grid, x)


def u_bound_rows(
    data: GridData, limits: Limits
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Every limit of interval i as bounds on u linear in x_i: ``lo_p - lo_q x <= u <= up_p -
    up_q x``; arrays (N, R), a row that does not bound u holds -/+NO_BOUND and 0.

    Rows: each limited quantity at both ends of the interval with the interval's u, as in the
    interpolation discretisation (at the far end x = x_i + 2 delta_i u).
    """
    a, b, c = data.a, data.b, data.c
    bound = np.asarray(limits.torque, dtype=float)
    if limits.acceleration is not None:
        a, b = np.hstack([a, data.dtheta]), np.hstack([b, data.ddtheta])
        c = np.hstack([c, np.zeros_like(c)])
        bound = np.concatenate([bound, np.asarray(limits.acceleration, dtype=float)])
    delta = np.diff(data.grid)[:, None]
    alpha = np.hstack([a[:-1], a[1:] + 2.0 * delta * b[1:]])
    beta = np.hstack([b[:-1], b[1:]])
    gamma = np.hstack([c[:-1], c[1:]])
    limit = np.concatenate([bound, bound])
    bounding = np.abs(alpha) > 1e-12 * (np.abs(beta) + np.abs(gamma) + limit)
    safe = np.where(bounding, alpha, 1.0)
    sign = np.sign(safe)
    up_p = np.where(bounding, (sign * limit - gamma) / safe, NO_BOUND)
    lo_p = np.where(bounding, (-sign * limit - gamma) / safe, -NO_BOUND)
    q = np.where(bounding, beta / safe, 0.0)
    return lo_p, q, up_p, q


def forward_pass(data: GridData, limits: Limits, sets: FloatArray, x0: float) -> FloatArray | None:
    """The greedy forward pass of TOPP-RA: from x0, at each gridpoint the largest u that keeps
    every limit and does not leave the next controllable set; x (N + 1,) or None.

    The limits are hard, the controllable sets' boundaries only as exact as toppra's rounding:
    where the two disagree by a hair (x_i a rounding above its set), u keeps the limits and x
    runs along the boundary a rounding outside it. x_{i+1} is always x_i + 2 delta_i u: never
    clamped or lowered after the fact, since on a fine grid a change of x by 1e-7 changes the
    neighbouring intervals' u by 1e-7 / (2 delta), a torque excess of 1e-3 at delta = 2e-5 rad
    (toppra's own pass lowers every x_{i+1} by 0.01%, and on long accelerating stretches those
    losses also compound). Where the limits themselves leave no u beyond rounding
    (CROSSING_TOL), there is no timing from x0: None.

    The bounds on u are computed for the whole grid at once (``u_bound_rows``); what remains
    is a scan (x_{i+1} depends on x_i) over 4 to 8 rows per step, run as plain Python on lists,
    where numpy's per-call overhead would dominate: on the eq. 30 circle (N = 937) about 4 ms,
    against about 9 ms for toppra's ``_forward_step`` (a small LP per gridpoint).
    """
    lo_p, lo_q, up_p, up_q = (m.tolist() for m in u_bound_rows(data, limits))
    two_delta = (2.0 * np.diff(data.grid)).tolist()
    k_hi = (sets[:, 1] * (1.0 - SET_SHRINK)).tolist()
    x = [0.0] * len(k_hi)
    x[0] = xi = x0
    for i, d in enumerate(two_delta):
        u_hi = min(p - q * xi for p, q in zip(up_p[i], up_q[i]))  # noqa: B905 - same lengths
        u_lo = max(p - q * xi for p, q in zip(lo_p[i], lo_q[i]))  # noqa: B905
        if u_hi < u_lo:
            if u_lo - u_hi > CROSSING_TOL * (abs(u_lo) + abs(u_hi) + 1.0):
                return None
            u = 0.5 * (u_lo + u_hi)
        else:
            u = min(max((k_hi[i + 1] - xi) / d, u_lo), u_hi)
        xi = max(xi + d * u, 0.0)
        x[i + 1] = xi
    return np.array(x)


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


def grids_of(problem: PlanProblem, step: float) -> list[FloatArray]:
    """The grid of every path piece for a largest interval of ``step`` [rad]."""
    return [uniform_grid(piece, step) for piece in problem.path.pieces]


def mean_interval(grids: list[FloatArray]) -> float:
    """Path length per grid interval [rad], over every piece: the step the error follows."""
    return float(sum(g[-1] - g[0] for g in grids) / sum(len(g) - 1 for g in grids))


def grids_for_interval(problem: PlanProblem, target: float) -> tuple[float, list[FloatArray]]:
    """The largest nominal step [rad] whose grids' mean interval is at most ``target`` [rad],
    and those grids. Waypoints are gridpoints and short pieces keep MIN_INTERVALS, so the mean
    interval is below the nominal step; a few rescalings find it."""
    step = target
    grids = grids_of(problem, step)
    for _ in range(GRID_SEARCH_ROUNDS):
        mean = mean_interval(grids)
        if mean <= target * (1 + 1e-9):
            break
        step *= target / mean
        grids = grids_of(problem, step)
    return step, grids


def between_gridpoint_excess(problem: PlanProblem, timings: list[PathTiming]) -> FloatArray:
    """How far each limited quantity exceeds its limit between gridpoints, relative, (4, 2).

    The discretisation imposes the limits at both ends of each interval only. On an interval
    every quantity is smooth, so where both ends sit at a limit the quantity overshoots it most
    near the midpoint, by an amount that shrinks with the square of the interval: evaluated
    there, once, for the whole grid. Rows: torque, velocity, acceleration, jerk (always 0).
    """
    limits = problem.limits
    excess = np.zeros((4, 2))
    for apath, timing in zip(problem.actuator_paths(), timings, strict=True):
        grid, x, u = timing.grid, timing.x, timing.accelerations[:, None]
        mid = grid_data(apath, 0.5 * (grid[:-1] + grid[1:]))
        x_mid = (0.5 * (x[:-1] + x[1:]))[:, None]
        values = [
            (0, mid.a * u + mid.b * x_mid + mid.c, limits.torque),
            (1, mid.dtheta * np.sqrt(x_mid), limits.velocity),
        ]
        if limits.acceleration is not None:
            values.append((2, mid.dtheta * u + mid.ddtheta * x_mid, limits.acceleration))
        for row, value, bound in values:
            over = np.abs(value).max(axis=0) / np.asarray(bound, dtype=float) - 1.0
            excess[row] = np.maximum(excess[row], over)
    return excess


def duration_model(levels: list[tuple[float, float]]) -> tuple[float, float]:
    """The grid limit T* [s] and the convergence order p of durations T(h) = T* + c h^p.

    ``levels``: (mean interval [rad], duration [s]) of the last three solves, coarsest first.
    The order is solved for from the three (steps need not halve), clipped to
    [ORDER_MIN, ORDER_MAX]; with fewer levels, or durations that do not decrease
    monotonically, the order is taken as 1 (TOPP-RA's interpolation discretisation converges
    at first order) and T* as the finest.
    """
    if len(levels) < 3:
        return levels[-1][1], 1.0
    (h0, t0), (h1, t1), (h2, t2) = levels[-3:]
    d01, d12 = t0 - t1, t1 - t2
    if not (d01 > 0 and d12 > 0 and h0 > h1 > h2):
        return t2, 1.0

    def mismatch(p: float) -> float:
        return d01 / d12 - (h0**p - h1**p) / (h1**p - h2**p)

    lo, hi = ORDER_MIN, ORDER_MAX
    if mismatch(lo) * mismatch(hi) > 0:
        order = lo if abs(mismatch(lo)) < abs(mismatch(hi)) else hi
    else:
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if mismatch(lo) * mismatch(mid) > 0 else (lo, mid)
        order = 0.5 * (lo + hi)
    c = d12 / (h1**order - h2**order)
    return t2 - c * h2**order, order


def next_step(levels: list[tuple[float, float]], tolerance: float) -> float:
    """The largest step [rad] whose duration is predicted within TOLERANCE_SHARE * tolerance of
    the grid limit, from the convergence seen in ``levels`` (step, duration), coarsest first."""
    (h1, t1), (h2, t2) = levels[-2:]
    if not h2 < h1:
        return 0.5 * h2  # no convergence seen between two equal grids: halve
    limit, order = duration_model(levels)
    error = max(t2 - limit, (t1 - t2) * h2**order / (h1**order - h2**order), 0.0)
    if error <= TOLERANCE_SHARE * tolerance * limit:
        return h2
    return h2 * (TOLERANCE_SHARE * tolerance * limit / error) ** (1.0 / order)


def plan_toppra(problem: PlanProblem) -> Trajectory:
    """The time-optimal trajectory along ``problem.path``, within ``problem.tolerance`` of the
    grid limit of its duration, verified against its limits.

    Each thing once: two coarse solves (GRID_STEP and half of it) show how the duration
    converges; the grid predicted to meet the tolerance is solved once, with the limits
    tightened by the predicted rise between its gridpoints (``between_gridpoint_excess`` on the
    finer coarse grid, scaled by the square of the step); that solution is verified once, densely.
    Only if it still exceeds a limit is it tightened and solved again (``solve_verified``), and
    only if the three durations then say the tolerance is missed is a finer grid solved. The
    finest verified solution is the one returned. ``stats`` report the estimate.
    """
    validate_objective(problem.objective, "toppra")
    check_rest_points(problem)
    deadline = Deadline(problem.time_limit)
    started = time.perf_counter()
    levels: list[tuple[float, float]] = []  # (mean interval [rad], duration [s])
    timings: list[PathTiming] = []
    coarse = GRID_STEP
    for target in (GRID_STEP, GRID_STEP / 2):
        deadline.check("toppra's coarse grids")
        # the second level halves the mean interval, whatever short pieces do to the step
        _, grids = grids_for_interval(problem, min(target, 0.5 * coarse) if levels else target)
        timings = solve_on_grids(problem, grids, problem.limits)
        coarse = mean_interval(grids)
        levels.append((coarse, sum(t.duration for t in timings)))
    excess = between_gridpoint_excess(problem, timings)
    chosen: Trajectory | None = None
    for _ in range(MAX_REFINEMENTS):
        target = max(next_step(levels, problem.tolerance), levels[-1][0] / MAX_GROWTH, MIN_STEP)
        if chosen is not None and target >= levels[-1][0] * (1 - 1e-9):
            break
        step, grids = grids_for_interval(problem, target)
        interval = mean_interval(grids)
        predicted = excess * (interval / coarse) ** 2
        factors = 1.0 / (1.0 + MARGIN_SAFETY * predicted)

        def solve(limits: Limits, grids: list[FloatArray] = grids) -> Trajectory:
            return assemble(problem, solve_on_grids(problem, grids, limits), "toppra", {})

        chosen = solve_verified(
            problem, solve, "toppra", deadline, factors, slowed_uniformly(problem)
        )
        levels.append((interval, chosen.duration))
        chosen.stats.update(grid_step=step, gridpoints=sum(len(g) for g in grids))
        limit, order = duration_model(levels)
        if (chosen.duration - limit) <= problem.tolerance * limit:
            break
    assert chosen is not None
    limit, order = duration_model(levels)
    chosen.stats.update(
        solve_time=time.perf_counter() - started,
        iterations=len(levels),
        objective_value=chosen.duration,
        solver_status="optimal",
        tolerance=problem.tolerance,
        converged_duration=limit,
        duration_error_estimate=max(chosen.duration - limit, 0.0) / limit,
        convergence_order=order,
        grid_converged=chosen.duration - limit <= problem.tolerance * limit,
        refinement=[{"mean_interval": h, "duration": t} for h, t in levels],
    )
    return chosen
