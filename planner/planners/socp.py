"""``socp``: the path problem in the convex form of Verscheure et al. (2009), solved by Clarabel.

Variables per path piece on a grid of N + 1 points: ``b_i = s_dot^2`` (N + 1), ``a_i = s_ddot``
(N, constant on each interval), ``c_i <= sqrt(b_i)`` (second-order cone ``c_i^2 <= b_i``),
``d_i >= 1 / (c_i + c_{i+1})`` (cone), so that ``sum 2 (s_{i+1} - s_i) d_i`` bounds the duration
from above and is tight at the optimum. Limits are linear in (a, b) and imposed at both ends of
each interval with the interval's a, exactly as the ``toppra`` planner does, so on the same grid
the two must find the same time: that agreement is our optimality certificate.

Clarabel's time grows with the program's rows, and most limit rows have room to spare at the
optimum (at most one side of each torque limit binds). For ``time``, toppra's solution on the
same grid is at hand: rows with more than KEEP_BAND of their limit to spare there are left out,
and any the solution then breaks are added back before solving again. On the eq. 30 circle 40%
of the rows remain and a second solve is not needed; the answer is the full program's all the
same (the optimum of a relaxation that meets every row is optimal).

Objectives:
- ``time``: minimise the duration.
- ``time_effort``: duration plus ``effort_weight`` [1/(N^2 m^2)] times the integral of |tau|^2 dt,
  with ``e_i >= |tau_mid|^2 / c_mid`` on each interval (rotated cone), tau_mid and c_mid being
  the interval's mean torque and mean sqrt(b).
- ``peak_torque``: for a given ``duration``, minimise ``p`` with ``|tau_i| <= p torque_i`` (the
  largest torque relative to its limit, so the plain largest |tau| when both limits are equal).
  The duration bound is convex only as "at most": the timing found is rescaled uniformly to
  take exactly the duration (a slow-down where gravity alone sets the peak and the solver
  returned a faster timing, or a speed-up of the order of the solver's tolerance).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field, replace
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from planner.errors import Infeasible, InvalidInput, SolverFailed, SolverTimeout
from planner.path_timing import PathTiming
from planner.planners.path_problem import (
    GridData,
    assemble,
    check_rest_points,
    grid_data,
    slowed_uniformly,
    stretched_to,
    timings_of,
    uniform_grid,
)
from planner.planners.toppra import plan_toppra
from planner.problem import Deadline, PlanProblem, solve_verified, validate_objective
from planner.trajectory import Limits, Trajectory

__all__ = ["plan_socp", "solve_socp"]

FloatArray = NDArray[np.float64]
Entry = tuple[NDArray[Any], NDArray[Any], FloatArray]  # (row, column, value) of sparse entries

CLARABEL_TOLERANCE = 1e-7  # Clarabel's gap and feasibility tolerances
RETRY_TOLERANCE = 1e-6  # the same, for the last attempt
# Clarabel's settings, tried in turn until one solves (tolerance, iterative refinement):
# - 1e-7 instead of Clarabel's 1e-8: 30 interior-point iterations instead of 45 on the eq. 30
#   circle, the duration unchanged to 1e-8 relative, far inside any tolerance a plan asks for
#   and the toppra certificate's 1e-4;
# - iterative refinement off first: it doubles the cost of each iteration (eq. 30: 65 ms
#   against 120 ms of CPU) and moves the duration by 1e-6 relative;
# - with it, then at 1e-6: the paper's eq. 29 at rest and 6 of 1,000 random requests stopped
#   with InsufficientProgress at 1e-7 and solve at 1e-6 (eq. 29: 55 iterations, the duration
#   within 7e-7 of toppra's).
ATTEMPTS = ((CLARABEL_TOLERANCE, False), (CLARABEL_TOLERANCE, True), (RETRY_TOLERANCE, True))
SOLVED = (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved)


@dataclass
class _ConeProgram:
    """Rows of ``A x + s = b`` grouped by cone, assembled into Clarabel's sparse form."""

    n_vars: int
    rows: list[sp.coo_matrix] = field(default_factory=list)
    rhs: list[FloatArray] = field(default_factory=list)
    cones: list[object] = field(default_factory=list)

    def add(
        self,
        entries: list[Entry],
        rhs: FloatArray,
        cones: list[object],
    ) -> None:
        """Append rows; ``entries`` are (row, column, value) index arrays within this block."""
        r = np.concatenate([e[0] for e in entries]) if entries else np.zeros(0, int)
        c = np.concatenate([e[1] for e in entries]) if entries else np.zeros(0, int)
        v = np.concatenate([e[2] for e in entries]) if entries else np.zeros(0)
        self.rows.append(sp.coo_matrix((v, (r, c)), shape=(len(rhs), self.n_vars)))
        self.rhs.append(np.asarray(rhs, dtype=float))
        self.cones.extend(cones)

    def matrices(self) -> tuple[sp.csc_matrix, FloatArray]:
        return sp.vstack(self.rows).tocsc(), np.concatenate(self.rhs)


