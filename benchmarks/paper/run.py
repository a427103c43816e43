"""The paper replayed: ``python -m benchmarks.paper --out DIR [--quick]``.

Replays the paper's two motions (Section 5: eq. 29 and eq. 30, 0 <= t <= 2 s) exactly: the
analytic phi(t) and its derivatives go through the closed-form inverse kinematics, the exact
second-order actuator rates and both dynamics models, with and without gravity, on a uniform
grid that includes t = 0 and t = 2 s. No finite differences, except where the paper's own way is
replayed on purpose (actuator 2's angle from an unsigned arccos, differentiated numerically) to
show where its 248 deg/s^2 and its "sharp variation" come from.

Writes into DIR:
- ``fig04_*.png`` ... ``fig18_*.png``: the paper's Figs. 4-18 (``FIGURES`` in
  ``benchmarks.paper.figures`` says which file is which), and pictures of the optimal plans;
- ``paper.json``: every number, SI units (``peak_abs_*`` as ``[actuator1, actuator2]``);
- ``paper.md``: each statement of Section 5 beside what we compute, and why they differ.

Then the same two paths are planned: time-optimal under the torque and velocity the paper's own
motion needed (``toppra``, with ``socp`` as certificate), and minimum-effort in the paper's 2 s,
rest to rest (``collocation``).

The pieces: benchmarks.paper.replay (the motions replayed, their numbers),
benchmarks.paper.workspace (Fig. 18's map), benchmarks.paper.plans (the optimal plans),
benchmarks.paper.figures (the PNGs), benchmarks.paper.report (``paper.md``); this module runs
them (``run``) and is the command line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.paper import figures as paper_figures
from benchmarks.paper.plans import (
    BOUNDARY_SPEED_FRACTION,
    PAPER_TORQUE_BOUND,
    PLAN_MODEL,
    optimal_numbers,
)
from benchmarks.paper.replay import (
    FD_STEPS,
    GRID_PERIOD,
    MOTIONS,
    PAPER_PEAK_ACCELERATION,
    QUICK_FD_STEPS,
    QUICK_GRID_PERIOD,
    paper_way_numbers,
    replay,
    replay_numbers,
    time_grid,
)
from benchmarks.paper.report import render_markdown
from benchmarks.paper.workspace import (
    QUICK_WORKSPACE_STEP,
    WORKSPACE_HALF_WIDTH,
    WORKSPACE_STEP,
    workspace_map,
    workspace_numbers,
)
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism
from planner.paper_motions import PAPER_DURATION
from planner.trajectory import Limits, Trajectory

__all__ = ["main", "run"]


def run(out: Path, quick: bool = False, mech: Mechanism = TABLE1) -> dict[str, Any]:
    """Compute everything, write the figures, ``paper.json`` and ``paper.md`` into ``out``."""
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    period = QUICK_GRID_PERIOD if quick else GRID_PERIOD
    t = time_grid(period)
    replays = {name: replay(name, t, mech) for name in MOTIONS}
    results: dict[str, Any] = {
        "settings": {
            "grid_period": period,
            "samples": len(t),
            "duration": PAPER_DURATION,
            "quick": quick,
            "mechanism": mech.as_dict(),
            "working_mode": [DEFAULT_WORKING_MODE.leg1, DEFAULT_WORKING_MODE.leg2],
            "plan_model": PLAN_MODEL,
            "boundary_speed_fraction": BOUNDARY_SPEED_FRACTION,
            "paper_torque_bound": PAPER_TORQUE_BOUND,
            "paper_peak_acceleration": PAPER_PEAK_ACCELERATION,
        }
    }
    for name, rp in replays.items():
        results[name] = replay_numbers(rp, mech)
    results["eq30"]["paper_way"] = paper_way_numbers(
        replays["eq30"], QUICK_FD_STEPS if quick else FD_STEPS, mech
    )
    ws = workspace_map(
        WORKSPACE_HALF_WIDTH, QUICK_WORKSPACE_STEP if quick else WORKSPACE_STEP, mech
    )
    results["workspace"] = workspace_numbers(ws, mech)
    results["optimal"] = {}
    plans: dict[str, tuple[dict[str, Trajectory], dict[str, Limits]]] = {}
    for name in MOTIONS:
        numbers, trajectories, limits = optimal_numbers(name, results[name], not quick, mech)
        results["optimal"][name] = numbers
        plans[name] = (trajectories, limits)
    results["figures"] = paper_figures.write_figures(out, replays, ws, plans, quick, mech)
    results["runtime"] = time.perf_counter() - started
    (out / "paper.json").write_text(json.dumps(_finite(results), indent=2) + "\n")
    (out / "paper.md").write_text(render_markdown(results))
    return results


def _finite(value: Any) -> Any:
    """JSON-ready copy: numpy scalars as floats; a non-finite float would be invalid JSON."""
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"non-finite number {value!r} in the results")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.paper",
        description="Replay the paper's Section 5 and plan its two paths optimally.",
    )
    parser.add_argument("--out", type=Path, required=True, help="directory for figures, json, md")
    parser.add_argument(
        "--quick", action="store_true", help="coarse grids, fewer figures, no socp certificate"
    )
    args = parser.parse_args(argv)
    results = run(args.out, quick=args.quick)
    print(
        f"wrote {len(results['figures'])} figures, paper.json and paper.md to {args.out} "
        f"in {results['runtime']:.1f} s",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
