"""The planners compared: ``python -m benchmarks.planners --out DIR``.

Every method plans the same problems under the same limits:

- Problems: the paper's two paths (eq. 29, the straight segment, as its 2 waypoints; eq. 30,
  the circle, as every EQ30_STRIDE-th of its 73 waypoints: 13, one every 30 deg, since the
  73-waypoint list makes the collocation NLP 144 intervals long), and ``--count`` seeded random
  waypoint lists (``random_problems``).
- Limit sets (``--limits``, names of LIMIT_SETS). Each method is given the limits it can hold:
  torque, velocity and acceleration for all; the jerk limit only to ``ruckig``, which needs it.
  ``toppra`` and ``socp`` cannot bound jerk (their acceleration jumps), and ``collocation`` is
  run without it so that its free path is compared with the fixed path under the same limits.
  Every trajectory is verified densely against the limits it was given.
- Runs per problem. Time-optimal: ``toppra``, ``socp``, ``collocation`` (free path between the
  waypoints), ``ruckig`` (jerk-limited, actuator space), and ``socp`` ``time_effort`` with
  EFFORT_WEIGHT. At equal duration ``T_eq = EQUAL_DURATION_FACTOR x`` the ``toppra`` time:
  ``collocation`` ``effort`` (minimum integral of |tau|^2 dt, free path), ``socp``
  ``peak_torque`` (minimax torque, fixed path) and the ``toppra`` motion slowed uniformly to
  ``T_eq`` (t -> t T_eq / T: the same path, every rate scaled by T / T_eq). The equal-duration
  runs are submitted when their problem's ``toppra`` run is done.

Summaries (``summarize``): the ``toppra`` vs ``socp`` gap on the same grid (the certificate of
``socp``), the time the free path saves (``1 - T_collocation / T_toppra``), the effort minimum
effort saves at ``T_eq`` over the slowed time-optimal motion and over ``peak_torque``
(``1 - E_collocation / E_other``), ``ruckig``'s time over ``toppra``'s, solve times, and
failures counted by run and by reason.

Tasks are top-level functions of plain data (``run_task``) submitted to any
``concurrent.futures.Executor``: a local process pool by default, a Dask cluster with
``--executor dask`` (``--scheduler ADDRESS``, or a local loopback cluster without one; its
workers must be able to import this project). One progress line per finished task goes to
stderr. Writes ``DIR/planners.json``, ``DIR/planners.md`` and PNG plots.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import importlib.util
import json
import math
import os
import socket
import statistics
import sys
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.kinematics import reachable
from planner.mechanism import DEFAULT_WORKING_MODE, TABLE1
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.path import ActuatorPath, make_path
from planner.path_timing import PathTiming
from planner.plain import plain
from planner.trajectory import Limits, Motion, MotionSequence, Trajectory

__all__ = [
    "EQUAL_DURATION_FACTOR",
    "LIMIT_SETS",
    "METHOD_ORDER",
    "Problem",
    "main",
    "paper_problems",
    "random_problems",
    "render_markdown",
    "run",
    "run_task",
    "summarize",
]

FloatArray = NDArray[np.float64]

LIMIT_SETS: dict[str, Limits] = {
    # torque [N m], velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3], per actuator
    "default": Limits((2.5, 2.5), (2.0, 2.0), (20.0, 20.0), (200.0, 200.0)),
    "strong": Limits((5.0, 5.0), (4.0, 4.0), (50.0, 50.0), (500.0, 500.0)),
    "gentle": Limits((2.0, 2.0), (1.0, 1.0), (10.0, 10.0), (100.0, 100.0)),
}
METHOD_ORDER = ("toppra", "socp", "collocation", "ruckig")
JERK_METHODS = ("ruckig",)  # the only methods given the jerk limit
EQUAL_DURATION_FACTOR = 1.5  # T_eq = this x the toppra time, for the equal-duration runs
EFFORT_WEIGHT = 0.1  # [1/(N^2 m^2)] of socp time_effort: T + w integral |tau|^2 dt
EQ30_STRIDE = 6  # eq. 30's 73 waypoints (every 5 deg) taken every 30 deg: 13 waypoints
RANDOM_BOX_DEG = 12.0  # [deg] random waypoints lie in this square (static torque < 1.6 N m)
RANDOM_WAYPOINTS = 4  # waypoints per random problem (one collocation NLP serves them all)
MIN_CHORD_DEG = 4.0  # [deg] consecutive random waypoints at least this far apart
MAX_STATIC_TORQUE = 1.8  # [N m] gravity alone along a random path stays below this
MAX_DRAWS = 1000  # random waypoint lists drawn per accepted problem at the most
DEFAULT_COUNT = 4  # random problems of the default run
DEFAULT_SEED = 0
DEFAULT_TIME_LIMIT = 60.0  # [s] budget of one plan
DEFAULT_WORKERS = 2


@dataclass(frozen=True)
class Problem:
    """A named waypoint list: ``waypoints`` (K, 2) [rad] as nested lists (plain data)."""

    name: str
    waypoints: list[list[float]]
    source: str


def paper_problems(names: Sequence[str] = ("eq29", "eq30")) -> list[Problem]:
    """The paper's paths as waypoint lists (module docstring)."""
    table = {
        "eq29": (EQ29_WAYPOINTS, "eq. 29: straight segment (10, -10) -> (-10, 10) deg"),
        "eq30": (
            EQ30_WAYPOINTS[::EQ30_STRIDE],
            f"eq. 30: circle of radius 10 deg, a waypoint every {5 * EQ30_STRIDE} deg",
        ),
    }
    return [Problem(n, table[n][0].tolist(), table[n][1]) for n in names]


