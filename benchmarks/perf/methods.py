"""The planning methods timed: ``bench_toppra``, ``bench_socp``, ``bench_collocation``,
``bench_ruckig`` (sections 1 and 2 of ``python -m benchmarks.perf``).

1. ``toppra`` against the baseline a user of the toppra package would write. Both solve one
   TOPP-RA problem on the same path (toppra's geometric path of theta(s), ``ToppraActuatorPath``
   of the paper's eq. 30 circle), the same grid of N gridpoints, the same limits (torque and
   velocity, TOPP_LIMITS) and the seidel solver, both in toppra's Interpolation discretisation:
   - ours: ``planner.planners.toppra.solve_on_grids``, whose constraint evaluates the whole grid
     at once (``SpmPathConstraint``);
   - the baseline: ``toppra.constraint.JointTorqueConstraint`` with a per-point inverse-dynamics
     callback of the same model, ``inv_dyn(q, qd, qdd)`` for actuator angles q (forward
     kinematics to phi, ``platform_rates`` to phi_dot and phi_ddot, then ``actuator_torque``, one
     point at a time), and ``JointVelocityConstraint``.
   The two are timed alternately (their order swapped every repeat) and their medians compared;
   both durations are evaluated by the same exact formula (``PathTiming``) and must agree.
   The growth exponent is the least-squares slope of log(time) against log(N).
2. The same scaling for ``socp`` (``solve_socp``, time objective, on N gridpoints of the same
   path, given toppra's solution there as the planner does), ``collocation``
   (``plan_collocation`` on eq. 29's two waypoints, minimum effort in COLLOCATION_DURATION,
   with per_segment intervals: the first call of each size includes the NLP's construction,
   the warm calls do not) and ``ruckig`` (``plan`` through K waypoints of the
   eq. 30 circle: time per segment against K).

Each returns its section of ``perf.json`` as a dict; sizes that fail are listed under
``failures`` and left out of the fit.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.errors import PlannerError
from planner.model.dynamics import actuator_torque
from planner.model.kinematics import differential_kinematics, forward_kinematics, platform_rates
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.path import ActuatorPath
from planner.path_timing import PathTiming
from planner.problem import PlanInput, PlanProblem
from planner.trajectory import Limits

__all__ = [
    "GRIDPOINTS",
    "PER_SEGMENT",
    "QUICK_GRIDPOINTS",
    "QUICK_PER_SEGMENT",
    "QUICK_REPEAT_BUDGET",
    "QUICK_RUCKIG_STRIDES",
    "QUICK_SOCP_GRIDPOINTS",
    "REPEAT_BUDGET",
    "RUCKIG_STRIDES",
    "SOCP_GRIDPOINTS",
    "bench_collocation",
    "bench_ruckig",
    "bench_socp",
    "bench_toppra",
    "growth_exponent",
    "make_inverse_dynamics",
]

FloatArray = NDArray[np.float64]
R = TypeVar("R")

TOPP_LIMITS = Limits((2.5, 2.5), (2.0, 2.0))  # torque [N m], velocity [rad/s]: both constraints
RUCKIG_LIMITS = Limits((2.5, 2.5), (2.0, 2.0), (20.0, 20.0), (200.0, 200.0))
COLLOCATION_LIMITS = Limits((2.5, 2.5), (2.0, 2.0), (20.0, 20.0))
COLLOCATION_DURATION = 1.0  # [s] of the minimum-effort eq. 29 problem timed for collocation
GRIDPOINTS = (100, 200, 500, 1000, 2000, 5000)
QUICK_GRIDPOINTS = (100, 200)
SOCP_GRIDPOINTS = GRIDPOINTS
QUICK_SOCP_GRIDPOINTS = (100, 200)
PER_SEGMENT = (10, 20, 40, 80)  # collocation intervals of the 2-waypoint problem
QUICK_PER_SEGMENT = (5, 10)
RUCKIG_STRIDES = (36, 18, 12, 6, 3, 2, 1)  # of eq. 30's 73 waypoints: K = 3, 5, 7, 13, 25, 37, 73
QUICK_RUCKIG_STRIDES = (18, 12)
MIN_REPEATS = 3  # timed repeats of each size at the least
MAX_REPEATS = 15  # and at the most
REPEAT_BUDGET = 3.0  # [s] repeats of a size stop once the slower method spent this (>= MIN)
QUICK_REPEAT_BUDGET = 0.3  # [s] the same, --quick
COLLOCATION_REPEATS = 2  # warm calls per size
PLAN_TIME_LIMIT = 60.0  # [s] budget of each timed plan: 2 x planner.problem.DEFAULT_TIME_LIMIT


def growth_exponent(sizes: Sequence[float], times: Sequence[float]) -> float | None:
    """Least-squares slope of log(time) against log(size); None with fewer than 2 sizes."""
    if len(sizes) < 2:
        return None
    slope, _ = np.polyfit(np.log(np.asarray(sizes, float)), np.log(np.asarray(times, float)), 1)
    return float(slope)


def _median(values: Sequence[float]) -> float:
    return float(statistics.median(values))


# -- 1. toppra against the package baseline ------------------------------------------------


def make_inverse_dynamics(
    model: str = "rigid_body",
) -> Callable[[FloatArray, FloatArray, FloatArray], FloatArray]:
    """``inv_dyn(q, qd, qdd) -> tau`` of one actuator state, as a toppra user writes it.

    q [rad], qd [rad/s], qdd [rad/s^2] actuator angles, rates and accelerations (2,), tau [N m].
    """

    def inv_dyn(q: FloatArray, qd: FloatArray, qdd: FloatArray) -> FloatArray:
        theta = np.asarray(q, dtype=float).reshape(1, 2)
        phi = forward_kinematics(theta, TABLE1)
        state = differential_kinematics(phi, TABLE1, DEFAULT_WORKING_MODE)
        phi_dot, phi_ddot = platform_rates(
            state, np.asarray(qd, float).reshape(1, 2), np.asarray(qdd, float).reshape(1, 2)
        )
        return actuator_torque(phi, phi_dot, phi_ddot, model, TABLE1, DEFAULT_WORKING_MODE)[0]

    return inv_dyn


@dataclass(frozen=True)
class _TopProblem:
    problem: PlanProblem
    actuator_path: ActuatorPath

    @property
    def length(self) -> float:
        return self.actuator_path.piece.length


def _toppra_problem() -> _TopProblem:
    problem = PlanProblem.of(PlanInput(EQ30_WAYPOINTS, TOPP_LIMITS, path="spline"))
    return _TopProblem(problem, problem.actuator_paths()[0])


def _ours(top: _TopProblem, grid: FloatArray) -> float:
    from planner.planners.toppra import solve_on_grids

    return solve_on_grids(top.problem, [grid], TOPP_LIMITS)[0].duration


def _baseline(top: _TopProblem, grid: FloatArray) -> float:
    import toppra.algorithm as ta
    from toppra.constraint import (
        DiscretizationType,
        JointTorqueConstraint,
        JointVelocityConstraint,
    )

    from planner.planners.toppra_reference import ToppraActuatorPath

    tau, vel = np.asarray(TOPP_LIMITS.torque), np.asarray(TOPP_LIMITS.velocity)
    torque = JointTorqueConstraint(
        make_inverse_dynamics(top.problem.model),
        np.column_stack([-tau, tau]),
        np.zeros(2),
        discretization_scheme=DiscretizationType.Interpolation,
    )
    velocity = JointVelocityConstraint(np.column_stack([-vel, vel]))
    algo = ta.TOPPRA(
        [velocity, torque],
        ToppraActuatorPath(top.actuator_path),
        gridpoints=grid,
        solver_wrapper="seidel",
    )
    _, sd, _ = algo.compute_parameterization(0.0, 0.0)
    if sd is None:
        raise RuntimeError(f"the toppra baseline found no timing on {len(grid)} gridpoints")
    x = np.asarray(sd, dtype=float) ** 2
    x[0] = x[-1] = 0.0
    return PathTiming(top.actuator_path.piece, grid, x).duration


def _timed_call(fn: Callable[..., R], *args: Any, **kwargs: Any) -> tuple[float, R]:
    """(seconds, value) of one call."""
    started = time.perf_counter()
    value = fn(*args, **kwargs)
    return time.perf_counter() - started, value


def _failure(
    key: str, size: int, error: PlannerError, log: Callable[[str], None]
) -> dict[str, Any]:
    """A size that failed, as a record (it is left out of the scaling fit)."""
    log(f"{key} = {size}: {type(error).__name__}: {error.message}")
    return {key: size, "type": type(error).__name__, "message": error.message}


def _timed_solve(
    fn: Callable[[_TopProblem, FloatArray], float], top: _TopProblem, grid: FloatArray
) -> tuple[float, float]:
    """(seconds, duration found) of one solve."""
    started = time.perf_counter()
    value = fn(top, grid)
    return time.perf_counter() - started, value


def bench_toppra(sizes: Sequence[int], budget: float, log: Callable[[str], None]) -> dict[str, Any]:
    """Ours against the baseline, alternately, at every size (module docstring)."""
    top = _toppra_problem()
    rows: list[dict[str, Any]] = []
    warm = np.linspace(0.0, top.length, 50)
    _ours(top, warm), _baseline(top, warm)  # imports and first-call costs, untimed
    for n in sizes:
        grid = np.linspace(0.0, top.length, n)
        ours_t: list[float] = []
        base_t: list[float] = []
        ours_d = base_d = math.nan
        for repeat in range(MAX_REPEATS):
            pair = [("ours", _ours), ("baseline", _baseline)]
            for name, fn in pair if repeat % 2 == 0 else pair[::-1]:
                elapsed, duration = _timed_solve(fn, top, grid)
                if name == "ours":
                    ours_t.append(elapsed)
                    ours_d = duration
                else:
                    base_t.append(elapsed)
                    base_d = duration
            if repeat + 1 >= MIN_REPEATS and max(sum(ours_t), sum(base_t)) >= budget:
                break
        row: dict[str, Any] = {
            "gridpoints": n,
            "repeats": len(ours_t),
            "ours_median": _median(ours_t),
            "baseline_median": _median(base_t),
            "ours_times": ours_t,
            "baseline_times": base_t,
            "ratio": _median(base_t) / _median(ours_t),
            "ours_duration": ours_d,
            "baseline_duration": base_d,
            "relative_difference": abs(ours_d - base_d) / base_d,
        }
        rows.append(row)
        log(
            f"toppra N = {n}: ours {row['ours_median'] * 1e3:.1f} ms, baseline "
            f"{row['baseline_median'] * 1e3:.1f} ms, ratio {row['ratio']:.1f}, durations "
            f"{ours_d:.6f} / {base_d:.6f} s ({len(ours_t)} repeats)"
        )
    return {
        "path": "eq. 30 circle (73 waypoints, spline), one piece",
        "path_length": top.length,
        "limits": {"torque": list(TOPP_LIMITS.torque), "velocity": list(TOPP_LIMITS.velocity)},
        "discretization": "Interpolation (both)",
        "solver_wrapper": "seidel",
        "rows": rows,
        "ours_exponent": growth_exponent(sizes, [r["ours_median"] for r in rows]),
        "baseline_exponent": growth_exponent(sizes, [r["baseline_median"] for r in rows]),
        "max_relative_difference": max(r["relative_difference"] for r in rows),
    }


# -- 2. socp, collocation, ruckig --------------------------------------------------------------


def bench_socp(sizes: Sequence[int], budget: float, log: Callable[[str], None]) -> dict[str, Any]:
    """``solve_socp`` (time) on N gridpoints of the same path as section 1, given toppra's
    solution on that grid (computed before the clock starts) as the planner gives it."""
    from planner.planners.socp import solve_socp
    from planner.planners.toppra import solve_on_grids

    top = _toppra_problem()
    references: dict[int, Any] = {}  # N: toppra's timings on that grid

    def solve(n: int) -> float:
        grid = np.linspace(0.0, top.length, n)
        timings, _ = solve_socp(
            top.problem,
            [grid],
            TOPP_LIMITS,
            "time",
            None,
            Deadline(PLAN_TIME_LIMIT),
            references[n],
        )
        return timings[0].duration

    for n in [50, *sizes]:
        try:
            grid = np.linspace(0.0, top.length, n)
            references[n] = solve_on_grids(top.problem, [grid], TOPP_LIMITS)
        except PlannerError:
            references[n] = None  # socp then solves the whole program, and fails in turn

    solve(50)
    rows: list[dict[str, Any]] = []
    failures: list[dict[str, Any]] = []
    for n in sizes:
        times: list[float] = []
        duration = math.nan
        try:
            while len(times) < MIN_REPEATS or (sum(times) < budget and len(times) < MAX_REPEATS):
                elapsed, duration = _timed_call(solve, n)
                times.append(elapsed)
        except PlannerError as error:
            failures.append(_failure("gridpoints", n, error, log))
            continue
        rows.append(
            {"gridpoints": n, "repeats": len(times), "median": _median(times), "duration": duration}
        )
        log(f"socp N = {n}: {rows[-1]['median'] * 1e3:.1f} ms, T = {duration:.6f} s")
    return {
        "rows": rows,
        "failures": failures,
        "exponent": growth_exponent([r["gridpoints"] for r in rows], [r["median"] for r in rows]),
    }


def bench_collocation(per_segment: Sequence[int], log: Callable[[str], None]) -> dict[str, Any]:
    """``plan_collocation`` of eq. 29, minimum effort in COLLOCATION_DURATION, per size."""
    from planner.planners.collocation import plan_collocation

    problem = PlanProblem.of(
        PlanInput(
            EQ29_WAYPOINTS,
            COLLOCATION_LIMITS,
            path="spline",
            method="collocation",
            objective="effort",
            duration=COLLOCATION_DURATION,
            time_limit=PLAN_TIME_LIMIT,
        )
    )
    rows: list[dict[str, Any]] = []
    failures: list[dict[str, Any]] = []
    for n in per_segment:
        try:
            first, trajectory = _timed_call(plan_collocation, problem.restarted(), per_segment=n)
            warm = [
                _timed_call(plan_collocation, problem.restarted(), per_segment=n)[0]
                for _ in range(COLLOCATION_REPEATS)
            ]
        except PlannerError as error:
            failures.append(_failure("per_segment", n, error, log))
            continue
        rows.append(
            {
                "per_segment": n,
                "intervals": n,
                "first_call": first,
                "warm_median": _median(warm),
                "warm_times": warm,
                "effort": trajectory.effort(),
                "iterations": trajectory.stats.get("iterations"),
            }
        )
        log(
            f"collocation per_segment = {n}: first {first:.2f} s (with the NLP build), "
            f"warm {rows[-1]['warm_median']:.2f} s"
        )
    sizes = [r["intervals"] for r in rows]
    return {
        "problem": f"eq. 29 (2 waypoints), objective effort, duration {COLLOCATION_DURATION} s",
        "rows": rows,
        "failures": failures,
        "warm_exponent": growth_exponent(sizes, [r["warm_median"] for r in rows]),
        "first_exponent": growth_exponent(sizes, [r["first_call"] for r in rows]),
    }


def bench_ruckig(
    strides: Sequence[int], budget: float, log: Callable[[str], None]
) -> dict[str, Any]:
    """``ruckig`` through K waypoints of the eq. 30 circle: time per segment against K."""
    from planner.planning import plan
    from planner.problem import PlanInput

    def solve(waypoints: FloatArray) -> Any:
        return plan(
            PlanInput(waypoints, RUCKIG_LIMITS, method="ruckig", time_limit=PLAN_TIME_LIMIT)
        )

    solve(EQ29_WAYPOINTS)  # first-call costs, untimed
    rows: list[dict[str, Any]] = []
    failures: list[dict[str, Any]] = []
    for stride in strides:
        waypoints = EQ30_WAYPOINTS[::stride]
        k = len(waypoints)
        times: list[float] = []
        trajectory = None
        try:
            while len(times) < MIN_REPEATS or (sum(times) < budget and len(times) < MAX_REPEATS):
                elapsed, trajectory = _timed_call(solve, waypoints)
                times.append(elapsed)
        except PlannerError as error:
            failures.append(_failure("waypoints", k, error, log))
            continue
        assert trajectory is not None
        planned = trajectory.stats.get("search_segments")
        rows.append(
            {
                "waypoints": k,
                "segments": k - 1,
                "repeats": len(times),
                "median": _median(times),
                "per_segment": _median(times) / (k - 1),
                "ruckig_segments_planned": planned,
                "per_planned_segment": _median(times) / planned if planned else None,
                "duration": trajectory.duration,
                "chaining": trajectory.stats.get("chaining"),
            }
        )
        log(
            f"ruckig K = {k}: {rows[-1]['median'] * 1e3:.1f} ms, "
            f"{rows[-1]['per_segment'] * 1e3:.2f} ms per segment"
        )
    sizes = [r["segments"] for r in rows]
    return {
        "rows": rows,
        "failures": failures,
        "exponent": growth_exponent(sizes, [r["median"] for r in rows]),
        "limits": {
            "torque": list(RUCKIG_LIMITS.torque),
            "velocity": list(RUCKIG_LIMITS.velocity),
            "acceleration": list(RUCKIG_LIMITS.acceleration or ()),
            "jerk": list(RUCKIG_LIMITS.jerk or ()),
        },
    }