def _entry(rows: ArrayLike, cols: ArrayLike, vals: ArrayLike) -> Entry:
    rows, cols = np.asarray(rows), np.asarray(cols)
    return rows, cols, np.broadcast_to(np.asarray(vals, dtype=float), rows.shape).copy()


@dataclass(frozen=True)
class _Layout:
    """Column indices of one piece's variables."""

    b: NDArray[np.int64]
    a: NDArray[np.int64]
    c: NDArray[np.int64]
    d: NDArray[np.int64]
    e: NDArray[np.int64] | None
    wb: FloatArray  # b_i = wb_i * (column b_i): the squared path speed's scale, (N + 1,)

    @property
    def wc(self) -> FloatArray:
        """Scale of the c columns: c_i = wc_i * (column c_i), wc = sqrt(wb)."""
        return np.sqrt(self.wb)


KEEP_BAND = 0.5  # rows with more than this share of their limit to spare at the reference: left out
SCREEN_VIOLATION = 1e-6  # a left-out row broken by more than this share of its limit is added back
SCREEN_ROUNDS = 2  # solves with rows left out at the most; then one with every row


@dataclass(frozen=True)
class _LimitRows:
    """Linear limit rows ``sum_k vals[r, k] x[cols[r, k]] <= rhs[r]``, R rows of K terms."""

    cols: NDArray[np.int64]  # (R, K) columns
    vals: FloatArray  # (R, K) coefficients
    rhs: FloatArray  # (R,)
    bound: FloatArray  # (R,) > 0, the size of each row's limit: the scale of its slack

    @staticmethod
    def stack(parts: list[_LimitRows]) -> _LimitRows:
        """The rows of every part, in order, padded to the widest part with zero terms."""
        width = max(part.cols.shape[1] for part in parts)

        def padded(array: NDArray[Any], part: _LimitRows) -> NDArray[Any]:
            return np.pad(array, ((0, 0), (0, width - part.cols.shape[1])))

        return _LimitRows(
            np.concatenate([padded(part.cols, part) for part in parts]),
            np.concatenate([padded(part.vals, part) for part in parts]),
            np.concatenate([part.rhs for part in parts]),
            np.concatenate([part.bound for part in parts]),
        )

    def slack(self, x: FloatArray) -> FloatArray:
        """(rhs - row value) / bound at the point x of the columns, (R,): < 0 where broken."""
        return (self.rhs - np.sum(self.vals * x[self.cols], axis=1)) / self.bound

    def entries(self, keep: NDArray[np.bool_]) -> Entry:
        """The kept rows as sparse entries, numbered 0 .. keep.sum() - 1 in order."""
        cols, vals = self.cols[keep], self.vals[keep]
        rows = np.repeat(np.arange(len(cols)), cols.shape[1])
        return rows, cols.ravel(), vals.ravel()


RAMP_FRACTION = 1 / 8  # of a piece's length over which b is expected to grow from a rest end


def _speed_scale(gd: GridData, limits: Limits, x0: float, x1: float) -> FloatArray:
    """A scale for b at each gridpoint: the typical velocity bound, ramped down linearly to a
    rest end, where b grows from 0 as 2 s_ddot s. Interior-point accuracy is relative to the
    variables' scale, and without this the small b next to a rest end (whose intervals take the
    longest) come out a few percent low on fine grids: 0.1% of the duration on eq. 29."""
    bound = gd.max_x(limits)
    finite = bound[np.isfinite(bound)]
    cap = float(np.median(finite)) if finite.size else 1.0
    s, length = gd.grid, gd.grid[-1]
    dist = np.full(len(s), np.inf)
    if x0 == 0.0:
        dist = np.minimum(dist, s)
    if x1 == 0.0:
        dist = np.minimum(dist, length - s)
    floor = 0.5 * float(np.min(np.diff(s)))
    return cap * np.clip((dist + floor) / (RAMP_FRACTION * length), 0.0, 1.0)


