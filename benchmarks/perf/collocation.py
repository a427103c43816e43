"""Collocation on problems new to the process (section "collocation_new" of ``benchmarks.perf``).

``bench_new_problems`` plans, in this process, PROBLEMS seeded problems of each kind of
``KINDS``, every one new (its own waypoints: drawn within +-WAYPOINT_BOX deg, 4 of them, or
eq. 30's circle turned by a drawn angle), after the warm-up the service's solver processes run
(``planner.planners.collocation.warm_up``): so the NLPs of the warm-up's structures are built,
nothing else. Each plan is timed (wall and CPU); the first of a kind is reported apart (what the
first request of a kind costs after the warm-up), the median and the worst over the rest, with
the fallbacks and errors counted and each kind's targets (2 cores) checked. ``render_markdown``
writes the section's table in ``benchmarks.perf.report``'s style. ``--quick``: the minimum-time
kind only, QUICK_PROBLEMS problems, its one structure warmed.
"""

from __future__ import annotations

import math
import os
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.model.mechanism import TABLE1, Mechanism
from planner.paper_motions import EQ30_WAYPOINTS
from planner.planning import plan
from planner.problem import PlanInput
from planner.trajectory import Limits

__all__ = [
    "KINDS",
    "PROBLEMS",
    "QUICK_PROBLEMS",
    "bench_new_problems",
    "headline_markdown",
    "render_markdown",
]

FloatArray = NDArray[np.float64]

PROBLEMS = 20  # seeded new problems per kind
QUICK_PROBLEMS = 3
SEED = 2027  # of the draws
WAYPOINT_BOX = 12.0  # [deg] waypoints drawn within +- this (both angles)
MIN_CHORD = 2.0  # [deg] consecutive drawn waypoints at least this far apart
DURATION = 2.0  # [s] of the effort and peak-torque problems
TIME_LIMIT = 60.0  # [s] each plan's budget: 2 x the default, so a slow one is seen, not cut
_DEG = math.pi / 180.0

BASE = Limits((2.5, 2.5), (2.0, 2.0))  # [N m], [rad/s]: the paper's Table 1 mechanism
JERK = Limits((2.5, 2.5), (2.0, 2.0), (2000 * _DEG,) * 2, (40000 * _DEG,) * 2)  # + [rad/s^2, s^3]
USER_MECH = Mechanism(alpha1=35 * _DEG, alpha2=40 * _DEG, beta=45 * _DEG, mass=8.0)
USER = Limits((6.0, 6.0), (3.0, 3.0), (50.0, 50.0), (1000.0, 1000.0))


@dataclass(frozen=True)
class Kind:
    """One kind of problem and its targets [s] on 2 cores (None: none)."""

    label: str
    objective: str
    limits: Limits
    mech: Mechanism = TABLE1
    circle: bool = False  # eq. 30's circle turned, else 4 drawn waypoints
    median_target: float | None = None
    worst_target: float | None = None
    no_fallback: bool = False


KINDS: tuple[Kind, ...] = (
    Kind("min-time, 4 waypoints", "time", BASE, median_target=0.15, worst_target=0.45),
    Kind(
        "min-time, jerk-limited",
        "time",
        JERK,
        median_target=0.4,
        worst_target=1.2,
        no_fallback=True,
    ),
    Kind("peak torque in 2 s, jerk-limited", "peak_torque", JERK, worst_target=2.0),
    Kind("effort in 2 s, jerk-limited", "effort", JERK, worst_target=2.0),
    Kind("eq. 30 turned, effort in 2 s", "effort", BASE, circle=True, median_target=0.3),
    Kind("user's mechanism, min-time", "time", USER, USER_MECH, no_fallback=True),
    Kind("user's mechanism, effort in 2 s", "effort", USER, USER_MECH, no_fallback=True),
    Kind("user's mechanism, peak torque in 2 s", "peak_torque", USER, USER_MECH, no_fallback=True),
)
FIRST_TARGET = 1.0  # [s] the first request of a kind after the warm-up, at the most


