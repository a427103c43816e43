"""The speed figures, each against its target and against the floor measured in the same run.

The floor is toppra's bare core: ``TOPPRA.compute_parameterization`` (controllable sets and
toppra's own forward pass, seidel solver) on coefficients computed beforehand, so that it costs
only the solver. Every figure is reported as measured and as a ratio to that floor (the machine
is shared and noisy: ratios travel better than milliseconds), with its target:

- the eq. 30 circle (73 waypoints) with ``toppra`` over HTTP, against the floor on the same grid
  (target: ratio <= 2);
- a 3-waypoint ``toppra`` plan over HTTP at 1 client, p50, against the floor at N = 1000
  (target: below it), and plans/s at 16 clients (target: >= 40, every answer 200 or 503);
- ``collocation`` in-process, the same problem solved again (no target: a user's requests are
  new problems, whose targets are benchmarks.perf.collocation's): minimum time through (0,0),
  (10,-10), (-5,-12), (-10,8) deg and minimum effort through eq. 30 in 2 s;
- ``socp`` against ``toppra`` at the same tolerance (target: median ratio <= 2);
- ``ruckig`` through eq. 30 (target <= 100 ms);
- one dense verification (``Trajectory.verify``) of the circle's and of the 3-waypoint
  ``toppra`` plan (target: at most a tenth of that plan's in-process time);
- a PNG of a plan already solved, beyond the plan (target <= 300 ms);
- the cost's growth: the circle's ``toppra`` plan against the number of waypoints (every 4th,
  2nd and all of eq. 30's), and the floor against N.

The service runs with its result cache off (``SPM_CACHE_BYTES=0``) so that every request solves,
except for the PNG figure, which is about the cache.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

import httpx
import numpy as np
import toppra.algorithm as ta

from benchmarks.server import clean_env, serve
from planner.paper_motions import EQ30_WAYPOINTS
from planner.planners.collocation import clear_nlp_cache
from planner.planners.path_problem import grid_data
from planner.planners.toppra import grids_of
from planner.planners.toppra_reference import SpmPathConstraint, ToppraActuatorPath
from planner.planning import plan
from planner.problem import PlanInput, PlanProblem
from planner.trajectory import Limits

__all__ = ["measure", "render_markdown"]

LIMITS = Limits((2.5, 2.5), (2.0, 2.0))  # [N m], [rad/s]
RUCKIG_LIMITS = Limits((2.5, 2.5), (2.0, 2.0), (20.0, 20.0), (200.0, 200.0))
FOUR_DEG = [[0.0, 0.0], [10.0, -10.0], [-5.0, -12.0], [-10.0, 8.0]]
THREE_DEG = [[0.0, 0.0], [6.0, -4.0], [-3.0, 7.0]]
FLOOR_N = 1000  # gridpoints of the floor the 3-waypoint plan is held against
REPEATS, QUICK_REPEATS = 7, 3  # timed repeats of each figure (median)
LOAD_CLIENTS = 16
LOAD_PLANS, QUICK_LOAD_PLANS = 160, 32
HTTP_TIMEOUT = 120.0  # [s]
DEG_PER_RAD = 180.0 / np.pi


class _CachedConstraint(SpmPathConstraint):  # type: ignore[misc]
    """The limits' coefficients computed once, beforehand: the floor times only the solver."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.params: tuple[Any, ...] | None = None

    def compute_constraint_params(self, path: Any, gridpoints: Any, *a: Any, **k: Any) -> Any:
        if self.params is None:
            self.params = super().compute_constraint_params(path, gridpoints, *a, **k)
        return self.params


def floor_seconds(waypoints: np.ndarray, gridpoints: int | None, repeats: int) -> dict[str, Any]:
    """Median time [s] of toppra's bare core on the circle's grid of ``gridpoints`` points (or
    the grid the ``toppra`` planner chose, when None), coefficients precomputed."""
    problem = PlanProblem.of(PlanInput(waypoints, LIMITS))
    if gridpoints is None:
        step = float(plan(PlanInput(waypoints, LIMITS)).stats["grid_step"])
        grid = grids_of(problem, step)[0]  # the very grid the planner solved on
    else:
        grid = np.linspace(0.0, problem.geometry.pieces[0].length, gridpoints)
    apath = problem.actuator_paths()[0]
    grid_data(apath, grid)  # warm
    times = []
    for _ in range(repeats):
        constraint = _CachedConstraint(apath, LIMITS)
        algo = ta.TOPPRA(
            [constraint], ToppraActuatorPath(apath), gridpoints=grid, solver_wrapper="seidel"
        )
        constraint.compute_constraint_params(None, grid)
        started = time.perf_counter()
        algo.compute_parameterization(0.0, 0.0)
        times.append(time.perf_counter() - started)
    return {"gridpoints": len(grid), "seconds": statistics.median(times)}