def solve_socp(
    problem: PlanProblem,
    grids: list[FloatArray],
    limits: Limits,
    objective: str,
    duration: float | None,
    deadline: Deadline,
    reference: list[PathTiming] | None = None,
) -> tuple[list[PathTiming], dict[str, object]]:
    """Solve the SOCP for ``objective`` on ``grids`` (one per path piece) under ``limits``.

    ``reference``: timings on the same grids near the optimum (toppra's, for ``time``). Limit
    rows with more than KEEP_BAND of their limit to spare there are left out of the program;
    those the solution then breaks are added back and the program solved again, so the answer
    is the full program's (a relaxation whose optimum is feasible is optimal).
    """
    data = [grid_data(ap, g) for ap, g in zip(problem.actuator_paths(), grids, strict=True)]
    with_effort = objective == "time_effort"
    layouts, n = [], 0
    for g in grids:
        points = len(g)
        b, a, c, d = (
            np.arange(k) + n + off
            for k, off in [
                (points, 0),
                (points - 1, points),
                (points, 2 * points - 1),
                (points - 1, 3 * points - 1),
            ]
        )
        n += 4 * points - 2
        e = None
        if with_effort:
            e = np.arange(points - 1) + n
            n += points - 1
        layouts.append(_Layout(b, a, c, d, e, np.ones(points)))
    peak = n if objective == "peak_torque" else None
    n += peak is not None
    cones = _ConeProgram(n)
    q = np.zeros(n)
    speeds = problem.boundary_speeds()
    layouts = [
        replace(layout, wb=_speed_scale(gd, limits, x0, x1))
        for layout, gd, (x0, x1) in zip(layouts, data, speeds, strict=True)
    ]
    rows: list[_LimitRows] = []
    for layout, gd, (x0, x1) in zip(layouts, data, speeds, strict=True):
        delta = np.diff(gd.grid)
        _add_cones(cones, layout, gd, delta, x0, x1)
        rows += _limit_rows(layout, gd, limits, peak)
        if objective != "peak_torque":
            q[layout.d] += 2.0 * delta
        if layout.e is not None:
            q[layout.e] += problem.effort_weight * delta
    if peak is not None:
        assert duration is not None
        cols = np.concatenate([layout.d for layout in layouts])
        vals = np.concatenate([2.0 * np.diff(gd.grid) for gd in data])
        cones.add(
            [_entry(np.zeros(len(cols), int), cols, vals)],
            np.array([duration]),
            [clarabel.NonnegativeConeT(1)],
        )
        q[peak] = 1.0
    limit_rows = _LimitRows.stack(rows)
    keep = np.ones(len(limit_rows.rhs), dtype=bool)
    if reference is not None:
        keep = limit_rows.slack(_columns(n, layouts, reference)) <= KEEP_BAND
    for screen_round in itertools.count(1):
        solution, settings = _solve(cones, limit_rows, keep, q, deadline)
        x = np.asarray(solution.x)
        if keep.all() or solution.status == clarabel.SolverStatus.MaxTime:
            break
        if solution.status in SOLVED:
            slack = limit_rows.slack(x)
            if not np.any(~keep & (slack < -SCREEN_VIOLATION)):
                break
            keep |= slack <= KEEP_BAND
        if solution.status not in SOLVED or screen_round >= SCREEN_ROUNDS:
            keep[:] = True  # the relaxation did not solve, or too many rounds: every row
    status = solution.status
    if status == clarabel.SolverStatus.PrimalInfeasible:
        raise Infeasible("no timing of this path meets the limits", field="limits")
    if status == clarabel.SolverStatus.MaxTime:
        raise SolverTimeout(
            f"Clarabel ran out of its time budget ({settings.time_limit:.3g} s)", field="time_limit"
        )
    if status not in SOLVED:
        raise SolverFailed(f"Clarabel ended with status {status}", field="method")
    timings = []
    for ap, g, layout, (x0, x1) in zip(
        problem.actuator_paths(), grids, layouts, speeds, strict=True
    ):
        b = np.maximum(layout.wb * x[layout.b], 0.0)
        b[0], b[-1] = x0, x1  # exact, not to the solver's tolerance
        timings.append(PathTiming(ap.piece, g, b))
    stats: dict[str, object] = {
        "iterations": int(solution.iterations),
        "objective_value": float(solution.obj_val),
        "solver_status": str(status),
        "clarabel_solve_time": float(solution.solve_time),
        "limit_rows": [int(keep.sum()), len(keep)],
        "screen_rounds": screen_round,
    }
    if peak is not None:
        stats["peak_torque_ratio"] = float(x[peak])
    return timings, stats