def random_problems(
    count: int, seed: int, waypoints: int = RANDOM_WAYPOINTS, box_deg: float = RANDOM_BOX_DEG
) -> list[Problem]:
    """``count`` seeded random waypoint lists of ``waypoints`` reachable poses in a square of
    ``box_deg``, consecutive ones at least MIN_CHORD_DEG apart, whose spline stays in the
    workspace with a static torque below MAX_STATIC_TORQUE everywhere."""
    rng = np.random.default_rng(seed)
    problems: list[Problem] = []
    for k in range(count):
        for _ in range(MAX_DRAWS):
            phi = np.radians(rng.uniform(-box_deg, box_deg, (waypoints, 2)))
            if _acceptable(phi):
                break
        else:
            raise RuntimeError(f"no acceptable random problem in {MAX_DRAWS} draws")
        problems.append(Problem(f"random{k:02d}", phi.tolist(), f"seed {seed}, draw {k}"))
    return problems


def _acceptable(phi: FloatArray) -> bool:
    if not reachable(phi, TABLE1, DEFAULT_WORKING_MODE).all():
        return False
    if np.linalg.norm(np.diff(phi, axis=0), axis=1).min() < math.radians(MIN_CHORD_DEG):
        return False
    try:
        path = make_path(phi, "spline")
    except PlannerError:
        return False
    for piece in path.pieces:
        apath = ActuatorPath(piece, TABLE1, DEFAULT_WORKING_MODE, "rigid_body")
        s = np.linspace(0.0, piece.length, 400)
        if np.abs(apath.torque_coefficients(s).c).max() > MAX_STATIC_TORQUE:
            return False
    return True


# -- one task: plain data in, plain data out -------------------------------------------------


def _limits_dict(limits: Limits) -> dict[str, list[float] | None]:
    return {
        name: None if getattr(limits, name) is None else list(getattr(limits, name))
        for name in ("torque", "velocity", "acceleration", "jerk")
    }


def _limits_from(data: dict[str, Any]) -> Limits:
    def pair(name: str) -> tuple[float, float] | None:
        value = data.get(name)
        return None if value is None else (float(value[0]), float(value[1]))

    torque, velocity = pair("torque"), pair("velocity")
    assert torque is not None and velocity is not None
    return Limits(torque, velocity, pair("acceleration"), pair("jerk"))


def given_limits(method: str, limits: Limits) -> Limits:
    """The limits ``method`` is given: the jerk limit only for JERK_METHODS."""
    return limits if method in JERK_METHODS else replace(limits, jerk=None)


def _plan(spec: dict[str, Any], limits: Limits) -> Trajectory:
    """Plan through ``planner.plan`` when the method is registered there, else directly."""
    from planner.plan import METHODS, plan

    method = spec["method"]
    kwargs = {
        "objective": spec["objective"],
        "duration": spec.get("duration"),
        "effort_weight": spec.get("effort_weight", 0.0),
        "time_limit": spec["time_limit"],
    }
    if method in METHODS:
        return plan(spec["waypoints"], limits, method=method, **kwargs)
    from planner.problem import PlanProblem

    problem = PlanProblem(path=make_path(spec["waypoints"], "spline"), limits=limits, **kwargs)
    if method == "collocation":
        from planner.planners.collocation import plan_collocation

        return plan_collocation(problem)
    if method == "ruckig":
        from planner.planners.ruckig import plan_ruckig

        return plan_ruckig(problem)
    raise ValueError(f"unknown method {method!r}")


def _slowed(motion: Motion, factor: float) -> Motion:
    """``motion`` played 1 / factor times slower (factor <= 1): x scaled by factor^2."""
    if isinstance(motion, PathTiming):
        return PathTiming(motion.piece, motion.grid, motion.x * factor**2)
    if isinstance(motion, MotionSequence):
        return MotionSequence(tuple(_slowed(m, factor) for m in motion.parts))
    raise TypeError(f"cannot slow a {type(motion).__name__} uniformly")