def _median_time(call: Callable[[], Any], repeats: int) -> float:
    call()  # warm: caches, imports, NLP builds
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        call()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def _request(
    waypoints_deg: list[list[float]], method: str = "toppra", **extra: Any
) -> dict[str, Any]:
    return {
        "waypoints": waypoints_deg,
        "angle_unit": "deg",
        "method": method,
        "limits": {"torque": [2.5, 2.5], "velocity": [2.0 * DEG_PER_RAD] * 2},
        **extra,
    }


def _http_median(base_url: str, bodies: list[dict[str, Any]], accept: str | None = None) -> float:
    """Median wall time [s] of POST /v1/plan of each body in turn (the first unmeasured)."""
    headers = {"Accept": accept} if accept else {}
    times = []
    with httpx.Client(base_url=base_url, timeout=HTTP_TIMEOUT) as http:
        for k, body in enumerate(bodies):
            started = time.perf_counter()
            response = http.post("/v1/plan", json=body, headers=headers)
            response.raise_for_status()
            if k:
                times.append(time.perf_counter() - started)
    return statistics.median(times)


def _throughput(base_url: str, plans: int) -> dict[str, Any]:
    """Plans/s of distinct 3-waypoint plans from LOAD_CLIENTS threads, and the answers' codes."""
    from benchmarks.load import measure_load

    level = measure_load(base_url, LOAD_CLIENTS, plans, 300.0, first_variant=10**6)
    return {
        "clients": level.clients,
        "plans_per_second": level.throughput,
        "p50_ms": level.p50_ms,
        "p99_ms": level.p99_ms,
        "statuses": level.statuses,
        "errors": level.errors,
    }


def _moved(waypoints: list[list[float]], k: int) -> list[list[float]]:
    """``waypoints`` with the last moved by k micro-degrees: a different plan each time."""
    return [*waypoints[:-1], [waypoints[-1][0], waypoints[-1][1] + 1e-6 * k]]