def _columns(n: int, layouts: list[_Layout], timings: list[PathTiming]) -> FloatArray:
    """``timings`` as a point of the program's columns (n,): b and a; the others 0."""
    x = np.zeros(n)
    for layout, timing in zip(layouts, timings, strict=True):
        x[layout.b] = timing.x / layout.wb
        x[layout.a] = timing.accelerations
    return x


def _solve(
    cones: _ConeProgram,
    limit_rows: _LimitRows,
    keep: NDArray[np.bool_],
    q: FloatArray,
    deadline: Deadline,
) -> tuple[Any, Any]:
    """Clarabel on the cone rows and the kept limit rows, in turn with the settings of ATTEMPTS
    until one solves (or the time is up)."""
    program = _ConeProgram(cones.n_vars, list(cones.rows), list(cones.rhs), list(cones.cones))
    program.add(
        [limit_rows.entries(keep)],
        limit_rows.rhs[keep],
        [clarabel.NonnegativeConeT(int(keep.sum()))],
    )
    a_mat, b_vec = program.matrices()
    n = cones.n_vars
    for tolerance, refine in ATTEMPTS:
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = tolerance
        settings.iterative_refinement_enable = refine
        settings.time_limit = max(deadline.remaining(), 1e-3)
        solution = clarabel.DefaultSolver(
            sp.csc_matrix((n, n)), q, a_mat, b_vec, program.cones, settings
        ).solve()
        if solution.status in (*SOLVED, clarabel.SolverStatus.MaxTime):
            break
    return solution, settings


