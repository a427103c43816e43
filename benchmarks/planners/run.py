"""The planners compared: ``python -m benchmarks.planners --out DIR``.

Writes ``DIR/planners.json``, ``DIR/planners.md`` and PNG plots. The pieces, one concern each:

- benchmarks.planners.setup: what is compared (problems, limit sets, runs, their constants);
- benchmarks.planners.task: one run, plain data in and out (``run_task``);
- benchmarks.planners.execute: the batch on a process pool or a Dask cluster (``execute``);
- benchmarks.planners.summary: the comparisons (``summarize``);
- benchmarks.planners.report: ``planners.md`` (``render_markdown``);
- benchmarks.planners.plots: the figures (``write_plots``);
- this module: ``run`` (all of it into a directory) and the command line (``main``).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import sys
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.planners.execute import execute, make_executor
from benchmarks.planners.plots import write_plots
from benchmarks.planners.report import render_markdown
from benchmarks.planners.setup import (
    DEFAULT_COUNT,
    DEFAULT_SEED,
    DEFAULT_WORKERS,
    EFFORT_WEIGHT,
    EQ30_STRIDE,
    EQUAL_DURATION_FACTOR,
    JERK_LIMITED_METHODS,
    LIMIT_SETS,
    METHOD_ORDER,
    PLAN_TIME_LIMIT,
    RANDOM_BOX_DEG,
    RANDOM_WAYPOINTS,
    Problem,
    paper_problems,
    random_problems,
)
from benchmarks.planners.summary import summarize
from benchmarks.planners.task import limits_dict
from planner.plain import plain
from planner.trajectory import Limits

__all__ = ["main", "render_markdown", "run"]


def run(
    out: Path,
    executor: cf.Executor,
    problems: Sequence[Problem],
    limit_sets: dict[str, Limits],
    methods: Sequence[str] = METHOD_ORDER,
    time_limit: float = PLAN_TIME_LIMIT,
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
            "limit_sets": {k: limits_dict(v) for k, v in limit_sets.items()},
            "jerk_methods": list(JERK_LIMITED_METHODS),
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
    parser.add_argument("--time-limit", type=float, default=PLAN_TIME_LIMIT, help="[s]")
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