def measure(quick: bool = False, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Every figure of the module docstring; plain data."""
    repeats = QUICK_REPEATS if quick else REPEATS
    circle = EQ30_WAYPOINTS
    four = np.radians(FOUR_DEG)
    log("targets: the floor")
    floor_circle = floor_seconds(circle, None, repeats)
    floor_n = floor_seconds(circle, FLOOR_N, repeats)
    growth_floor = [floor_seconds(circle, n, repeats) for n in (250, 500, 1000, 2000)]
    log("targets: in-process plans")
    in_process = {
        "toppra_circle": _median_time(lambda: plan(PlanInput(circle, LIMITS)), repeats),
        "socp_circle": _median_time(
            lambda: plan(PlanInput(circle, LIMITS, method="socp")), repeats
        ),
        "toppra_four": _median_time(lambda: plan(PlanInput(four, LIMITS)), repeats),
        "socp_four": _median_time(lambda: plan(PlanInput(four, LIMITS, method="socp")), repeats),
        "collocation_four_time": _median_time(
            lambda: plan(PlanInput(four, LIMITS, method="collocation")), repeats
        ),
        "collocation_circle_effort": _median_time(
            lambda: plan(
                PlanInput(circle, LIMITS, method="collocation", objective="effort", duration=2.0)
            ),
            max(1, repeats // 2),
        ),
        "ruckig_circle": _median_time(
            lambda: plan(PlanInput(circle, RUCKIG_LIMITS, method="ruckig")), repeats
        ),
    }
    three = np.radians(THREE_DEG)
    in_process["toppra_three"] = _median_time(lambda: plan(PlanInput(three, LIMITS)), repeats)
    for name, waypoints in (("circle", circle), ("three", three)):
        planned = plan(PlanInput(waypoints, LIMITS))  # one plan's own dense check, timed apart
        in_process[f"verify_{name}"] = _median_time(lambda p=planned: p.verify(LIMITS), repeats)
    # a cold start: the same plan in a process that has not built that NLP yet
    clear_nlp_cache()
    started = time.perf_counter()
    plan(PlanInput(four, LIMITS, method="collocation"))
    in_process["collocation_four_time_cold"] = time.perf_counter() - started
    # socp's own floor: Clarabel's solve on the assembled cone program (its reported solve time)
    clarabel = [
        float(plan(PlanInput(circle, LIMITS, method="socp")).stats["clarabel_solve_time"])
        for _ in range(repeats)
    ]
    in_process["socp_circle_clarabel"] = statistics.median(clarabel)
    growth_waypoints = []
    for stride in (4, 2, 1):
        points = circle[::stride] if stride > 1 else circle
        if not np.allclose(points[-1], circle[-1]):
            points = np.vstack([points, circle[-1]])
        growth_waypoints.append(
            {
                "waypoints": len(points),
                "seconds": _median_time(lambda p=points: plan(PlanInput(p, LIMITS)), repeats),
            }
        )
    log("targets: the service")
    http, load = _over_http(circle, repeats, quick)
    png_seconds = _png_seconds(repeats)
    socp_ratios = [
        in_process["socp_circle"] / in_process["toppra_circle"],
        in_process["socp_four"] / in_process["toppra_four"],
    ]
    figures = _figures(in_process, http, png_seconds, floor_circle["seconds"], floor_n, socp_ratios)
    return {
        "quick": quick,
        "floor": {"circle": floor_circle, "n1000": floor_n, "growth": growth_floor},
        "in_process": in_process,
        "http": http,
        "load": load,
        "load_target_met": load["plans_per_second"] >= 40.0 and load["errors"] == 0,
        "socp_over_toppra": socp_ratios,
        "growth_waypoints": growth_waypoints,
        "growth_floor_exponent": _exponent(
            [g["gridpoints"] for g in growth_floor], [g["seconds"] for g in growth_floor]
        ),
        "growth_waypoints_exponent": _exponent(
            [g["waypoints"] for g in growth_waypoints], [g["seconds"] for g in growth_waypoints]
        ),
        "figures": figures,
    }


def _over_http(
    circle: np.ndarray, repeats: int, quick: bool
) -> tuple[dict[str, float], dict[str, Any]]:
    """The HTTP figures (median [s] by name) and the throughput at LOAD_CLIENTS (``_throughput``),
    from a server with its result cache off, so that every request solves."""
    circle_deg = np.degrees(circle).tolist()
    env = {**clean_env(), "SPM_CACHE_BYTES": "0"}
    with serve(env=env) as server:
        url = server.url
        http = {
            "toppra_circle": _http_median(
                url, [_request(_moved(circle_deg, k)) for k in range(repeats + 1)]
            ),
            "toppra_three": _http_median(
                url, [_request(_moved(THREE_DEG, k)) for k in range(3 * repeats + 1)]
            ),
            "collocation_four_time": _http_median(
                url,
                [_request(_moved(FOUR_DEG, k), "collocation") for k in range(repeats + 1)],
            ),
        }
        load = _throughput(url, QUICK_LOAD_PLANS if quick else LOAD_PLANS)
    return http, load


def _png_seconds(repeats: int) -> float:
    """Median time [s] of the PNG of a plan the server has just answered as JSON, with its result
    cache on, so that the PNG costs no solve (the first of ``repeats + 1`` unmeasured)."""
    with serve() as server:  # the cache on: a second format of a plan costs no solve
        bodies = [_request(_moved(FOUR_DEG, 10**5 + k)) for k in range(repeats + 1)]
        with httpx.Client(base_url=server.url, timeout=HTTP_TIMEOUT) as client:
            png = []
            for body in bodies:
                client.post("/v1/plan", json=body).raise_for_status()
                started = time.perf_counter()
                client.post("/v1/plan", json=body, headers={"Accept": "image/png"})
                png.append(time.perf_counter() - started)
        png_seconds = statistics.median(png[1:])
    return png_seconds


def _figures(
    in_process: dict[str, float],
    http: dict[str, float],
    png_seconds: float,
    floor_s: float,
    floor_n: dict[str, Any],
    socp_ratios: list[float],
) -> list[dict[str, Any]]:
    """Every figure of the module docstring as a ``_figure``, in the report's order: ``floor_s``
    [s] is the floor on the circle's grid, ``floor_n`` the floor at FLOOR_N gridpoints."""
    return [
        _figure(
            "toppra, eq. 30 circle, over HTTP",
            http["toppra_circle"],
            floor_s,
            "ratio to the floor on the same grid <= 2",
            http["toppra_circle"] <= 2 * floor_s,
        ),
        _figure(
            "toppra, eq. 30 circle, in-process", in_process["toppra_circle"], floor_s, "-", None
        ),
        _figure(
            "toppra, 3 waypoints, over HTTP, 1 client, p50",
            http["toppra_three"],
            floor_n["seconds"],
            f"below the floor at N = {FLOOR_N}",
            http["toppra_three"] < floor_n["seconds"],
        ),
        _figure(
            "collocation min-time, 4 waypoints, the same problem again, in-process",
            in_process["collocation_four_time"],
            floor_s,
            "-",
            None,
        ),
        _figure(
            "collocation min-time, 4 waypoints, cold (its NLP built first), in-process",
            in_process["collocation_four_time_cold"],
            floor_s,
            "-",
            None,
        ),
        _figure(
            "collocation min-time, 4 waypoints, over HTTP",
            http["collocation_four_time"],
            floor_s,
            "-",
            None,
        ),
        _figure(
            "collocation min-effort, eq. 30 in 2 s, the same problem again, in-process",
            in_process["collocation_circle_effort"],
            floor_s,
            "-",
            None,
        ),
        _figure(
            "socp, eq. 30 circle, in-process",
            in_process["socp_circle"],
            floor_s,
            "median socp / toppra <= 2",
            statistics.median(socp_ratios) <= 2.0,
        ),
        *(
            _figure(
                f"one verification of the toppra plan, {label}, in-process",
                in_process[f"verify_{name}"],
                floor_s,
                f"<= 1/10 of the plan ({1e3 * in_process[f'toppra_{name}']:.1f} ms)",
                in_process[f"verify_{name}"] <= 0.1 * in_process[f"toppra_{name}"],
            )
            for name, label in (("circle", "eq. 30 circle"), ("three", "3 waypoints"))
        ),
        _figure(
            "ruckig, eq. 30 (73 waypoints), in-process",
            in_process["ruckig_circle"],
            floor_s,
            "<= 100 ms",
            in_process["ruckig_circle"] <= 0.1,
        ),
        _figure(
            "PNG of a solved plan (cache), over HTTP",
            png_seconds,
            floor_s,
            "<= 300 ms",
            png_seconds <= 0.3,
        ),
    ]


def _figure(
    name: str, seconds: float, floor: float, target: str, met: bool | None
) -> dict[str, Any]:
    return {
        "name": name,
        "seconds": seconds,
        "ratio_to_floor": seconds / floor,
        "target": target,
        "met": met,
    }


def _exponent(sizes: list[float], times: list[float]) -> float:
    """The slope of log(time) against log(size): how the cost grows with the work."""
    return float(np.polyfit(np.log(sizes), np.log(times), 1)[0])


def render_markdown(results: dict[str, Any], level: int = 2) -> str:
    """The figures as a markdown table, with the floor, the load and the growth."""
    h = "#" * level
    floor = results["floor"]["circle"]
    lines = [
        f"{h} Speed against the floor",
        "",
        f"Floor: toppra's bare core (seidel, coefficients precomputed) on the circle's grid of "
        f"{floor['gridpoints']} points, {1e3 * floor['seconds']:.1f} ms in this run; at "
        f"N = {results['floor']['n1000']['gridpoints']}, "
        f"{1e3 * results['floor']['n1000']['seconds']:.1f} ms. Limits 2.5 N m and 2 rad/s, "
        "rigid_body; HTTP figures with the result cache off, median of repeated distinct plans.",
        "",
        "| figure | measured [ms] | / floor | target | met |",
        "|---|---|---|---|---|",
    ]
    for f in results["figures"]:
        met = "-" if f["met"] is None else ("yes" if f["met"] else "**no**")
        lines.append(
            f"| {f['name']} | {1e3 * f['seconds']:.1f} | {f['ratio_to_floor']:.2f} | "
            f"{f['target']} | {met} |"
        )
    load = results["load"]
    in_process = results.get("in_process", {})
    clarabel = in_process.get("socp_circle_clarabel", float("nan"))
    toppra = in_process.get("toppra_circle", float("nan"))
    lines += [
        "",
        f"At {load['clients']} clients on 2 cores: {load['plans_per_second']:.1f} plans/s of "
        f"distinct 3-waypoint toppra plans (target >= 40: "
        f"{'met' if results['load_target_met'] else '**not met**'}), p50 {load['p50_ms']:.0f} ms, "
        f"p99 {load['p99_ms']:.0f} ms, answers {load['statuses']}.",
        "",
        "socp / toppra at the same tolerance: "
        + ", ".join(f"{r:.2f}" for r in results["socp_over_toppra"])
        + " (circle, 4 waypoints); of the socp plan of the circle, "
        f"{1e3 * clarabel:.0f} ms are Clarabel's own solve ({clarabel / toppra:.2f}x the whole "
        "toppra plan): socp's floor is toppra's plan plus Clarabel's solve."
        + f" Growth: the floor as N^{results['growth_floor_exponent']:.2f}"
        f"; the toppra plan of the circle as K^{results['growth_waypoints_exponent']:.2f} in "
        "its waypoints ("
        + ", ".join(
            f"K = {g['waypoints']}: {1e3 * g['seconds']:.0f} ms"
            for g in results["growth_waypoints"]
        )
        + ").",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    import json
    import sys

    out = measure(quick="--quick" in sys.argv)
    print(render_markdown(out))
    print(json.dumps(out, indent=1, default=str)[:2000])