def _add_cones(
    program: _ConeProgram,
    lay: _Layout,
    gd: GridData,
    delta: FloatArray,
    x0: float,
    x1: float,
) -> None:
    """One piece's rows other than its limits: the path's kinematics, the boundary speeds and
    the cones."""
    big_n = len(delta)
    i = np.arange(big_n)
    # b_{i+1} - b_i - 2 delta_i a_i = 0, b_0 = x0, b_N = x1
    program.add(
        [
            _entry(i, lay.b[i + 1], 1.0 * lay.wb[i + 1]),
            _entry(i, lay.b[i], -1.0 * lay.wb[i]),
            _entry(i, lay.a, -2.0 * delta),
            _entry(np.array([big_n, big_n + 1]), lay.b[[0, -1]], lay.wb[[0, -1]]),
        ],
        np.concatenate([np.zeros(big_n), [x0, x1]]),
        [clarabel.ZeroConeT(big_n + 2)],
    )
    # c_i^2 <= b_i:  (b_i + 1, 2 c_i, b_i - 1) in SOC(3), in the scaled columns (wc^2 = wb).
    # No c_i >= 0: a negative c_i only tightens the cones below, so the optimum never has one.
    points = big_n + 1
    k = np.arange(points)
    program.add(
        [
            _entry(3 * k, lay.b, -1.0),
            _entry(3 * k + 1, lay.c, -2.0),
            _entry(3 * k + 2, lay.b, -1.0),
        ],
        np.tile([1.0, 0.0, -1.0], points),
        [clarabel.SecondOrderConeT(3)] * points,
    )
    # d_i (c_i + c_{i+1}) >= 1:  (c_i + c_{i+1} + d_i, 2, c_i + c_{i+1} - d_i) in SOC(3)
    program.add(
        [
            _entry(3 * i, lay.c[i], -1.0 * lay.wc[i]),
            _entry(3 * i, lay.c[i + 1], -1.0 * lay.wc[i + 1]),
            _entry(3 * i, lay.d, -1.0),
            _entry(3 * i + 2, lay.c[i], -1.0 * lay.wc[i]),
            _entry(3 * i + 2, lay.c[i + 1], -1.0 * lay.wc[i + 1]),
            _entry(3 * i + 2, lay.d, 1.0),
        ],
        np.tile([0.0, 2.0, 0.0], big_n),
        [clarabel.SecondOrderConeT(3)] * big_n,
    )
    if lay.e is not None:
        # |tau_mid|^2 <= e_i c_mid:  (e + c_mid, 2 tau_mid, e - c_mid) in SOC(4)
        entries = [
            _entry(4 * i, lay.e, -1.0),
            _entry(4 * i, lay.c[i], -0.5 * lay.wc[i]),
            _entry(4 * i, lay.c[i + 1], -0.5 * lay.wc[i + 1]),
            _entry(4 * i + 3, lay.e, -1.0),
            _entry(4 * i + 3, lay.c[i], 0.5 * lay.wc[i]),
            _entry(4 * i + 3, lay.c[i + 1], 0.5 * lay.wc[i + 1]),
        ]
        cone_rhs = np.zeros((big_n, 4))
        for r in range(2):
            rows = (
                4 * i + 1 + r
            )  # 2 tau_mid = (A_i + A_i+1) a + B_i b_i + B_i+1 b_i+1 + C_i + C_i+1
            entries += [
                _entry(rows, lay.a, -(gd.a[i, r] + gd.a[i + 1, r])),
                _entry(rows, lay.b[i], (-gd.b[i, r]) * lay.wb[i]),
                _entry(rows, lay.b[i + 1], (-gd.b[i + 1, r]) * lay.wb[i + 1]),
            ]
            cone_rhs[:, 1 + r] = gd.c[i, r] + gd.c[i + 1, r]
        program.add(entries, cone_rhs.ravel(), [clarabel.SecondOrderConeT(4)] * big_n)


def _limit_rows(lay: _Layout, gd: GridData, limits: Limits, peak: int | None) -> list[_LimitRows]:
    """One piece's linear limits, at both ends of each interval with the interval's a:
    ``sign (k_a a_i + k_b b_j + k_c) <= bound`` (times p for peak_torque), and ``b_i <= max_x_i``
    where the path moves an actuator."""
    big_n = len(gd.grid) - 1
    i = np.arange(big_n)
    groups = [(gd.a, gd.b, gd.c, np.asarray(limits.torque, dtype=float), peak)]
    if limits.acceleration is not None:
        groups.append(
            (
                gd.dtheta,
                gd.ddtheta,
                np.zeros_like(gd.c),
                np.asarray(limits.acceleration, dtype=float),
                None,
            )
        )
    found = []
    for ka, kb, kc, bound, p in groups:
        for end in (0, 1):
            j = i + end
            for r in range(2):
                for sign in (1.0, -1.0):
                    cols = [lay.a, lay.b[j]]
                    vals = [sign * ka[j, r], sign * kb[j, r] * lay.wb[j]]
                    rhs = bound[r] - sign * kc[j, r]
                    if p is not None:
                        cols.append(np.full(big_n, p))
                        vals.append(np.full(big_n, -bound[r]))
                        rhs = -sign * kc[j, r]
                    found.append(
                        _LimitRows(
                            np.stack(cols, axis=1),
                            np.stack(vals, axis=1),
                            rhs,
                            np.full(big_n, bound[r]),
                        )
                    )
    max_x = gd.max_x(limits)
    finite = np.flatnonzero(np.isfinite(max_x))
    found.append(
        _LimitRows(
            lay.b[finite, None],
            lay.wb[finite, None],
            max_x[finite],
            np.maximum(max_x[finite], 1e-300),
        )
    )
    return found


