"""The cone program of a path's timing assembled and solved by Clarabel (``solve_socp``).

Clarabel's time grows with the program's rows, and most limit rows have room to spare at the
optimum (at most one side of each torque limit binds). For ``time``, toppra's solution on the
same grid is at hand: rows with more than KEEP_BAND of their limit to spare there are left out,
and any the solution then breaks are added back before solving again. On the eq. 30 circle 40%
of the rows remain and a second solve is not needed; the answer is the full program's all the
same (the optimum of a relaxation that meets every row is optimal).
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.errors import Infeasible, SolverFailed, SolverTimeout
from planner.path_timing import PathTiming
from planner.planners.path_problem import GridData, grid_data
from planner.planners.socp.limit_rows import _limit_rows, _LimitRows
from planner.planners.socp.program import _add_cones, _ConeProgram, _entry, _Layout, _layouts
from planner.problem import PlanProblem
from planner.trajectory import Limits

__all__ = [
    "ATTEMPTS",
    "CLARABEL_TOLERANCE",
    "KEEP_BAND",
    "RETRY_TOLERANCE",
    "SCREEN_ROUNDS",
    "SCREEN_VIOLATION",
    "SOLVED",
    "solve_socp",
]

FloatArray = NDArray[np.float64]

CLARABEL_TOLERANCE = 1e-7  # Clarabel's gap and feasibility tolerances
RETRY_TOLERANCE = 1e-6  # the same, for the last attempt
# Clarabel's settings, tried in turn until one solves (tolerance, iterative refinement):
# - 1e-7 instead of Clarabel's 1e-8: 30 interior-point iterations instead of 45 on the eq. 30
#   circle, the duration unchanged to 1e-8 relative, far inside any tolerance a plan asks for
#   and the toppra certificate's 1e-4;
# - iterative refinement off first: it doubles the cost of each iteration (eq. 30: 65 ms
#   against 120 ms of CPU) and moves the duration by 1e-6 relative;
# - with it, then at 1e-6: for the programs on which Clarabel stops with InsufficientProgress
#   at 1e-7 (the paper's eq. 29 at rest; 6 of 1,000 random requests), and which it solves at
#   1e-6 (eq. 29: 55 iterations, the duration within 7e-7 of toppra's).
ATTEMPTS = ((CLARABEL_TOLERANCE, False), (CLARABEL_TOLERANCE, True), (RETRY_TOLERANCE, True))
SOLVED = (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved)

KEEP_BAND = 0.5  # rows with more than this share of their limit to spare at the reference: left out
SCREEN_VIOLATION = 1e-6  # a left-out row broken by more than this share of its limit is added back
SCREEN_ROUNDS = 2  # solves with rows left out at the most; then one with every row
ENVELOPE_ROUNDS = 3  # solves linearising the torque-speed envelope, at the most
ENVELOPE_TOL = 1e-4  # [-] relative gain in the objective below which they stop


def solve_socp(
    problem: PlanProblem,
    grids: list[FloatArray],
    limits: Limits,
    objective: str,
    duration: float | None,
    deadline: Deadline,
    reference: list[PathTiming] | None = None,
    tangent: list[PathTiming] | None = None,
) -> tuple[list[PathTiming], dict[str, object]]:
    """Solve the SOCP for ``objective`` on ``grids`` (one per path piece) under ``limits``.

    ``reference``: timings on the same grids near the optimum (toppra's, for ``time``). Limit
    rows with more than KEEP_BAND of their limit to spare there are left out of the program;
    those the solution then breaks are added back and the program solved again, so the answer
    is the full program's (a relaxation whose optimum is feasible is optimal).

    With a torque-speed envelope its rows are tangents of sqrt(x) (``GridData.envelope_rows``)
    at ``tangent``'s speeds (a feasible timing on the same grids: toppra's), then at each
    solution's own, ENVELOPE_ROUNDS solves at the most, until the objective gains less than
    ENVELOPE_TOL: each solution is feasible, and admitted by the next program.
    """
    timings, stats = _solve_at(
        problem, grids, limits, objective, duration, deadline, reference, tangent
    )
    if limits.torque_speed is None:
        return timings, stats
    for rounds in range(2, ENVELOPE_ROUNDS + 1):
        again, again_stats = _solve_at(
            problem, grids, limits, objective, duration, deadline, reference, timings
        )
        gain = float(stats["objective_value"]) - float(again_stats["objective_value"])  # type: ignore[arg-type]
        if gain > 0.0:
            timings, stats = again, again_stats
        stats["envelope_rounds"] = rounds
        if gain <= ENVELOPE_TOL * abs(float(stats["objective_value"])):  # type: ignore[arg-type]
            break
    return timings, stats


def _solve_at(
    problem: PlanProblem,
    grids: list[FloatArray],
    limits: Limits,
    objective: str,
    duration: float | None,
    deadline: Deadline,
    reference: list[PathTiming] | None,
    tangent: list[PathTiming] | None,
) -> tuple[list[PathTiming], dict[str, object]]:
    """``solve_socp``'s one solve, the envelope linearised at ``tangent`` (None: at the
    fastest speeds, ``GridData.envelope_rows``)."""
    data = [grid_data(ap, g) for ap, g in zip(problem.actuator_paths(), grids, strict=True)]
    if limits.torque_speed is not None and tangent is not None:
        data = [replace(gd, tangent=t.x) for gd, t in zip(data, tangent, strict=True)]
    speeds = problem.boundary_speeds()
    layouts, n = _layouts(grids, data, limits, speeds, objective == "time_effort")
    peak = n if objective == "peak_torque" else None
    n += peak is not None
    cones, q, limit_rows = _program(
        problem, data, layouts, speeds, limits, objective, duration, n, peak
    )
    keep = np.ones(len(limit_rows.rhs), dtype=bool)
    if reference is not None:
        keep = limit_rows.slack(_columns(n, layouts, reference)) <= KEEP_BAND
    solution, settings, keep, screen_round = _screened_solve(cones, limit_rows, keep, q, deadline)
    status = solution.status
    _raise_unless_solved(status, settings)
    x = np.asarray(solution.x)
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
    return _timings(problem, grids, layouts, speeds, x), stats


def _program(
    problem: PlanProblem,
    data: list[GridData],
    layouts: list[_Layout],
    speeds: list[tuple[float, float]],
    limits: Limits,
    objective: str,
    duration: float | None,
    n: int,
    peak: int | None,
) -> tuple[_ConeProgram, FloatArray, _LimitRows]:
    """The program on n columns: its rows other than the limits, its cost q (n,) and its limit
    rows. The cost: the duration's bound ``sum 2 delta_i d_i`` (but for ``peak_torque``), plus
    ``effort_weight`` times the effort's ``sum delta_i e_i``; or, for ``peak_torque``, the
    column p, with the duration's bound at most ``duration`` [s]."""
    cones = _ConeProgram(n)
    q = np.zeros(n)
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
    return cones, q, _LimitRows.stack(rows)


