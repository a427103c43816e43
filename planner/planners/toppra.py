"""``toppra``: time-optimal motion along the path with TOPP-RA.

TOPP-RA's two passes are ``planner.planners.reachability``'s: the controllable sets in closed
form and the greedy forward pass, on the limits' coefficients of the whole grid at once. The
``toppra`` package solves the same problem (``planner.planners.toppra_reference``) with an LP
per gridpoint; it is the reference the tests hold both passes to, and the floor of the
benchmarks. The result (squared path speeds on the grid) is evaluated exactly by ``PathTiming``.

Grid: every waypoint is a gridpoint. Two coarse solves show how the duration converges with the
grid interval; the grid predicted to meet the requested ``tolerance`` is then solved once, with
the limits tightened by the predicted rise between its gridpoints (``toppra_on_path``). The
tolerance is judged by ``duration_model``, on each grid's duration under the problem's own
limits.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import Infeasible, SolverFailed, SolverTimeout, StartTooFast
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
    subdivided,
    uniform_grid,
)
from planner.planners.reachability import controllable_sets, forward_pass, u_bound_rows
from planner.planners.start_grid import StartRefinement, refined_grid, start_refinement
from planner.planners.start_paths import on_start_paths
from planner.problem import PlanProblem
from planner.tightening import solve_verified
from planner.trajectory import LIMIT_ROWS, Limits, Trajectory

__all__ = ["largest_start_speed", "plan_toppra", "solve_on_grids", "toppra_on_path"]

FloatArray = NDArray[np.float64]

TOLERANCE_SHARE = 0.5  # of the tolerance the predicted grid aims at (the rest: the estimate's own)
MARGIN_SAFETY = 2.0  # limits tightened by this times the predicted rise between gridpoints
MAX_REFINEMENTS = 3  # predicted grids solved at the most (the first nearly always suffices)
MIN_STEP = 1e-5  # [rad] the finest grid step
MAX_GROWTH = 8.0  # a predicted grid has at most this many times the intervals of the last one
GRID_SEARCH_ROUNDS = 6  # rescalings of the nominal step towards a mean interval
# [-] the convergence order fitted to three grids' durations: below ORDER_MIN they are not
# converging yet (the model is not trusted); TOPP-RA's is first order as the grid is refined
# (measured on 268 re-plans of benchmarks.replan, 2026-12-21: the local order between grids of
# 3e-4 to 4e-5 rad, p50 1.0, p10 0.8-1.0), and a faster one seen on coarser grids is taken as
# ORDER_MAX, for with it the error left was understated (152 of 268 estimates against 42)
ORDER_MIN, ORDER_MAX = 0.5, 1.0
SLACK = 1e-5  # [rad^2/s^2] tolerance of toppra's controllable sets on a boundary speed
# [-] how far (relative) a start speed^2 may lie above the controllable set of limits tightened
# for their rise between gridpoints (1e-5 to 1e-4 of a limit): a moving robot's start at its
# limit is taken, and the dense check against the true limits decides
START_SLACK = 1e-4
SPLIT_TOL = 1e-6  # [-] relative rise between gridpoints that split_where_exceeded leaves
SPLIT_ROUNDS = 12  # rounds of splitting at the most
# [-] each interval over SPLIT_TOL is cut into the number of equal parts its rise predicts (the
# rise shrinks with the square of the interval) for SPLIT_AIM, from 2 to MAX_SPLIT parts. Halving
# instead (2026-12-21, on 1,173 re-plans of benchmarks.replan): 142 grids split, 78 of them still
# over after the 12 rounds, each round 0.4-1 ms, the worst interval moving on to its neighbour as
# the solution's switch between the limits moved with every split
SPLIT_AIM = 0.25 * SPLIT_TOL
MAX_SPLIT = 16
# [-] from a moving start, a predicted rise above this splits the grid where the rise is instead
# of tightening the limits along the whole path: near a start the breakpoints of its spline
# (PathStart) can be closer than any step, and their intervals' rise does not shrink with it.
# Measured on 1,200 re-plans of benchmarks.replan (2026-12-21): predicted rises up to 160% on
# such intervals tightened every torque limit to 22% of itself and slowed a plan 2.03 times;
# splitting instead, no plan more than 7.2% slower than before, 169 more than 1% faster (mean
# -0.6%), for 7% more time on average
SPLIT_PREDICTED = 1e-2
# the torque-speed envelope: solves per piece, each linearised at the last one's speeds, at the
# most; they stop when one gains less than ENVELOPE_TOL (relative) in duration
ENVELOPE_ROUNDS = 4
ENVELOPE_TOL = 1e-4


def solve_piece(
    actuator_path: ActuatorPath, grid: FloatArray, limits: Limits, x0: float, x1: float
) -> PathTiming | None:
    """TOPP-RA on one piece; the squared path speeds, or None when no timing exists.

    Both passes are ``planner.planners.reachability``'s: the controllable sets in closed form
    (toppra's seidel LPs, solved exactly) and the greedy forward pass.
    """
    data = grid_data(actuator_path, grid)
    if limits.torque_speed is None:
        return _solve_rows(actuator_path, data, limits, x0, x1)
    # the envelope's rows are tangents of sqrt(x) at ``data.tangent``: first at the speeds of
    # the relaxation that keeps only its stall torque (and its top speed, in the velocity
    # limit), which allows at least what the envelope does; then at each solve's own speeds,
    # which the next therefore admits: each solve is feasible, and the next at least as fast
    relaxed = replace(limits, torque=limits.stall_torque, torque_speed=None)
    guide = _solve_rows(actuator_path, data, relaxed, x0, x1)
    if guide is None:
        return None
    data = replace(data, tangent=guide.x)
    timing = _solve_rows(actuator_path, data, limits, x0, x1)
    if timing is None:
        return None
    for _ in range(ENVELOPE_ROUNDS - 1):
        again = _solve_rows(actuator_path, replace(data, tangent=timing.x), limits, x0, x1)
        if again is None:
            break
        done = again.duration >= timing.duration * (1.0 - ENVELOPE_TOL)
        timing = again if again.duration < timing.duration else timing
        if done:
            break
        data = replace(data, tangent=timing.x)
    return timing


def _solve_rows(
    actuator_path: ActuatorPath, data: GridData, limits: Limits, x0: float, x1: float
) -> PathTiming | None:
    """Both passes on ``data``'s rows: the timing from x0 to x1, or None."""
    rows = u_bound_rows(data, limits)
    sets = controllable_sets(data, limits, x1, rows)
    if sets is None or not sets[0, 0] - SLACK <= x0 <= sets[0, 1] * (1 + START_SLACK) + SLACK:
        return None
    x = forward_pass(data, limits, sets, min(max(x0, sets[0, 0]), sets[0, 1]), rows)
    if x is None:
        return None
    x[0], x[-1] = x0, x1
    return PathTiming(actuator_path.piece, data.grid, x)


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
            raise _explain_failure(problem, k, grid, limits)
        timings.append(timing)
    return timings


def largest_start_speed(
    actuator_path: ActuatorPath, grid: FloatArray, limits: Limits, x1: float
) -> float:
    """The largest path speed [rad/s] at which the piece can be entered and still be followed
    within ``limits`` to its end speed sqrt(``x1``) (0 when none): its controllable set at 0."""
    data = grid_data(actuator_path, grid)
    sets = controllable_sets(data, limits, x1, u_bound_rows(data, limits))
    return 0.0 if sets is None else float(np.sqrt(max(sets[0, 1], 0.0)))


def _explain_failure(
    problem: PlanProblem, piece: int, grid: FloatArray, limits: Limits
) -> Infeasible:
    reason = static_torque_excess(problem, rest_only=False)
    if reason is not None:
        reason.message += ", and no motion along the path carries the platform through it"
        reason.args = (reason.message,)
        return reason
    if piece == 0 and problem.platform is not None and problem.platform.speed > 0.0:
        x1 = problem.boundary_speeds()[0][1]
        # on the problem's own limits: the solve's may be tightened for between-gridpoint rises
        fastest = largest_start_speed(problem.actuator_paths()[0], grid, problem.limits, x1)
        return StartTooFast(
            f"the start is too fast to follow the path within the limits: it leaves the start "
            f"pose at {problem.platform.speed:.6g} rad/s, the path can take at most "
            f"{fastest:.6g} rad/s there (a path method cannot brake off the path: use ruckig "
            "or collocation, which brake first, or a start.velocity at most that fast)",
            fastest,
        )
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


def grids_of(
    problem: PlanProblem, step: float, start: StartRefinement = StartRefinement()
) -> list[FloatArray]:
    """The grid of every path piece for a largest interval of ``step`` [rad], the first piece's
    refined near a moving start by ``start`` (``planner.planners.start_grid``)."""
    pieces = problem.geometry.pieces
    return [refined_grid(pieces[0], step, start)] + [uniform_grid(p, step) for p in pieces[1:]]


def mean_interval(grids: list[FloatArray]) -> float:
    """Path length per grid interval [rad], over every piece: the step the error follows."""
    return float(sum(g[-1] - g[0] for g in grids) / sum(len(g) - 1 for g in grids))


def grids_for_interval(
    problem: PlanProblem, target: float, coarser: StartRefinement = StartRefinement()
) -> tuple[float, float, list[FloatArray], StartRefinement]:
    """The largest nominal step [rad] whose grids' mean interval is at most ``target`` [rad],
    that mean interval, and the grids, refined near a moving start (``grids_of``,
    ``start_refinement``). Waypoints are gridpoints and short pieces keep MIN_INTERVALS, so the
    mean interval is below the nominal step; a few rescalings find it. The mean interval is the
    uniform grids': the refinement near a start stays, so the duration converges with the rest.
    The refinement's search starts from ``coarser``, a coarser grid's (``start_refinement``),
    and is returned too."""
    step = target
    grids = grids_of(problem, step)
    for _ in range(GRID_SEARCH_ROUNDS):
        mean = mean_interval(grids)
        if mean <= target * (1 + 1e-9):
            break
        step *= target / mean
        grids = grids_of(problem, step)
    start = start_refinement(problem, step, coarser)
    return step, mean_interval(grids), grids_of(problem, step, start), start


def between_gridpoint_excess(problem: PlanProblem, timings: list[PathTiming]) -> FloatArray:
    """How far each limited quantity exceeds its limit between gridpoints, relative, (5, 2).

    The discretisation imposes the limits at both ends of each interval only. On an interval
    every quantity is smooth, so where both ends sit at a limit the quantity overshoots it most
    near the midpoint, by an amount that shrinks with the square of the interval: evaluated
    there, once, for the whole grid. Rows LIMIT_ROWS: torque, velocity, acceleration, jerk
    (always 0), the torque-speed envelope's ratio.
    """
    excess = np.zeros((len(LIMIT_ROWS), 2))
    for apath, timing in zip(problem.actuator_paths(), timings, strict=True):
        for row, over in _midpoint_excess(problem, apath, timing):
            excess[row] = np.maximum(excess[row], over.max(axis=0))
    return excess


def _midpoint_excess(
    problem: PlanProblem, apath: ActuatorPath, timing: PathTiming
) -> list[tuple[int, FloatArray]]:
    """(row, relative excess (N, 2) at each interval's midpoint) of each limited quantity
    (``between_gridpoint_excess``' rows)."""
    limits = problem.limits
    grid, x, u = timing.grid, timing.x, timing.accelerations[:, None]
    mid = grid_data(apath, 0.5 * (grid[:-1] + grid[1:]))
    x_mid = (0.5 * (x[:-1] + x[1:]))[:, None]
    viscous = 0.0 if mid.d is None else mid.d * np.sqrt(x_mid)  # the drive's, linear in s_dot
    torque = mid.a * u + mid.b * x_mid + mid.c + viscous
    values = [
        (0, torque, limits.torque),
        (1, mid.dtheta * np.sqrt(x_mid), limits.velocity),
    ]
    if limits.torque_speed is not None:  # a ratio already
        ratio = limits.torque_speed.ratio(torque, mid.dtheta * np.sqrt(x_mid))
        values.append((4, ratio, (1.0, 1.0)))
    if limits.acceleration is not None:
        values.append((2, mid.dtheta * u + mid.ddtheta * x_mid, limits.acceleration))
    return [(row, np.abs(v) / np.asarray(b, dtype=float) - 1.0) for row, v, b in values]


def split_where_exceeded(problem: PlanProblem, grids: list[FloatArray]) -> list[FloatArray]:
    """``grids`` with every interval split where the time-optimal timing under the problem's
    own limits exceeds one at its midpoint by more than SPLIT_TOL, until none does (at most
    SPLIT_ROUNDS times): the limits then need tightening by no more than that. An interval is
    cut into as many equal parts as its rise predicts (``_split``).

    For a moving start: the margin for the rise between gridpoints tightens a limit along the
    whole path, by the worst interval's rise (6% on an actuator's torque on one random start
    whose speed the path takes with 2% to spare), and a start near its boundary is cut off;
    finer intervals where the rise is remove it where it is."""
    bounds = [np.full(len(g) - 1, np.inf) for g in grids]  # the rise each one was split at
    for _ in range(SPLIT_ROUNDS):
        problem.deadline.check("toppra's grid split where a limit is exceeded")
        timings = solve_on_grids(problem, grids, problem.limits)
        over = [
            np.max([e.max(axis=1) for _, e in _midpoint_excess(problem, apath, timing)], axis=0)
            for apath, timing in zip(problem.actuator_paths(), timings, strict=True)
        ]
        cut = [(o > SPLIT_TOL) & (o < b) for o, b in zip(over, bounds, strict=True)]
        if not any(c.any() for c in cut):
            break
        split = [_split(*args) for args in zip(grids, over, bounds, cut, strict=True)]
        grids, bounds = [g for g, _ in split], [b for _, b in split]
    return grids


def _split(
    grid: FloatArray, over: FloatArray, bound: FloatArray, cut: NDArray[np.bool_]
) -> tuple[FloatArray, FloatArray]:
    """``grid`` (N + 1,) [rad] with each interval where ``cut`` (N,) split into
    ceil(sqrt(over / SPLIT_AIM)) equal parts (2 to MAX_SPLIT; ``over`` (N,) its relative rise:
    that of a smooth quantity between two gridpoints shrinks with the square of the interval),
    and the rise each new interval's parent was split at (``bound`` where not cut). A part
    whose rise is not below its parent's is not split again (``split_where_exceeded``): there
    the rise does not come from the interval's length (measured on a re-plan, 2026-12-21: a
    rise 5e11 times the limit, 16 times more with each split, 1 million gridpoints in 7 rounds)."""
    wanted = np.ceil(np.sqrt(np.maximum(over, 0.0) / SPLIT_AIM))
    parts = np.where(cut, np.clip(wanted, 2, MAX_SPLIT), 1).astype(int)
    return subdivided(grid, parts), np.repeat(np.where(cut, over, bound), parts)


def _on(problem: PlanProblem, grids: list[FloatArray]) -> Callable[[Limits], Trajectory]:
    """The solve ``solve_verified`` calls: the trajectory on ``grids`` under the limits given."""

    def solve(limits: Limits) -> Trajectory:
        return assemble(problem, solve_on_grids(problem, grids, limits), "toppra", {})

    return solve


def _split_may_help(problem: PlanProblem, error: Infeasible | SolverFailed) -> bool:
    """Whether a plan from a moving start that failed on a predicted grid may be the grid's
    failure, which ``split_where_exceeded`` removes: the start cut off by limits tightened along
    the whole path for a rise between two gridpoints (Infeasible, or a tightened round's
    SolverFailed, naming start.velocity), or tightenings that did not converge (SolverFailed
    naming limits). Measured on 1,200 re-plans of benchmarks.replan: 4 failed so, on paths whose
    first waypoint, 2e-3 rad from the start, bends the platform's velocity round within one
    interval (torque 2.4 times its limit there)."""
    if problem.platform is None or isinstance(error, SolverTimeout):
        return False
    return error.field == "start.velocity" or (
        isinstance(error, SolverFailed) and error.field == "limits"
    )


@dataclass(frozen=True)
class DurationModel:
    """The grid limit of the duration, T(h) = T* + c h^p, fitted to the last three grids.

    ``limit`` T* [s] and ``order`` p; ``trusted``: the three durations fall as the interval
    does, at an order of at least ORDER_MIN (taken as at most ORDER_MAX), so the fit describes
    how they converge. Otherwise (fewer than three, durations that rise or stall, an order
    below ORDER_MIN: grids still too coarse for their convergence to show) T* is the
    extrapolation of the last two at TOPP-RA's first order, on the size of their difference:
    an estimate, never a claim that the tolerance is met.
    """

    limit: float
    order: float
    trusted: bool


def duration_model(levels: list[tuple[float, float]]) -> DurationModel:
    """The ``DurationModel`` of ``levels``: (mean interval [rad], duration [s]) of the grids
    solved with the problem's own limits, coarsest first (the order solved for from the last
    three; steps need not halve)."""
    (h1, t1), (h2, t2) = levels[-2:] if len(levels) > 1 else (levels[-1], levels[-1])
    first_order = t2 - abs(t1 - t2) * h2 / (h1 - h2) if h1 > h2 else t2
    fallback = DurationModel(first_order, 1.0, False)
    if len(levels) < 3:
        return fallback
    (h0, t0), (h1, t1), (h2, t2) = levels[-3:]
    d01, d12 = t0 - t1, t1 - t2
    if not (d01 > 0 and d12 > 0 and h0 > h1 > h2):
        return fallback

    def mismatch(p: float) -> float:
        return d01 / d12 - (h0**p - h1**p) / (h1**p - h2**p)

    lo, hi = ORDER_MIN, ORDER_MAX
    if mismatch(lo) < 0:  # slower than ORDER_MIN: not converging yet
        return fallback
    if mismatch(hi) >= 0:  # as fast as ORDER_MAX or faster
        lo = hi
    for _ in range(60 if lo < hi else 0):  # mismatch falls as the order rises
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mismatch(mid) > 0 else (lo, mid)
    order = 0.5 * (lo + hi)
    c = d12 / (h1**order - h2**order)
    return DurationModel(t2 - c * h2**order, order, True)


def next_step(levels: list[tuple[float, float]], tolerance: float) -> float:
    """The largest step [rad] whose duration is predicted within TOLERANCE_SHARE * tolerance of
    the grid limit, from the convergence seen in ``levels`` (step, duration), coarsest first."""
    h1, (h2, t2) = levels[-2][0], levels[-1]
    if not h2 < h1:
        return 0.5 * h2  # no convergence seen between two equal grids: halve
    model = duration_model(levels)
    error = max(t2 - model.limit, 0.0)
    if error <= TOLERANCE_SHARE * tolerance * model.limit:
        return h2
    return h2 * (TOLERANCE_SHARE * tolerance * model.limit / error) ** (1.0 / model.order)


def _nominal_duration(problem: PlanProblem, grids: list[FloatArray], chosen: Trajectory) -> float:
    """The duration [s] on ``grids`` under the problem's own limits: ``chosen``'s where it was
    solved under them, else solved again (the grids' data is already computed: one pass
    each). A tightened solve is slower by its margin, which shrinks with the grid on its own;
    the convergence model takes the grid's own durations (``duration_model``)."""
    own = np.all(np.asarray(chosen.stats.get("limit_scale", 1.0)) == 1.0)
    if own and chosen.stats.get("fallback") is None:
        return chosen.duration
    try:
        return sum(t.duration for t in solve_on_grids(problem, grids, problem.limits))
    except (Infeasible, SolverFailed):  # not seen: the problem's own limits are the looser
        return chosen.duration


def _converged(model: DurationModel, chosen: Trajectory, tolerance: float) -> bool:
    """Whether ``chosen``'s duration, its margins included, is within ``tolerance`` (relative)
    of the grid limit, by a model that describes the convergence (``DurationModel.trusted``)."""
    return model.trusted and chosen.duration - model.limit <= tolerance * model.limit


def plan_toppra(problem: PlanProblem) -> Trajectory:
    """``toppra_on_path``, from a moving start on the first of the paths that leave it which
    takes its speed (``planner.planners.start_paths``)."""
    return on_start_paths(problem, toppra_on_path)


def toppra_on_path(problem: PlanProblem) -> Trajectory:
    """The time-optimal trajectory along ``problem.geometry``, within ``problem.tolerance`` of the
    grid limit of its duration, verified against its limits.

    Each thing once: two coarse solves (GRID_STEP and half of it) show how the duration
    converges; the grid predicted to meet the tolerance is solved once, with the limits
    tightened by the predicted rise between its gridpoints (``between_gridpoint_excess`` on the
    finer coarse grid, scaled by the square of the step); that solution is verified once, densely.
    Only if it still exceeds a limit is it tightened and solved again (``solve_verified``), and
    only if the durations then say the tolerance is missed, or do not yet show how they
    converge (``DurationModel.trusted``; each grid's under the problem's own limits,
    ``_nominal_duration``), is a finer grid solved. The finest verified solution is the one
    returned. ``stats`` report the estimate. From a moving
    start a grid is split where the rise is instead (``split_where_exceeded``), without the
    tightening, where the predicted rise exceeds SPLIT_PREDICTED, where the tightened solve
    cuts the start off, or where its tightenings do not converge (``_split_may_help``).
    """
    check_rest_points(problem)
    deadline = problem.deadline
    started = time.perf_counter()
    levels: list[tuple[float, float]] = []  # (mean interval [rad], duration [s])
    timings: list[PathTiming] = []
    coarse = GRID_STEP
    start = StartRefinement()  # near a moving start, the last grid's (start_grid)
    for target in (GRID_STEP, GRID_STEP / 2):
        deadline.check("toppra's coarse grids")
        # the second level halves the mean interval, whatever short pieces do to the step
        target = min(target, 0.5 * coarse) if levels else target
        _, coarse, grids, start = grids_for_interval(problem, target, start)
        timings = solve_on_grids(problem, grids, problem.limits)
        levels.append((coarse, sum(t.duration for t in timings)))
    excess = between_gridpoint_excess(problem, timings)
    chosen: Trajectory | None = None
    model = duration_model(levels)
    for _ in range(MAX_REFINEMENTS):
        target = max(next_step(levels, problem.tolerance), levels[-1][0] / MAX_GROWTH, MIN_STEP)
        if not model.trusted:  # a finer grid, until the convergence shows
            target = min(target, 0.5 * levels[-1][0])
        if chosen is not None and target >= levels[-1][0] * (1 - 1e-9):
            break
        step, interval, grids, start = grids_for_interval(problem, target, start)
        predicted = excess * (interval / coarse) ** 2
        factors: FloatArray | None = 1.0 / (1.0 + MARGIN_SAFETY * predicted)
        if problem.platform is not None and predicted.max() > SPLIT_PREDICTED:
            grids, factors = split_where_exceeded(problem, grids), None

        try:
            chosen = solve_verified(
                problem, _on(problem, grids), "toppra", factors, slowed_uniformly(problem)
            )
        except (Infeasible, SolverFailed) as error:
            if not _split_may_help(problem, error):
                raise
            grids = split_where_exceeded(problem, grids)
            chosen = solve_verified(
                problem, _on(problem, grids), "toppra", None, slowed_uniformly(problem)
            )
        levels.append((interval, _nominal_duration(problem, grids, chosen)))
        chosen.stats.update(grid_step=step, gridpoints=sum(len(g) for g in grids))
        model = duration_model(levels)
        if _converged(model, chosen, problem.tolerance):
            break
    assert chosen is not None
    chosen.stats.update(
        solve_time=time.perf_counter() - started,
        iterations=len(levels),
        objective_value=chosen.duration,
        solver_status="optimal",
        tolerance=problem.tolerance,
        converged_duration=model.limit,
        duration_error_estimate=max(chosen.duration - model.limit, 0.0) / model.limit,
        convergence_order=model.order,
        grid_converged=_converged(model, chosen, problem.tolerance),
        refinement=[{"mean_interval": h, "duration": t} for h, t in levels],
    )
    return chosen
