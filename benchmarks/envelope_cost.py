"""What the path methods' linearised torque-speed envelope costs in duration.

``python -m benchmarks.envelope_cost [--count N] [--seed S] [--out FILE.json]`` draws N seeded
problems (2 or 3 waypoints in a +-12 deg square on Table 1's mechanism, a torque limit a few
times the route's static torque, a flat-then-falling concave envelope that binds) and plans each
time-optimally:

- toppra as it plans (``planner.planners.toppra.ENVELOPE_ROUNDS`` tangent rounds), with one
  round only (the tangent at the top speed), and to the linearisation's fixed point (FIXED_ROUNDS,
  no stopping tolerance): the tangent rows at the fixed point are exact at its speeds;
- socp as it plans;
- collocation (exact rows) with and without the envelope, and toppra without it; a plan that
  fell back to another method's (``stats["fallback"]``) is left out of the comparisons (NaN).

Collocation's path is free, toppra's is the spline: their ratio without the envelope is the
path's share of the gap, which the ratio with it is set against (``excess_over_path``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from planner.planners import toppra as toppra_module
from planner.planning import plan
from planner.problem import PlanInput
from planner.torque_speed import torque_speed
from planner.trajectory import Limits

__all__ = ["main", "measure"]

FIXED_ROUNDS = 40  # tangent rounds for the fixed point
BOX_DEG = 12.0  # [deg] waypoints are drawn from this square
VELOCITY = 3.0  # [rad/s] the velocity limit, and the envelope's top speed


def _problem(rng: np.random.Generator) -> tuple[np.ndarray, Limits, Limits]:
    """Waypoints (K, 2) [rad], the limits without and with a binding envelope."""
    waypoints = np.radians(rng.uniform(-BOX_DEG, BOX_DEG, (int(rng.integers(2, 4)), 2)))
    torque = float(rng.uniform(3.0, 8.0))
    knee, end = rng.uniform(0.2, 0.5) * VELOCITY, rng.uniform(0.2, 0.5) * torque
    middle = 0.5 * (knee + VELOCITY)
    bend = 0.5 * (torque + end) + 0.3 * (torque - 0.5 * (torque + end))  # above the chord
    curve = [[0.0, torque], [knee, torque], [middle, bend], [VELOCITY, end]]
    free = Limits((torque, torque), (VELOCITY, VELOCITY))
    return waypoints, free, Limits(free.torque, free.velocity, torque_speed=torque_speed(curve))


def _duration(waypoints: np.ndarray, limits: Limits, method: str) -> float:
    """The verified duration [s]; NaN where the method fell back to another's plan."""
    trajectory = plan(PlanInput(waypoints, limits, method=method))
    assert trajectory.verification is not None and trajectory.verification.ok
    return math.nan if trajectory.stats.get("fallback") else float(trajectory.duration)


def measure(count: int, seed: int) -> dict[str, Any]:
    """The durations [s] of every problem and the summary (module docstring)."""
    rng = np.random.default_rng(seed)
    rows = []
    rounds = toppra_module.ENVELOPE_ROUNDS
    while len(rows) < count:
        waypoints, free, bound = _problem(rng)
        try:
            row = {"toppra": _duration(waypoints, bound, "toppra")}
            toppra_module.ENVELOPE_ROUNDS = 1
            row["toppra_one_round"] = _duration(waypoints, bound, "toppra")
            toppra_module.ENVELOPE_ROUNDS, tol = FIXED_ROUNDS, toppra_module.ENVELOPE_TOL
            toppra_module.ENVELOPE_TOL = 0.0
            row["toppra_fixed_point"] = _duration(waypoints, bound, "toppra")
            toppra_module.ENVELOPE_TOL = tol
        except Exception:  # a draw outside the workspace, or infeasible: drawn again
            continue
        finally:
            toppra_module.ENVELOPE_ROUNDS = rounds
        row["socp"] = _duration(waypoints, bound, "socp")
        row["toppra_free"] = _duration(waypoints, free, "toppra")
        row["collocation"] = _duration(waypoints, bound, "collocation")
        row["collocation_free"] = _duration(waypoints, free, "collocation")
        rows.append(row)

    def ratio(a: str, b: str) -> list[float]:
        return [r[a] / r[b] - 1.0 for r in rows if math.isfinite(r[a] / r[b])]

    excess = [
        (r["toppra"] / r["collocation"]) / (r["toppra_free"] / r["collocation_free"]) - 1.0
        for r in rows
        if math.isfinite(r["collocation"] * r["collocation_free"])
    ]
    summary = {
        "toppra_over_fixed_point": ratio("toppra", "toppra_fixed_point"),
        "one_round_over_fixed_point": ratio("toppra_one_round", "toppra_fixed_point"),
        "socp_over_fixed_point": ratio("socp", "toppra_fixed_point"),
        "toppra_over_collocation": ratio("toppra", "collocation"),
        "toppra_free_over_collocation_free": ratio("toppra_free", "collocation_free"),
        "excess_over_path": excess,
        "envelope_slowdown": ratio("toppra", "toppra_free"),
    }
    return {
        "rows": rows,
        "collocation_fallbacks": sum(not math.isfinite(r["collocation"]) for r in rows),
        "max": {k: float(np.max(v)) for k, v in summary.items()},
        "median": {k: float(np.median(v)) for k, v in summary.items()},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=8)
    parser.add_argument("--seed", type=int, default=25)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)
    report = measure(args.count, args.seed)
    if args.out is not None:
        args.out.write_text(json.dumps(report, indent=1))
    fell = report["collocation_fallbacks"]
    print(f"problems: {len(report['rows'])}, collocation fell back on {fell}")
    for name in report["max"]:
        print(f"{name}: median {report['median'][name]:+.4%}, max {report['max'][name]:+.4%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
