"""Speed: ``python -m benchmarks.perf --out DIR [--quick]``.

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
   path), ``collocation`` (``plan_collocation`` on eq. 29's two waypoints, minimum effort in
   COLLOCATION_DURATION, with per_segment intervals: the first call of each size includes the
   NLP's construction, the warm calls do not) and ``ruckig`` (``plan`` through K waypoints of the
   eq. 30 circle: time per segment against K).
3. The service under load on loopback: the real server (``python -m uvicorn api.main:app`` on a
   free 127.0.0.1 port, started and stopped here), 1, 4 and 16 concurrent clients (threads, one
   httpx client each) sending a mix of ``POST /v1/plan`` requests (every method the server
   offers), each level bounded in requests and in time, after an unmeasured warm-up. Without
   ``/v1/plan`` (404) the load test uses ``/v1/ik`` and ``/v1/dynamics`` and says so.

Writes ``DIR/perf.json``, ``DIR/perf.md`` and log-log scaling plots. ``--quick``: small sizes.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import statistics
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from benchmarks.server import serve
from planner.dynamics import actuator_torque
from planner.errors import PlannerError
from planner.kinematics import differential_kinematics, forward_kinematics, platform_rates
from planner.mechanism import DEFAULT_WORKING_MODE, TABLE1
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.path import ActuatorPath, make_path
from planner.path_timing import PathTiming
from planner.plain import plain
from planner.problem import Deadline, PlanProblem
from planner.trajectory import Limits

__all__ = [
    "SECTIONS",
    "growth_exponent",
    "main",
    "make_inverse_dynamics",
    "render_markdown",
    "run",
]

FloatArray = NDArray[np.float64]
R = TypeVar("R")

SECTIONS = ("toppra", "socp", "collocation", "ruckig", "service")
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
CLIENTS = (1, 4, 16)  # concurrent clients of the load test
LEVEL_REQUESTS = 48  # requests per concurrency level at the most (and at least one per client)
QUICK_LEVEL_REQUESTS = 8
WARM_UP_CLIENTS = 2  # concurrent warm-up clients: every solver process of the server warms up
WARM_UP_ROUNDS = 2  # unmeasured passes over the request mix before the levels
LEVEL_SECONDS = 60.0  # [s] a level stops sending after this
QUICK_LEVEL_SECONDS = 20.0
REQUEST_TIMEOUT = 120.0  # [s] of one HTTP request
SAMPLE_PERIOD = 0.05  # [s] of the trajectories the load test asks for (small responses)
PLAN_TIME_LIMIT = 60.0  # [s] budget of each timed plan: 2 x planner.problem.PLAN_TIME_LIMIT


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
    problem = PlanProblem(path=make_path(EQ30_WAYPOINTS, "spline"), limits=TOPP_LIMITS)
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

    from planner.planners.toppra import ToppraActuatorPath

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
    """``solve_socp`` (time) on N gridpoints of the same path as section 1."""
    from planner.planners.socp import solve_socp

    top = _toppra_problem()

    def solve(n: int) -> float:
        grid = np.linspace(0.0, top.length, n)
        timings, _ = solve_socp(
            top.problem, [grid], TOPP_LIMITS, "time", None, Deadline(PLAN_TIME_LIMIT)
        )
        return timings[0].duration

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

    problem = PlanProblem(
        path=make_path(EQ29_WAYPOINTS, "spline"),
        limits=COLLOCATION_LIMITS,
        objective="effort",
        duration=COLLOCATION_DURATION,
        time_limit=PLAN_TIME_LIMIT,
    )
    rows: list[dict[str, Any]] = []
    failures: list[dict[str, Any]] = []
    for n in per_segment:
        try:
            first, trajectory = _timed_call(plan_collocation, problem, per_segment=n)
            warm = [
                _timed_call(plan_collocation, problem, per_segment=n)[0]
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
    from planner.plan import plan

    def solve(waypoints: FloatArray) -> Any:
        return plan(waypoints, RUCKIG_LIMITS, method="ruckig", time_limit=PLAN_TIME_LIMIT)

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


# -- 3. the service under load -------------------------------------------------------------


def _plan_requests(methods: Sequence[str]) -> list[tuple[str, str, dict[str, Any]]]:
    """(label, path, body) of the mix: every offered method on the paper's eq. 29 segment and a
    3-waypoint path."""
    eq29 = np.degrees(EQ29_WAYPOINTS).tolist()
    three = [[0.0, 0.0], [6.0, -4.0], [-3.0, 7.0]]
    limits = {
        "torque": [2.5, 2.5],
        "velocity": [114.59, 114.59],
        "acceleration": [1145.9, 1145.9],
    }
    jerk_limits = {**limits, "jerk": [11459.0, 11459.0]}
    base = {"angle_unit": "deg", "sample_period": SAMPLE_PERIOD, "time_limit": 30.0}
    mix = []
    for method in methods:
        body: dict[str, Any] = {**base, "method": method, "limits": limits}
        if method == "ruckig":
            body["limits"] = jerk_limits
        if method == "collocation":
            body.update(objective="effort", duration=1.0)
        for name, waypoints in (("eq29", eq29), ("3wp", three)):
            mix.append((f"{method} {name}", "/v1/plan", {**body, "waypoints": waypoints}))
    if "socp" in methods:
        mix.append(
            (
                "socp peak_torque eq29",
                "/v1/plan",
                {
                    **base,
                    "method": "socp",
                    "objective": "peak_torque",
                    "duration": 1.0,
                    "limits": limits,
                    "waypoints": eq29,
                },
            )
        )
    return mix


def _model_requests() -> list[tuple[str, str, dict[str, Any]]]:
    phi = (np.radians([[5.0, -3.0]]) * np.linspace(0.0, 1.0, 50)[:, None]).tolist()
    rates = [[0.1, -0.2]] * 50
    return [
        ("ik", "/v1/ik", {"orientations": phi}),
        ("dynamics", "/v1/dynamics", {"phi": phi, "phi_dot": rates, "phi_ddot": rates}),
    ]


def _offered_methods(client: Any) -> list[str]:
    schema = client.get("/openapi.json").json()
    prop = schema["components"]["schemas"]["PlanRequest"]["properties"]["method"]
    for branch in [prop, *prop.get("anyOf", []), *prop.get("allOf", [])]:
        if "enum" in branch:
            return list(branch["enum"])
        if "$ref" in branch:
            ref = schema["components"]["schemas"][branch["$ref"].rsplit("/", 1)[1]]
            if "enum" in ref:
                return list(ref["enum"])
    return ["toppra"]


def _load_level(
    base: str,
    mix: Sequence[tuple[str, str, dict[str, Any]]],
    clients: int,
    max_requests: int,
    seconds: float,
) -> dict[str, Any]:
    """``clients`` threads share at most ``max_requests`` requests, cycling through ``mix``,
    and send none after ``seconds``."""
    import httpx

    counter = itertools.count()
    lock = threading.Lock()
    records: list[dict[str, Any]] = []
    started = time.perf_counter()

    def client_loop() -> None:
        with httpx.Client(base_url=base, timeout=REQUEST_TIMEOUT) as client:
            while True:
                with lock:
                    k = next(counter)
                if k >= max_requests or time.perf_counter() - started > seconds:
                    return
                label, path, body = mix[k % len(mix)]
                t0 = time.perf_counter()
                try:
                    status = client.post(path, json=body).status_code
                    error = None if status == 200 else f"HTTP {status}"
                except httpx.HTTPError as exc:
                    status, error = None, f"{type(exc).__name__}: {exc}"
                record = {
                    "label": label,
                    "latency": time.perf_counter() - t0,
                    "status": status,
                    "error": error,
                }
                with lock:
                    records.append(record)

    threads = [threading.Thread(target=client_loop) for _ in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - started
    latencies = np.array([r["latency"] for r in records])
    by_label: dict[str, list[float]] = {}
    for r in records:
        by_label.setdefault(r["label"], []).append(r["latency"])
    errors = [r for r in records if r["error"]]
    return {
        "clients": clients,
        "requests": len(records),
        "errors": len(errors),
        "error_kinds": sorted({r["error"] for r in errors}),
        "wall_time": wall,
        "throughput": len(records) / wall if wall > 0 else None,
        "p50": float(np.percentile(latencies, 50)) if len(records) else None,
        "p99": float(np.percentile(latencies, 99)) if len(records) else None,
        "mean": float(latencies.mean()) if len(records) else None,
        "max": float(latencies.max()) if len(records) else None,
        "p50_by_request": {k: _median(v) for k, v in by_label.items()},
    }


def bench_service(
    clients: Sequence[int],
    max_requests: int,
    seconds: float,
    warm_up_rounds: int,
    log: Callable[[str], None],
) -> dict[str, Any]:
    """The load test of the module docstring."""
    import httpx

    # the environment as it is (SPM_WORKERS included, reported below); ready at /healthz
    with (
        serve(env=dict(os.environ), ready_path="/healthz") as server,
        httpx.Client(base_url=server.url, timeout=REQUEST_TIMEOUT) as c,
    ):
        methods = _offered_methods(c)
        mix = _plan_requests(methods)
        probe = c.post(mix[0][1], json=mix[0][2])
        plan_available = probe.status_code != 404
        note = None
        if not plan_available:
            mix = _model_requests()
            note = "POST /v1/plan answered 404: the load test used POST /v1/ik and /v1/dynamics"
            log(note)
        warm_up_requests = warm_up_rounds * len(mix)
        warm_started = time.perf_counter()
        _load_level(server.url, mix, WARM_UP_CLIENTS, warm_up_requests, seconds)
        warm_up = time.perf_counter() - warm_started
        log(f"service: warm-up of {warm_up_requests} requests in {warm_up:.1f} s")
        levels = []
        for n in clients:
            level = _load_level(server.url, mix, n, max(max_requests, n), seconds)
            levels.append(level)
            log(
                f"service, {n} clients: {level['requests']} requests, "
                f"{level['throughput']:.2f} req/s, p50 {level['p50']:.3f} s, "
                f"p99 {level['p99']:.3f} s, {level['errors']} errors"
            )
        return {
            "server": "python -m uvicorn api.main:app (loopback, default settings)",
            "server_workers": os.environ.get("SPM_WORKERS", "default"),
            "plan_available": plan_available,
            "note": note,
            "methods": methods if plan_available else [],
            "mix": [label for label, _, _ in mix],
            "max_requests_per_level": max_requests,
            "warm_up_requests": warm_up_requests,
            "level_time_limit": seconds,
            "warm_up_time": warm_up,
            "levels": levels,
        }


# -- report and plots --------------------------------------------------------------------------


def _ms(value: float | None) -> str:
    return "–" if value is None else f"{value * 1e3:.1f}"


def _exp(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f}"


def render_markdown(results: dict[str, Any], detail: bool = True, level: int = 1) -> str:
    """``perf.md`` from the results dictionary (``level``: markdown level of the title)."""
    h = "#" * level
    lines = [
        f"{h} Speed",
        "",
        f"Generated by `python -m benchmarks.perf`{' --quick' if results['quick'] else ''} in "
        f"{results['runtime']:.1f} s on {results['machine']['cpus']} CPUs "
        f"(Python {results['machine']['python']}). Times are medians over the repeats.",
        "",
    ]
    top = results.get("toppra")
    if top:
        at = {r["gridpoints"]: r for r in top["rows"]}
        headline = at.get(1000) or top["rows"][-1]
        lines += [
            f"{h}# toppra: ours against the toppra-package baseline",
            "",
            f"One TOPP-RA solve on the {top['path']} (length {top['path_length']:.4f} rad), "
            f"torque {top['limits']['torque']} N m and velocity {top['limits']['velocity']} "
            f"rad/s, seidel solver, {top['discretization']}. Baseline: "
            "`JointTorqueConstraint` with a per-point `inv_dyn(q, qd, qdd)` of the same model "
            "(forward kinematics, platform rates, actuator torque) and `JointVelocityConstraint`. "
            f"At N = {headline['gridpoints']} ours is **{headline['ratio']:.1f}× faster** "
            f"({_ms(headline['ours_median'])} ms against {_ms(headline['baseline_median'])} ms); "
            f"the durations agree to {top['max_relative_difference']:.1e} (largest relative "
            f"difference). Growth exponents: ours {_exp(top['ours_exponent'])}, baseline "
            f"{_exp(top['baseline_exponent'])}.",
            "",
            "| N | ours [ms] | baseline [ms] | speed-up | duration ours [s] | duration baseline "
            "[s] | rel. difference | repeats |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in top["rows"]:
            lines.append(
                f"| {r['gridpoints']} | {_ms(r['ours_median'])} | {_ms(r['baseline_median'])} | "
                f"{r['ratio']:.1f}× | {r['ours_duration']:.6f} | {r['baseline_duration']:.6f} | "
                f"{r['relative_difference']:.1e} | {r['repeats']} |"
            )
        lines.append("")
    scaling = []
    socp = results.get("socp")
    if socp:
        scaling.append(
            (
                "socp (solve_socp, time, one piece)",
                ", ".join(f"N = {r['gridpoints']}: {_ms(r['median'])} ms" for r in socp["rows"]),
                _exp(socp["exponent"]),
            )
        )
    col = results.get("collocation")
    if col:
        scaling.append(
            (
                f"collocation ({col['problem']}), warm",
                ", ".join(
                    f"{r['intervals']} intervals: {r['warm_median']:.2f} s "
                    f"(first {r['first_call']:.2f} s)"
                    for r in col["rows"]
                ),
                _exp(col["warm_exponent"]),
            )
        )
    ruck = results.get("ruckig")
    if ruck:
        scaling.append(
            (
                "ruckig (eq. 30 circle, K waypoints, chaining auto): whole plan per segment "
                "(in brackets: ruckig segments planned by the pass-through search)",
                ", ".join(
                    f"K = {r['waypoints']}: {_ms(r['per_segment'])} ms/segment "
                    f"({r['ruckig_segments_planned']})"
                    for r in ruck["rows"]
                ),
                _exp(ruck["exponent"]),
            )
        )
    if scaling:
        lines += [
            f"{h}# Scaling of the other methods",
            "",
            "| Method | time per size | growth exponent |",
            "|---|---|---|",
        ]
        lines += [f"| {a} | {b} | {c} |" for a, b, c in scaling]
        lines.append("")
        failed = [
            (key, f)
            for key in ("socp", "collocation", "ruckig")
            for f in (results.get(key) or {}).get("failures", [])
        ]
        for key, f in failed:
            size = ", ".join(f"{k} = {v}" for k, v in f.items() if k not in ("type", "message"))
            lines.append(f"- {key} failed at {size}: {f['type']}: {f['message']}")
        if failed:
            lines.append("")
    svc = results.get("service")
    if svc:
        lines += [
            f"{h}# The service under load (loopback)",
            "",
            f"{svc['server']}; request mix: {', '.join(svc['mix'])}; at most "
            f"{svc['max_requests_per_level']} requests and {svc['level_time_limit']:g} s per "
            f"level, after a warm-up of {svc['warm_up_time']:.1f} s."
            + (f" **{svc['note']}.**" if svc.get("note") else ""),
            "",
            "| clients | requests | errors | throughput [req/s] | p50 [s] | p99 [s] | max [s] |",
            "|---|---|---|---|---|---|---|",
        ]
        for lv in svc["levels"]:
            lines.append(
                f"| {lv['clients']} | {lv['requests']} | {lv['errors']} | "
                f"{lv['throughput']:.2f} | {lv['p50']:.3f} | {lv['p99']:.3f} | {lv['max']:.3f} |"
            )
        lines.append("")
    figures = results.get("figures", {})
    if figures and detail:
        lines += [f"{h}# Figures", ""]
        lines += [f"![{caption}]({name})" for name, caption in figures.items()]
        lines.append("")
    return "\n".join(lines)


def _loglog(ax: Any, x: Sequence[float], y: Sequence[float], label: str, marker: str) -> None:
    """A log-log line, with plain numbers at the x ticks (the sizes) and no minor labels."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.loglog(x, y, marker=marker, label=label)
    ax.set_xticks(list(x))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())