def _measure(trajectory: Trajectory, limits: Limits) -> dict[str, Any]:
    check = trajectory.verify(limits)

    def peak(ratio: tuple[float, float] | None) -> float | None:
        return None if ratio is None else max(ratio)

    return {
        "duration": trajectory.duration,
        "effort": trajectory.effort(),
        "verify_ok": check.ok,
        "peak_torque_ratio": peak(check.max_torque_ratio),
        "peak_velocity_ratio": peak(check.max_velocity_ratio),
        "peak_acceleration_ratio": peak(check.max_acceleration_ratio),
        "peak_jerk_ratio": peak(check.max_jerk_ratio),
    }


_KEYS = ("problem", "limit_set", "method", "objective", "run", "duration_target")  # of a result
_FALLBACK_MODULES = {
    "collocation": "planner.planners.collocation",
    "ruckig": "planner.planners.ruckig",
}


def method_unavailable(method: str) -> str | None:
    """Why ``method`` cannot run here, or None when it can (registered in planner.plan, or its
    module importable)."""
    from planner.plan import METHODS

    if method in METHODS:
        return None
    module = _FALLBACK_MODULES.get(method)
    if module is not None and importlib.util.find_spec(module) is not None:
        return None
    return f"method {method!r} is not in planner.plan.METHODS and has no importable module"


def run_task(spec: dict[str, Any]) -> dict[str, Any]:
    """Plan one run of ``spec`` (plain data, see ``_specs``) and measure it; plain data out.

    A planner error is a result (``status`` "failed" with its type and message), not raised.
    """
    started = time.perf_counter()
    limits = given_limits(spec["method"], _limits_from(spec["limits"]))
    result: dict[str, Any] = {key: spec[key] for key in _KEYS}
    result.update(
        waypoints=len(spec["waypoints"]),
        given_limits=[k for k, v in _limits_dict(limits).items() if v is not None],
        worker=f"{socket.gethostname()}:{os.getpid()}",
    )
    try:
        trajectory = _plan(spec, limits)
    except PlannerError as error:
        result.update(
            status="failed",
            wall_time=time.perf_counter() - started,
            error={
                "type": type(error).__name__,
                "message": error.message,
                "field": error.field,
                "index": error.index,
            },
        )
        return plain(result)
    stats = trajectory.stats
    result.update(_measure(trajectory, limits))
    result.update(
        status="ok" if result["verify_ok"] else "failed",
        solve_time=stats.get("solve_time"),
        gridpoints=stats.get("gridpoints"),
        iterations=stats.get("iterations"),
        solver_status=stats.get("solver_status"),
        certificate=stats.get("certificate"),
        toppra_duration=stats.get("toppra_duration"),
        fallback=stats.get("fallback"),
        chaining=stats.get("chaining"),
    )
    if not result["verify_ok"]:
        result["error"] = {"type": "VerificationFailed", "message": "a limit is exceeded"}
    if spec.get("slow_factor"):
        target = trajectory.duration * float(spec["slow_factor"])
        slow = replace(
            trajectory,
            motion=_slowed(trajectory.motion, trajectory.duration / target),
            waypoint_times=trajectory.waypoint_times * (target / trajectory.duration),
        )
        result["slowed"] = _measure(slow, limits)
    result["wall_time"] = time.perf_counter() - started
    return plain(result)


# -- the batch ---------------------------------------------------------------------------------


def _spec(
    problem: Problem,
    limit_set: str,
    limits: Limits,
    method: str,
    objective: str,
    run: str,
    time_limit: float,
    **extra: Any,
) -> dict[str, Any]:
    spec = {
        "problem": problem.name,
        "waypoints": problem.waypoints,
        "limit_set": limit_set,
        "limits": _limits_dict(limits),
        "method": method,
        "objective": objective,
        "run": run,
        "duration_target": extra.get("duration"),
        "time_limit": time_limit,
    }
    spec.update(extra)
    return spec


def _first_specs(
    problem: Problem, limit_set: str, limits: Limits, methods: Sequence[str], time_limit: float
) -> list[dict[str, Any]]:
    """The runs that need nothing else: every method's time optimum, socp's time_effort."""
    specs = []
    for method in methods:
        extra: dict[str, Any] = {"slow_factor": EQUAL_DURATION_FACTOR} if method == "toppra" else {}
        specs.append(_spec(problem, limit_set, limits, method, "time", "time", time_limit, **extra))
        if method == "socp":
            specs.append(
                _spec(
                    problem,
                    limit_set,
                    limits,
                    "socp",
                    "time_effort",
                    "time_effort",
                    time_limit,
                    effort_weight=EFFORT_WEIGHT,
                )
            )
    return specs


def _equal_duration_specs(
    toppra_spec: dict[str, Any], toppra_duration: float, methods: Sequence[str]
) -> list[dict[str, Any]]:
    """The runs at T_eq, once the problem's toppra time is known."""
    duration = EQUAL_DURATION_FACTOR * toppra_duration
    out = []
    for method, objective in (("collocation", "effort"), ("socp", "peak_torque")):
        if method in methods:
            spec = {k: v for k, v in toppra_spec.items() if k != "slow_factor"}
            spec.update(
                method=method,
                objective=objective,
                run=f"{objective}@T_eq",
                duration=duration,
                duration_target=duration,
            )
            out.append(spec)
    return out