def plan_socp(problem: PlanProblem) -> Trajectory:
    """The ``socp`` plan of ``problem``, on the grid that the ``toppra`` planner chooses.

    ``stats["certificate"]`` compares the two methods' minimum times on that grid.
    """
    validate_objective(problem.objective, "socp")
    if problem.objective == "peak_torque" and problem.duration is None:
        raise InvalidInput("objective 'peak_torque' needs a duration [s]", field="duration")
    if problem.objective == "time_effort" and not problem.effort_weight > 0:
        raise InvalidInput(
            f"objective 'time_effort' needs effort_weight > 0, got {problem.effort_weight}",
            field="effort_weight",
        )
    check_rest_points(problem)
    started = time.perf_counter()
    deadline = Deadline(problem.time_limit)
    reference = plan_toppra(replace(problem, objective="time", time_limit=deadline.remaining()))
    step = float(reference.stats["grid_step"])
    near = timings_of(reference)  # on the grids toppra solved, near the optimum of "time"
    grids = (
        [timing.grid for timing in near]
        if near is not None
        else [uniform_grid(piece, step) for piece in problem.path.pieces]
    )
    scale = np.asarray(reference.stats["limit_scale"])
    toppra_limits = problem.limits.scaled(scale)
    if problem.objective == "peak_torque":
        assert problem.duration is not None
        if problem.duration < reference.duration * (1 - 1e-9):
            raise Infeasible(
                "no timing of this path fits in the requested duration of "
                f"{problem.duration:.6g} s under these limits: the shortest is "
                f"{reference.duration:.6g} s (toppra)",
                field="duration",
            )

    try:
        same_grid, same_stats = solve_socp(
            problem, grids, toppra_limits, "time", None, deadline, near
        )
    except SolverFailed as error:
        return _fallback(problem, reference, error, started)
    socp_time = sum(t.duration for t in same_grid)
    certificate = {
        "toppra_duration": reference.duration,
        "socp_duration": socp_time,
        "relative_gap": (reference.duration - socp_time) / socp_time,
        "gridpoints": sum(len(g) for g in grids),
    }

    def solve(limits: Limits) -> Trajectory:
        if problem.objective == "time" and limits == toppra_limits:
            timings, stats = same_grid, same_stats  # the certificate's solve: the same program
        else:
            screen_by = near if problem.objective == "time" else None  # still near, tightened
            timings, stats = solve_socp(
                problem, grids, limits, problem.objective, problem.duration, deadline, screen_by
            )
        if problem.objective == "peak_torque":
            timings = stretched_to(timings, float(problem.duration or 0.0))
        return assemble(problem, timings, "socp", stats)

    try:
        trajectory = solve_verified(
            problem, solve, "socp", deadline, scale, slowed_uniformly(problem)
        )
    except SolverFailed as error:
        return _fallback(problem, reference, error, started)
    if (
        problem.objective == "peak_torque"
        and trajectory.stats.get("peak_torque_ratio", 0.0) > 1.0 + 1e-6
    ):
        raise Infeasible(
            f"no timing of this path fits in {problem.duration:.6g} s under the torque limits "
            f"{list(problem.limits.torque)} N m: the smallest peak is "
            f"{trajectory.stats['peak_torque_ratio']:.4g} times the limit",
            field="duration",
        )
    trajectory.stats.update(
        solve_time=time.perf_counter() - started,
        gridpoints=certificate["gridpoints"],
        certificate=certificate,
        grid_step=step,
    )
    return trajectory


def _fallback(
    problem: PlanProblem, reference: Trajectory, error: SolverFailed, started: float
) -> Trajectory:
    """What a feasible request gets when Clarabel fails (InsufficientProgress, seen on 3 of
    1,000 random requests): the verified toppra plan of the same path and grid (time, and a
    feasible if not optimal answer to time_effort), or that plan slowed uniformly to the
    duration (peak_torque; slowing keeps the torque limits), with ``stats["fallback"]``."""
    stats = {
        **reference.stats,
        "fallback": "toppra",
        "fallback_reason": error.message,
        "certificate": None,
        "solve_time": time.perf_counter() - started,
    }
    if problem.objective != "peak_torque":
        return replace(reference, method="socp", objective=problem.objective, stats=stats)
    timings = timings_of(reference)
    if timings is None:
        raise error
    slowed = assemble(problem, stretched_to(timings, float(problem.duration or 0.0)), "socp", stats)
    check = slowed.verify(problem.limits)
    if not check.ok:
        raise error
    slowed.stats["fallback"] = "toppra_slowed"
    return replace(slowed, verification=check)