def write_plots(results: dict[str, Any], out: Path) -> dict[str, str]:
    """The log-log scaling plots; {file name: caption}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figures: dict[str, str] = {}
    top = results.get("toppra")
    if top:
        fig, ax = plt.subplots(figsize=(6.0, 4.2))
        n = [r["gridpoints"] for r in top["rows"]]
        _loglog(
            ax,
            n,
            [r["ours_median"] for r in top["rows"]],
            f"ours (exponent {_exp(top['ours_exponent'])})",
            "o",
        )
        _loglog(
            ax,
            n,
            [r["baseline_median"] for r in top["rows"]],
            f"toppra JointTorqueConstraint baseline (exponent {_exp(top['baseline_exponent'])})",
            "s",
        )
        ax.set_xlabel("gridpoints N")
        ax.set_ylabel("time of one solve [s]")
        ax.set_title("toppra: one TOPP-RA solve, ours against the package baseline")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "perf_toppra.png", dpi=110)
        plt.close(fig)
        figures["perf_toppra.png"] = "toppra: solve time against gridpoints, ours and baseline"
    panels = [k for k in ("socp", "collocation", "ruckig") if (results.get(k) or {}).get("rows")]
    if panels:
        fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.8), squeeze=False)
        for ax, key in zip(axes[0], panels, strict=True):
            data = results[key]
            rows = data["rows"]
            if key == "socp":
                _loglog(
                    ax,
                    [r["gridpoints"] for r in rows],
                    [r["median"] for r in rows],
                    f"solve_socp (exponent {_exp(data['exponent'])})",
                    "o",
                )
                ax.set_xlabel("gridpoints N")
                ax.set_ylabel("time [s]")
            elif key == "collocation":
                x = [r["intervals"] for r in rows]
                _loglog(
                    ax,
                    x,
                    [r["warm_median"] for r in rows],
                    f"warm (exponent {_exp(data['warm_exponent'])})",
                    "o",
                )
                _loglog(ax, x, [r["first_call"] for r in rows], "first call, with NLP build", "s")
                ax.set_xlabel("collocation intervals")
                ax.set_ylabel("time [s]")
            else:
                x = [r["segments"] for r in rows]
                _loglog(
                    ax,
                    x,
                    [r["median"] for r in rows],
                    f"whole plan (exponent {_exp(data['exponent'])})",
                    "o",
                )
                _loglog(ax, x, [r["per_segment"] for r in rows], "per segment", "s")
                ax.set_xlabel("segments (waypoints - 1)")
                ax.set_ylabel("time [s]")
            ax.set_title(key)
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "perf_scaling.png", dpi=110)
        plt.close(fig)
        figures["perf_scaling.png"] = "Scaling of socp, collocation and ruckig (log-log)"
    svc = results.get("service")
    if svc and svc["levels"]:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(8.5, 3.6))
        c = [lv["clients"] for lv in svc["levels"]]
        a1.plot(c, [lv["throughput"] for lv in svc["levels"]], "o-")
        a1.set_xscale("log", base=2)
        a1.set_xlabel("concurrent clients")
        a1.set_ylabel("throughput [req/s]")
        a2.loglog(c, [lv["p50"] for lv in svc["levels"]], "o-", label="p50")
        a2.loglog(c, [lv["p99"] for lv in svc["levels"]], "s-", label="p99")
        a2.set_xscale("log", base=2)
        a2.set_xlabel("concurrent clients")
        a2.set_ylabel("latency [s]")
        a2.legend(fontsize=8)
        for ax in (a1, a2):
            ax.grid(alpha=0.3, which="both")
        fig.suptitle("The service under load (loopback)")
        fig.tight_layout()
        fig.savefig(out / "perf_service.png", dpi=110)
        plt.close(fig)
        figures["perf_service.png"] = "Service throughput and latency against concurrent clients"
    return figures


# -- entry point -------------------------------------------------------------------------------


def run(
    out: Path, quick: bool = False, sections: Sequence[str] = SECTIONS, progress: bool = True
) -> dict[str, Any]:
    """Every section asked for; writes perf.json, perf.md and plots into ``out``."""
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)

    def log(message: str) -> None:
        if progress:
            print(
                f"[{time.perf_counter() - started:6.1f} s] {message}", file=sys.stderr, flush=True
            )

    budget = QUICK_REPEAT_BUDGET if quick else REPEAT_BUDGET
    results: dict[str, Any] = {
        "quick": quick,
        "sections": list(sections),
        "machine": {
            "cpus": os.cpu_count(),
            "python": sys.version.split()[0],
            "platform": sys.platform,
        },
    }
    if "toppra" in sections:
        results["toppra"] = bench_toppra(QUICK_GRIDPOINTS if quick else GRIDPOINTS, budget, log)
    if "socp" in sections:
        results["socp"] = bench_socp(
            QUICK_SOCP_GRIDPOINTS if quick else SOCP_GRIDPOINTS, budget, log
        )
    if "collocation" in sections:
        results["collocation"] = bench_collocation(QUICK_PER_SEGMENT if quick else PER_SEGMENT, log)
    if "ruckig" in sections:
        results["ruckig"] = bench_ruckig(
            QUICK_RUCKIG_STRIDES if quick else RUCKIG_STRIDES, budget, log
        )
    if "service" in sections:
        results["service"] = bench_service(
            CLIENTS,
            QUICK_LEVEL_REQUESTS if quick else LEVEL_REQUESTS,
            QUICK_LEVEL_SECONDS if quick else LEVEL_SECONDS,
            1 if quick else WARM_UP_ROUNDS,
            log,
        )
    results["figures"] = write_plots(results, out)
    results["runtime"] = time.perf_counter() - started
    results = plain(results)
    (out / "perf.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "perf.md").write_text(render_markdown(results))
    return results


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.perf",
        description="Speed: toppra against the toppra-package baseline, scaling, service load.",
    )
    parser.add_argument("--out", type=Path, required=True, help="directory for json, md, png")
    parser.add_argument("--quick", action="store_true", help="small sizes, few repeats")
    parser.add_argument(
        "--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS), help="what to run"
    )
    args = parser.parse_args(argv)
    results = run(args.out, args.quick, args.sections)
    print(
        f"wrote perf.json, perf.md and {len(results['figures'])} figures to {args.out} "
        f"in {results['runtime']:.1f} s",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