def _columns(n: int, layouts: list[_Layout], timings: list[PathTiming]) -> FloatArray:
    """``timings`` as a point of the program's columns (n,): b and a; the others 0."""
    x = np.zeros(n)
    for layout, timing in zip(layouts, timings, strict=True):
        x[layout.b] = timing.x / layout.wb
        x[layout.a] = timing.accelerations
    return x


def _screened_solve(
    cones: _ConeProgram,
    limit_rows: _LimitRows,
    keep: NDArray[np.bool_],
    q: FloatArray,
    deadline: Deadline,
) -> tuple[Any, Any, NDArray[np.bool_], int]:
    """Clarabel on the program with the limit rows ``keep`` (R,) says, the rows the solution
    breaks added back and the program solved again, at most SCREEN_ROUNDS times before one
    solve with every row: the last solution, its settings, the rows kept and the rounds."""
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
    return solution, settings, keep, screen_round


def _raise_unless_solved(status: Any, settings: Any) -> None:
    """Infeasible, SolverTimeout or SolverFailed for a Clarabel ``status`` other than SOLVED."""
    if status == clarabel.SolverStatus.PrimalInfeasible:
        raise Infeasible("no timing of this path meets the limits", field="limits")
    if status == clarabel.SolverStatus.MaxTime:
        raise SolverTimeout(
            f"Clarabel ran out of its time budget ({settings.time_limit:.3g} s)", field="time_limit"
        )
    if status not in SOLVED:
        raise SolverFailed(f"Clarabel ended with status {status}", field="method")


def _timings(
    problem: PlanProblem,
    grids: list[FloatArray],
    layouts: list[_Layout],
    speeds: list[tuple[float, float]],
    x: FloatArray,
) -> list[PathTiming]:
    """Each piece's timing in the solution x (n,): b = wb x[b], at least 0, with the boundary
    speeds exact (not to the solver's tolerance)."""
    timings = []
    for ap, g, layout, (x0, x1) in zip(
        problem.actuator_paths(), grids, layouts, speeds, strict=True
    ):
        b = np.maximum(layout.wb * x[layout.b], 0.0)
        b[0], b[-1] = x0, x1  # exact, not to the solver's tolerance
        timings.append(PathTiming(ap.piece, g, b))
    return timings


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
