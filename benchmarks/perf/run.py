"""Speed: ``python -m benchmarks.perf --out DIR [--quick] [--sections NAME ...]``.

The sections, in the order they run (all by default; ``--sections`` picks some):
- "targets": the speed targets, each against toppra's bare core measured in the same run
  (``benchmarks.perf.targets.measure``); skipped, saying so, where that module is missing;
- "toppra", "socp", "collocation", "ruckig": the methods timed and their growth with size
  (``benchmarks.perf.methods``);
- "collocation_new": collocation on seeded problems new to the process, after the service's
  warm-up (``benchmarks.perf.collocation``);
- "service", "load": the real server on loopback, one for both (``benchmarks.perf.service``):
  the mixed-request levels, and ``benchmarks.load``'s latency, 16 and 64 clients and soak.

Writes ``DIR/perf.json``, ``DIR/perf.md`` (``benchmarks.perf.report``, the targets first) and
the log-log figures (``benchmarks.perf.plots``). ``--quick``: small sizes and counts.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from benchmarks.perf import collocation, methods
from benchmarks.perf.plots import write_plots
from benchmarks.perf.report import TARGETS_MODULE, render_markdown
from benchmarks.perf.service import SERVER_SECTIONS, bench_server
from planner.plain import plain

__all__ = ["SECTIONS", "main", "measure_targets", "run"]

SECTIONS = (
    "targets",
    "toppra",
    "socp",
    "collocation",
    "collocation_new",
    "ruckig",
    "service",
    "load",
)


def measure_targets(quick: bool, log: Callable[[str], None]) -> dict[str, Any]:
    """``benchmarks.perf.targets.measure(quick, log)``, or ``{"skipped": why}`` if that module
    is not in the tree."""
    try:
        targets = importlib.import_module(TARGETS_MODULE)
    except ModuleNotFoundError as error:
        if error.name != TARGETS_MODULE:
            raise  # the module is there but imports something missing: a real failure
        why = f"{TARGETS_MODULE} is not in this tree, so the targets were not measured"
        log(f"targets: skipped ({why})")
        return {"skipped": why}
    measured: dict[str, Any] = targets.measure(quick, log)
    return measured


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

    budget = methods.QUICK_REPEAT_BUDGET if quick else methods.REPEAT_BUDGET
    results: dict[str, Any] = {
        "quick": quick,
        "sections": [s for s in SECTIONS if s in sections],
        "machine": {
            "cpus": os.cpu_count(),
            "python": sys.version.split()[0],
            "platform": sys.platform,
        },
    }
    if "targets" in sections:
        results["targets"] = measure_targets(quick, log)
    if "toppra" in sections:
        sizes = methods.QUICK_GRIDPOINTS if quick else methods.GRIDPOINTS
        results["toppra"] = methods.bench_toppra(sizes, budget, log)
    if "socp" in sections:
        sizes = methods.QUICK_SOCP_GRIDPOINTS if quick else methods.SOCP_GRIDPOINTS
        results["socp"] = methods.bench_socp(sizes, budget, log)
    if "collocation" in sections:
        per_segment = methods.QUICK_PER_SEGMENT if quick else methods.PER_SEGMENT
        results["collocation"] = methods.bench_collocation(per_segment, log)
    if "collocation_new" in sections:
        results["collocation_new"] = collocation.bench_new_problems(quick, log)
    if "ruckig" in sections:
        strides = methods.QUICK_RUCKIG_STRIDES if quick else methods.RUCKIG_STRIDES
        results["ruckig"] = methods.bench_ruckig(strides, budget, log)
    if any(s in sections for s in SERVER_SECTIONS):
        results.update(bench_server(sections, quick, log))
    results["figures"] = write_plots(results, out)
    results["runtime"] = time.perf_counter() - started
    results = plain(results)
    (out / "perf.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "perf.md").write_text(render_markdown(results))
    return results


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.perf",
        description="Speed: the targets, toppra against the toppra-package baseline, scaling, "
        "the service under load and over a soak.",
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