def _waypoints(rng: np.random.Generator, kind: Kind) -> FloatArray:
    """A new problem's waypoints [rad]: eq. 30's circle turned by a drawn angle, or 4 drawn
    within +-WAYPOINT_BOX deg, consecutive ones at least MIN_CHORD apart."""
    if kind.circle:
        angle = rng.uniform(0.0, 2.0 * math.pi)
        c, s = math.cos(angle), math.sin(angle)
        return EQ30_WAYPOINTS @ np.array([[c, s], [-s, c]])
    while True:
        points = rng.uniform(-WAYPOINT_BOX, WAYPOINT_BOX, (4, 2))
        if np.linalg.norm(np.diff(points, axis=0), axis=1).min() > MIN_CHORD:
            return points * _DEG


def _request(kind: Kind, waypoints: FloatArray) -> PlanInput:
    duration = None if kind.objective == "time" else DURATION
    return PlanInput(
        waypoints,
        kind.limits,
        method="collocation",
        objective=kind.objective,
        duration=duration,
        mech=kind.mech,
        time_limit=TIME_LIMIT,
    )


def _timed(request: PlanInput) -> dict[str, Any]:
    """One plan: wall and CPU seconds, and what came back (or the error)."""
    wall, cpu = time.perf_counter(), time.process_time()
    try:
        trajectory = plan(request)
    except PlannerError as error:
        return {
            "seconds": time.perf_counter() - wall,
            "cpu_seconds": time.process_time() - cpu,
            "error": f"{type(error).__name__}: {error.message}",
        }
    stats = trajectory.stats
    return {
        "seconds": time.perf_counter() - wall,
        "cpu_seconds": time.process_time() - cpu,
        "duration": trajectory.duration,
        "objective_value": stats.get("objective_value"),
        "iterations": stats.get("total_iterations"),
        "tightenings": stats.get("tightenings"),
        "fallback": stats.get("fallback"),
        "rescued": bool(stats.get("exact_hessian_rescue")),
    }