def _equal_duration_count(methods: Sequence[str]) -> int:
    return ("collocation" in methods) + ("socp" in methods)


def execute(
    executor: cf.Executor,
    problems: Sequence[Problem],
    limit_sets: dict[str, Limits],
    methods: Sequence[str] = METHOD_ORDER,
    time_limit: float = DEFAULT_TIME_LIMIT,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run every task on ``executor``; the results in submission order."""
    started = time.perf_counter()
    pending: dict[cf.Future[dict[str, Any]], tuple[int, dict[str, Any]]] = {}
    results: dict[int, dict[str, Any]] = {}
    order = 0
    first = [
        spec
        for name, limits in limit_sets.items()
        for problem in problems
        for spec in _first_specs(problem, name, limits, methods, time_limit)
    ]
    total = len(first) + _equal_duration_count(methods) * len(problems) * len(limit_sets) * (
        "toppra" in methods
    )

    unavailable = {m: method_unavailable(m) for m in methods}
    failed = 0

    def submit(spec: dict[str, Any]) -> None:
        nonlocal order
        reason = unavailable[spec["method"]]
        if reason is None:
            pending[executor.submit(run_task, spec)] = (order, spec)
        else:
            results[order] = {key: spec[key] for key in _KEYS}
            results[order].update(status="skipped", error={"type": "Skipped", "message": reason})
            if progress:
                _progress(len(results), total, failed, started, results[order])
        order += 1

    for spec in first:
        submit(spec)
    while pending:
        done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
        for future in done:
            index, spec = pending.pop(future)
            try:
                result = future.result()
            except Exception as error:  # a task that crashed, not a planner error
                result = {key: spec[key] for key in _KEYS}
                result.update(
                    status="failed",
                    error={"type": type(error).__name__, "message": str(error)},
                )
            results[index] = result
            failed += result["status"] != "ok"
            if spec["method"] == "toppra":
                if result["status"] == "ok":
                    for follow in _equal_duration_specs(spec, result["duration"], methods):
                        submit(follow)
                else:
                    total -= _equal_duration_count(methods)
            if progress:
                _progress(len(results), total, failed, started, result)
    return [results[k] for k in sorted(results)]


def _progress(done: int, total: int, failed: int, started: float, result: dict[str, Any]) -> None:
    what = f"{result['limit_set']}/{result['problem']} {result['method']} {result['run']}"
    if result["status"] == "ok":
        outcome = f"ok T = {result['duration']:.4f} s"
    elif result["status"] == "skipped":
        outcome = f"skipped ({result['error']['message']})"
    else:
        outcome = f"FAILED {result.get('error', {}).get('type', '?')}"
    wall = result.get("wall_time")
    took = f" in {wall:.2f} s" if wall is not None else ""
    print(
        f"[{done}/{total}] {what}: {outcome}{took} "
        f"({failed} failed, {time.perf_counter() - started:.1f} s elapsed)",
        file=sys.stderr,
        flush=True,
    )


# -- summaries ---------------------------------------------------------------------------------


def _median(values: Sequence[float]) -> float | None:
    return statistics.median(values) if values else None


def _spread(values: Sequence[float]) -> dict[str, float | None]:
    return {
        "median": _median(values),
        "min": min(values) if values else None,
        "max": max(values) if values else None,
        "count": len(values),
    }


def summarize(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The comparisons of the module docstring, per limit set."""
    summary: dict[str, Any] = {}
    for limit_set in dict.fromkeys(r["limit_set"] for r in results):
        rows = [r for r in results if r["limit_set"] == limit_set]
        ok = {(r["problem"], r["method"], r["run"]): r for r in rows if r["status"] == "ok"}
        problems = list(dict.fromkeys(r["problem"] for r in rows))

        def get(problem: str, method: str, run: str) -> dict[str, Any] | None:
            return ok.get((problem, method, run))  # noqa: B023 (used in this iteration only)

        gaps, savings, ruckig, effort_ratio, te_time, te_effort = {}, {}, {}, {}, {}, {}
        equal: dict[str, dict[str, Any]] = {}
        for p in problems:
            top = get(p, "toppra", "time")
            socp = get(p, "socp", "time")
            if socp and socp.get("certificate"):
                gaps[p] = socp["certificate"]["relative_gap"]
            if top is None:
                continue
            col = get(p, "collocation", "time")
            if col:
                savings[p] = 1.0 - col["duration"] / top["duration"]
            ruck = get(p, "ruckig", "time")
            if ruck:
                ruckig[p] = ruck["duration"] / top["duration"]
            te = get(p, "socp", "time_effort")
            if te:
                te_time[p] = te["duration"] / top["duration"]
                te_effort[p] = te["effort"] / top["effort"]
            slow = top.get("slowed")
            eff = get(p, "collocation", "effort@T_eq")
            peak = get(p, "socp", "peak_torque@T_eq")
            entry: dict[str, Any] = {
                "duration": EQUAL_DURATION_FACTOR * top["duration"],
                "toppra_slowed": slow,
                "socp_peak_torque": None if peak is None else _brief(peak),
                "collocation_effort": None if eff is None else _brief(eff),
            }
            if eff and slow:
                entry["saving_vs_slowed"] = 1.0 - eff["effort"] / slow["effort"]
                effort_ratio[p] = entry["saving_vs_slowed"]
            if eff and peak:
                entry["saving_vs_peak_torque"] = 1.0 - eff["effort"] / peak["effort"]
            if peak and slow:
                entry["peak_torque_vs_slowed"] = 1.0 - peak["effort"] / slow["effort"]
            equal[p] = entry
        failures = [r for r in rows if r["status"] == "failed"]
        skipped = [r for r in rows if r["status"] == "skipped"]
        solve: dict[str, Any] = {}
        for r in rows:
            if r["status"] == "ok" and r.get("solve_time") is not None:
                solve.setdefault(f"{r['method']} {r['run']}", []).append(r["solve_time"])
        summary[limit_set] = {
            "certificate": {
                "per_problem": gaps,
                "max_abs_relative_gap": max((abs(g) for g in gaps.values()), default=None),
            },
            "free_path_saving": {"per_problem": savings, **_spread(list(savings.values()))},
            "ruckig_over_toppra": {"per_problem": ruckig, **_spread(list(ruckig.values()))},
            "time_effort": {
                "effort_weight": EFFORT_WEIGHT,
                "duration_over_toppra": _spread(list(te_time.values())),
                "effort_over_toppra": _spread(list(te_effort.values())),
            },
            "equal_duration": {
                "factor": EQUAL_DURATION_FACTOR,
                "per_problem": equal,
                "saving_vs_slowed": _spread(list(effort_ratio.values())),
                "saving_vs_peak_torque": _spread(
                    [
                        e["saving_vs_peak_torque"]
                        for e in equal.values()
                        if "saving_vs_peak_torque" in e
                    ]
                ),
            },
            "solve_time": {k: _spread(v) for k, v in solve.items()},
            "runs": len(rows),
            "succeeded": len(rows) - len(failures) - len(skipped),
            "skipped": {
                "count": len(skipped),
                "reasons": sorted({r["error"]["message"] for r in skipped}),
            },
            "failures": {
                "count": len(failures),
                "by_run": dict(Counter(f"{r['method']} {r['run']}" for r in failures)),
                "by_reason": dict(Counter(r.get("error", {}).get("type", "?") for r in failures)),
                "list": [
                    {
                        "problem": r["problem"],
                        "run": f"{r['method']} {r['run']}",
                        "type": r.get("error", {}).get("type"),
                        "message": r.get("error", {}).get("message"),
                    }
                    for r in failures
                ],
            },
        }
    return summary


def _brief(row: dict[str, Any]) -> dict[str, Any]:
    keys = ("duration", "effort", "peak_torque_ratio", "peak_velocity_ratio", "verify_ok")
    return {k: row.get(k) for k in keys}


# -- report ------------------------------------------------------------------------------------


def _num(value: float | None, digits: int = 4) -> str:
    return "–" if value is None else f"{value:.{digits}g}"


def _pct(value: float | None, digits: int = 1) -> str:
    return "–" if value is None else f"{100 * value:.{digits}f} %"


def _spread_text(s: dict[str, Any], pct: bool = True) -> str:
    if not s.get("count"):
        return "–"
    f = _pct if pct else _num
    return f"{f(s['median'])} (min {f(s['min'])}, max {f(s['max'])}; n = {s['count']})"


def render_markdown(results: dict[str, Any], detail: bool = True, level: int = 1) -> str:
    """``planners.md`` from the results dictionary; ``detail`` adds the table of every run.
    ``level``: the markdown level of the title."""
    h = "#" * level
    settings = results["settings"]
    lines = [
        f"{h} The planners compared",
        "",
        f"Generated by `python -m benchmarks.planners` in {results['runtime']:.1f} s "
        f"({settings['executor']}; {len(results['runs'])} runs). "
        f"Problems: {', '.join(p['name'] for p in results['problems'])} "
        f"(random: seed {settings['seed']}, {settings['random_waypoints']} waypoints in a "
        f"±{settings['random_box_deg']:g} deg square). The jerk limit is given to "
        f"{', '.join(JERK_METHODS)} only; the others are given torque, velocity and acceleration "
        f"limits. Equal duration T_eq = {settings['equal_duration_factor']:g} × the toppra time. "
        "Effort = ∫|τ|² dt [N² m² s]; peak ratios are the largest |value| / limit from the "
        "dense verification.",
        "",
    ]
    for name, lim in settings["limit_sets"].items():
        summary = results["summary"][name]
        lines += [
            f"{h}# Limit set `{name}`",
            "",
            f"torque {lim['torque']} N m, velocity {lim['velocity']} rad/s, acceleration "
            f"{lim['acceleration']} rad/s², jerk {lim['jerk']} rad/s³. "
            f"{summary['succeeded']} of {summary['runs']} runs succeeded.",
            "",
            "| Summary | Value |",
            "|---|---|",
            "| toppra vs socp on the same grid, largest relative gap | "
            f"{_num(summary['certificate']['max_abs_relative_gap'], 3)} |",
            "| time the free path saves, 1 − T_collocation / T_toppra | "
            f"{_spread_text(summary['free_path_saving'])} |",
            "| ruckig (jerk-limited) time / toppra time | "
            f"{_spread_text(summary['ruckig_over_toppra'], pct=False)} |",
            f"| effort saved at T_eq by collocation effort vs toppra slowed to T_eq | "
            f"{_spread_text(summary['equal_duration']['saving_vs_slowed'])} |",
            f"| effort saved at T_eq by collocation effort vs socp peak_torque | "
            f"{_spread_text(summary['equal_duration']['saving_vs_peak_torque'])} |",
            f"| socp time_effort (w = {EFFORT_WEIGHT:g}): time / toppra time | "
            f"{_spread_text(summary['time_effort']['duration_over_toppra'], pct=False)} |",
            "| socp time_effort: effort / toppra effort | "
            f"{_spread_text(summary['time_effort']['effort_over_toppra'], pct=False)} |",
            f"| failures | {summary['failures']['count']} "
            f"{_counts(summary['failures']['by_reason'])} |",
            f"| skipped | {summary['skipped']['count']} "
            f"{'; '.join(summary['skipped']['reasons'])} |",
            "",
        ]
        lines += _time_table(results, name) + _equal_table(summary) + _solve_table(summary)
        if summary["failures"]["list"]:
            lines += ["Failures:", ""]
            lines += [
                f"- {f['problem']} {f['run']}: {f['type']}: {f['message']}"
                for f in summary["failures"]["list"]
            ]
            lines.append("")
    if detail:
        lines += _detail_table(results, level)
    figures = results.get("figures", {})
    if figures and detail:
        lines += [f"{h}# Figures", ""]
        lines += [f"![{caption}]({name})" for name, caption in figures.items()]
        lines.append("")
    return "\n".join(lines)


def _counts(counter: dict[str, int]) -> str:
    return "(" + ", ".join(f"{k}: {v}" for k, v in counter.items()) + ")" if counter else ""


def _time_table(results: dict[str, Any], limit_set: str) -> list[str]:
    rows = {
        (r["problem"], r["method"], r["run"]): r
        for r in results["runs"]
        if r["limit_set"] == limit_set
    }
    columns = [
        ("toppra", "time"),
        ("socp", "time"),
        ("collocation", "time"),
        ("ruckig", "time"),
        ("socp", "time_effort"),
    ]
    head = "| Problem | waypoints | " + " | ".join(f"{m} {r}" for m, r in columns) + " |"
    lines = ["Time-optimal durations [s]:", "", head, "|---|---|" + "---|" * len(columns)]
    for p in results["problems"]:
        cells = []
        for m, run in columns:
            r = rows.get((p["name"], m, run))
            cells.append(
                "–" if r is None else (f"{r['duration']:.4f}" if r["status"] == "ok" else "failed")
            )
        lines.append(f"| {p['name']} | {len(p['waypoints'])} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _equal_table(summary: dict[str, Any]) -> list[str]:
    eq = summary["equal_duration"]["per_problem"]
    if not eq:
        return []
    lines = [
        "Effort [N² m² s] and peak torque ratio at equal duration T_eq:",
        "",
        "| Problem | T_eq [s] | toppra slowed | socp peak_torque | collocation effort | "
        "saving vs slowed | saving vs peak_torque |",
        "|---|---|---|---|---|---|---|",
    ]
    for p, e in eq.items():

        def cell(row: dict[str, Any] | None) -> str:
            if row is None:
                return "–"
            return f"{row['effort']:.4g} (τ {row['peak_torque_ratio']:.3f})"

        lines.append(
            f"| {p} | {e['duration']:.4f} | {cell(e['toppra_slowed'])} | "
            f"{cell(e['socp_peak_torque'])} | {cell(e['collocation_effort'])} | "
            f"{_pct(e.get('saving_vs_slowed'))} | {_pct(e.get('saving_vs_peak_torque'))} |"
        )
    return [*lines, ""]


def _solve_table(summary: dict[str, Any]) -> list[str]:
    lines = ["Solve time [s] per run:", "", "| Run | median | max | n |", "|---|---|---|---|"]
    for run, s in summary["solve_time"].items():
        lines.append(f"| {run} | {s['median']:.3g} | {s['max']:.3g} | {s['count']} |")
    return [*lines, ""]


def _detail_table(results: dict[str, Any], level: int) -> list[str]:
    lines = [
        f"{'#' * level}# Every run",
        "",
        "| Limits | Problem | Method | Run | Status | T [s] | Effort | τ ratio | v ratio | "
        "solve [s] | reason |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["runs"]:
        reason = ""
        if r["status"] != "ok":
            err = r.get("error", {})
            reason = f"{err.get('type')}: {err.get('message')}".replace("|", "/")
        lines.append(
            f"| {r['limit_set']} | {r['problem']} | {r['method']} | {r['run']} | {r['status']} | "
            f"{_num(r.get('duration'), 5)} | {_num(r.get('effort'))} | "
            f"{_num(r.get('peak_torque_ratio'), 4)} | {_num(r.get('peak_velocity_ratio'), 4)} | "
            f"{_num(r.get('solve_time'), 3)} | {reason} |"
        )
    return [*lines, ""]


# -- plots -------------------------------------------------------------------------------------


def plot_durations(results: dict[str, Any], limit_set: str, path: Path) -> None:
    """Bars: the time-optimal duration of every method on every problem."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [("toppra", "time"), ("socp", "time"), ("collocation", "time"), ("ruckig", "time")]
    runs.append(("socp", "time_effort"))
    rows = {
        (r["problem"], r["method"], r["run"]): r
        for r in results["runs"]
        if r["limit_set"] == limit_set and r["status"] == "ok"
    }
    names = [p["name"] for p in results["problems"]]
    width = 0.8 / len(runs)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(names) + 2), 4.0))
    for k, (method, run) in enumerate(runs):
        values = [
            rows[(n, method, run)]["duration"] if (n, method, run) in rows else np.nan
            for n in names
        ]
        ax.bar(
            np.arange(len(names)) + (k - len(runs) / 2 + 0.5) * width,
            values,
            width,
            label=f"{method} {run}",
        )
    ax.set_xticks(np.arange(len(names)), names)
    ax.set_ylabel("duration [s]")
    ax.set_title(f"Time-optimal duration per method (limits '{limit_set}')")
    ax.legend(fontsize=8, ncol=3)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_effort_duration(results: dict[str, Any], limit_set: str, path: Path) -> None:
    """Scatter: effort against duration, both relative to the problem's toppra run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in results["runs"] if r["limit_set"] == limit_set and r["status"] == "ok"]
    top = {r["problem"]: r for r in rows if r["method"] == "toppra"}
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    markers = "osD^vP*X"
    series: dict[str, list[tuple[float, float]]] = {}
    for r in rows:
        t = top.get(r["problem"])
        if t is None:
            continue
        series.setdefault(f"{r['method']} {r['run']}", []).append(
            (r["duration"] / t["duration"], r["effort"] / t["effort"])
        )
        if r["method"] == "toppra" and r.get("slowed"):
            s = r["slowed"]
            series.setdefault("toppra slowed to T_eq", []).append(
                (s["duration"] / t["duration"], s["effort"] / t["effort"])
            )
    for k, (label, points) in enumerate(series.items()):
        xy = np.array(points)
        ax.scatter(xy[:, 0], xy[:, 1], marker=markers[k % len(markers)], label=label, alpha=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("duration / toppra duration [-]")
    ax.set_ylabel("effort / toppra effort [-]  (effort = ∫|τ|² dt)")
    ax.set_title(f"Effort against duration (limits '{limit_set}')")
    ax.axvline(EQUAL_DURATION_FACTOR, color="0.6", ls="--", lw=0.8)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_solve_times(results: dict[str, Any], path: Path) -> None:
    """Strip plot: solve time of every successful run, per method and run, log scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[float]] = {}
    for r in results["runs"]:
        if r["status"] == "ok" and r.get("solve_time"):
            groups.setdefault(f"{r['method']}\n{r['run']}", []).append(r["solve_time"])
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(groups)), 4.0))
    rng = np.random.default_rng(0)
    for k, values in enumerate(groups.values()):
        ax.scatter(k + rng.uniform(-0.15, 0.15, len(values)), values, s=16, alpha=0.8)
    ax.set_xticks(range(len(groups)), list(groups), fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("solve time [s]")
    ax.set_title("Solve time per run (each point a problem)")
    ax.grid(axis="y", alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_plots(results: dict[str, Any], out: Path) -> dict[str, str]:
    """Every plot into ``out``; {file name: caption}."""
    figures: dict[str, str] = {}
    for name in results["settings"]["limit_sets"]:
        file = f"planners_durations_{name}.png"
        plot_durations(results, name, out / file)
        figures[file] = f"Time-optimal duration per method and problem (limits '{name}')"
        file = f"planners_effort_duration_{name}.png"
        plot_effort_duration(results, name, out / file)
        figures[file] = f"Effort against duration, relative to toppra (limits '{name}')"
    plot_solve_times(results, out / "planners_solve_times.png")
    figures["planners_solve_times.png"] = "Solve time of every run"
    return figures


# -- entry point -------------------------------------------------------------------------------


@contextmanager
def make_executor(
    kind: str, workers: int, scheduler: str | None
) -> Iterator[tuple[cf.Executor, str]]:
    """A process pool, or the executor of a Dask client (``scheduler``, or a local cluster)."""
    if kind == "process":
        with cf.ProcessPoolExecutor(max_workers=workers) as pool:
            yield pool, f"process pool of {workers}"
        return
    if kind != "dask":
        raise ValueError(f"unknown executor {kind!r}")
    from distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler) as client:  # type: ignore[no-untyped-call]
            yield client.get_executor(pure=False), f"dask cluster at {scheduler}"
        return
    with (
        LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        Client(cluster) as client,  # type: ignore[no-untyped-call]
    ):
        yield client.get_executor(pure=False), f"local dask cluster of {workers}"


def run(
    out: Path,
    executor: cf.Executor,
    problems: Sequence[Problem],
    limit_sets: dict[str, Limits],
    methods: Sequence[str] = METHOD_ORDER,
    time_limit: float = DEFAULT_TIME_LIMIT,
    settings: dict[str, Any] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the batch on ``executor``; write planners.json, planners.md and plots into ``out``."""
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    runs = execute(executor, problems, limit_sets, methods, time_limit, progress)
    results: dict[str, Any] = {
        "settings": {
            "methods": list(methods),
            "limit_sets": {k: _limits_dict(v) for k, v in limit_sets.items()},
            "jerk_methods": list(JERK_METHODS),
            "equal_duration_factor": EQUAL_DURATION_FACTOR,
            "effort_weight": EFFORT_WEIGHT,
            "time_limit": time_limit,
            "random_box_deg": RANDOM_BOX_DEG,
            "eq30_stride": EQ30_STRIDE,
            "executor": type(executor).__name__,
            "workers": None,
            "seed": None,
            "count": None,
            "random_waypoints": RANDOM_WAYPOINTS,
            **(settings or {}),
        },
        "problems": [
            {"name": p.name, "source": p.source, "waypoints": p.waypoints} for p in problems
        ],
        "runs": runs,
        "summary": summarize(runs),
    }
    results["figures"] = write_plots(results, out)
    results["runtime"] = time.perf_counter() - started
    results = plain(results)
    (out / "planners.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "planners.md").write_text(render_markdown(results))
    return results


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.planners",
        description="Every planner on the same problems: success, duration, effort, limits.",
    )
    parser.add_argument("--out", type=Path, required=True, help="directory for json, md, png")
    parser.add_argument("--count", type=int, default=DEFAULT_COUNT, help="random problems")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help="of the random problems")
    parser.add_argument(
        "--waypoints", type=int, default=RANDOM_WAYPOINTS, help="per random problem (>= 2)"
    )
    parser.add_argument(
        "--paper-paths",
        nargs="*",
        choices=("eq29", "eq30"),
        default=["eq29", "eq30"],
        help="the paper's paths to include (none: give the flag alone)",
    )
    parser.add_argument(
        "--limits", nargs="+", choices=sorted(LIMIT_SETS), default=["default"], help="limit sets"
    )
    parser.add_argument("--methods", nargs="+", choices=METHOD_ORDER, default=list(METHOD_ORDER))
    parser.add_argument("--time-limit", type=float, default=DEFAULT_TIME_LIMIT, help="[s]")
    parser.add_argument("--executor", choices=("process", "dask"), default="process")
    parser.add_argument("--scheduler", help="Dask scheduler address (default: a local cluster)")
    parser.add_argument("--workers", type=int, default=DEFAULT_WORKERS, help="local workers")
    args = parser.parse_args(argv)
    if args.waypoints < 2:
        parser.error("--waypoints must be at least 2")
    problems = paper_problems(args.paper_paths) + random_problems(
        args.count, args.seed, args.waypoints
    )
    limit_sets = {name: LIMIT_SETS[name] for name in args.limits}
    with make_executor(args.executor, args.workers, args.scheduler) as (executor, label):
        results = run(
            args.out,
            executor,
            problems,
            limit_sets,
            args.methods,
            args.time_limit,
            settings={
                "executor": label,
                "workers": args.workers,
                "seed": args.seed,
                "count": args.count,
                "random_waypoints": args.waypoints,
            },
        )
    status = Counter(r["status"] for r in results["runs"])
    print(
        f"wrote planners.json, planners.md and {len(results['figures'])} figures to {args.out} "
        f"in {results['runtime']:.1f} s ({len(results['runs'])} runs, {status['failed']} failed, "
        f"{status['skipped']} skipped)",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