def _summary(kind: Kind, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """A kind's figures: the first plan apart, the median and worst of the rest, its counts
    and whether each target was met."""
    rest = rows[1:] or rows
    seconds = [r["seconds"] for r in rest]
    median, worst = statistics.median(seconds), max(seconds)
    fallbacks = sum(r.get("fallback") is not None for r in rows)
    errors = sum("error" in r for r in rows)
    checks = {
        "median": None if kind.median_target is None else median <= kind.median_target,
        "worst": None if kind.worst_target is None else worst <= kind.worst_target,
        "no_fallback": None if not kind.no_fallback else fallbacks == 0 and errors == 0,
        "first": rows[0]["seconds"] <= FIRST_TARGET,
    }
    iterations = [r["iterations"] for r in rows if r.get("iterations") is not None]
    return {
        "kind": kind.label,
        "objective": kind.objective,
        "problems": len(rows),
        "first": rows[0]["seconds"],
        "median": median,
        "worst": worst,
        "median_cpu": statistics.median(r["cpu_seconds"] for r in rest),
        "fallbacks": fallbacks,
        "errors": errors,
        "rescued": sum(r.get("rescued", False) for r in rows),
        "median_iterations": statistics.median(iterations) if iterations else None,
        "targets": {
            "median": kind.median_target,
            "worst": kind.worst_target,
            "no_fallback": kind.no_fallback,
            "first": FIRST_TARGET,
        },
        "met": checks,
        "rows": rows,
    }


def bench_new_problems(quick: bool, log: Callable[[str], None]) -> dict[str, Any]:
    """The section: the warm-up, then every kind's seeded new problems (module docstring)."""
    from planner.planners.collocation import WARM_UP_STRUCTURES, warm_up

    structures = WARM_UP_STRUCTURES[:1] if quick else WARM_UP_STRUCTURES
    kinds = KINDS[:1] if quick else KINDS
    count = QUICK_PROBLEMS if quick else PROBLEMS
    load_before = os.getloadavg()
    started = time.perf_counter()
    warm_up(structures)
    warm = time.perf_counter() - started
    log(f"collocation_new: warm-up of {len(structures)} structures in {warm:.1f} s")
    rng = np.random.default_rng(SEED)
    summaries = []
    for kind in kinds:
        rows = [_timed(_request(kind, _waypoints(rng, kind))) for _ in range(count)]
        summary = _summary(kind, rows)
        summaries.append(summary)
        log(
            f"collocation_new: {kind.label}: first {summary['first']:.3f} s, median "
            f"{summary['median']:.3f} s, worst {summary['worst']:.3f} s, "
            f"{summary['fallbacks']} fallbacks, {summary['errors']} errors"
        )
    return {
        "problems_per_kind": count,
        "seed": SEED,
        "warm_up_structures": [[*s[:2], list(s[2])] for s in structures],
        "warm_up_seconds": warm,
        "load_average": {"before": list(load_before), "after": list(os.getloadavg())},
        "kinds": summaries,
    }


def _ms(value: float | None) -> str:
    return "–" if value is None else f"{value * 1e3:.0f}"


def _target(summary: dict[str, Any]) -> str:
    """The kind's targets and whether each was met, as text."""
    targets, met = summary["targets"], summary["met"]
    parts = []
    for name, text in (
        ("median", f"median <= {_ms(targets['median'])} ms"),
        ("worst", f"worst <= {_ms(targets['worst'])} ms"),
        ("no_fallback", "no fallback"),
        ("first", f"first <= {_ms(targets['first'])} ms"),
    ):
        if met[name] is not None:
            parts.append(f"{text}: {'yes' if met[name] else '**no**'}")
    return "; ".join(parts)


def render_markdown(section: dict[str, Any], h: str) -> list[str]:
    """The section's lines (``h``: the markdown heading of the title's level)."""
    load = section["load_average"]
    lines = [
        f"{h}# collocation on new problems",
        "",
        f"{section['problems_per_kind']} seeded problems per kind (seed {section['seed']}), "
        "each new to the process, planned after the service's warm-up "
        f"(`planner.planners.collocation.warm_up`: {len(section['warm_up_structures'])} "
        f"structures in {section['warm_up_seconds']:.1f} s). *first*: the first request of the "
        "kind after the warm-up; median and worst of the others (wall clock; CPU median "
        "beside). Load average (1, 5, 15 min) before "
        f"{', '.join(f'{x:.1f}' for x in load['before'])}, after "
        f"{', '.join(f'{x:.1f}' for x in load['after'])}.",
        "",
        "| kind | problems | first [ms] | median [ms] | worst [ms] | median CPU [ms] | "
        "median iterations | fallbacks | errors | targets (2 cores) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in section["kinds"]:
        iterations = "–" if s["median_iterations"] is None else f"{s['median_iterations']:g}"
        lines.append(
            f"| {s['kind']} | {s['problems']} | {_ms(s['first'])} | {_ms(s['median'])} | "
            f"{_ms(s['worst'])} | {_ms(s['median_cpu'])} | {iterations} | {s['fallbacks']} | "
            f"{s['errors']} | {_target(s)} |"
        )
    lines.append("")
    return lines


def headline_markdown(section: dict[str, Any]) -> list[str]:
    """The README's lines of the section: each kind's first, median and worst plan and its
    targets, wall clock (none when the section is missing)."""
    if not section.get("kinds"):
        return []
    lines = [
        f"Collocation on problems new to the process (`benchmarks.perf.collocation`: "
        f"{section['problems_per_kind']} seeded problems per kind, after the service's "
        "warm-up; *first*: the first request of the kind, median and worst of the others; "
        "wall clock, 2 cores):",
        "",
        "| kind | first [ms] | median [ms] | worst [ms] | fallbacks | targets |",
        "|---|---|---|---|---|---|",
    ]
    for s in section["kinds"]:
        lines.append(
            f"| {s['kind']} | {_ms(s['first'])} | {_ms(s['median'])} | {_ms(s['worst'])} | "
            f"{s['fallbacks']} | {_target(s)} |"
        )
    return [*lines, ""]
