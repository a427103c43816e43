"""Online re-planning in a closed loop: ``python -m benchmarks.replan --out DIR [--quick]``.

A simulated robot (planner.mujoco's model of the Table 1 mechanism, PD plus the plan's
feedforward torque) follows plans that a real server (benchmarks.server, loopback) sends over
``/v1/stream``, re-planned every 50 ms from the robot's measured state toward a moving target
(benchmarks.replan.loop). Per method (benchmarks.replan.task.METHODS): the re-plan latency, as
measured and as ratios to toppra's bare core at N = 1000 gridpoints measured in the same run
(benchmarks.perf.targets.floor_seconds, before the first loop and after each: a method's ratios
are to the lower of the two measurements either side of its loop, which saw the same load), the
continuity of every splice, the limits of the plans and of the executed motion, missed updates,
tracking error, declined starts and fallbacks (benchmarks.replan.metrics), against the targets
(benchmarks.replan.targets).

Writes ``DIR/replan.json`` (per method under ``methods``, with the ``core_seconds`` of its
ratios and ``cpu``, the shares of the machine's cores that were busy, stolen by the hypervisor
and idle over its loop (benchmarks.cpu_share); ``core_seconds``, the lowest of all,
``core_measurements``, ``settings``, ``targets``),
``DIR/replan.md``, ``DIR/replan.png`` (the first method's first seconds) and the server's log,
``DIR/replan_server.log``. ``--quick``: a few simulated seconds of toppra, ruckig and
collocation.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from api.settings import Settings
from benchmarks.cpu_share import cpu_shares, cpu_times
from benchmarks.perf.targets import FLOOR_N, floor_seconds
from benchmarks.replan.loop import LoopRecord, run_loop
from benchmarks.replan.metrics import add_ratios, summarize
from benchmarks.replan.session import server_counts, warm_up
from benchmarks.replan.targets import verdicts
from benchmarks.replan.task import (
    HOME,
    LEAD_TIME,
    LIMITS,
    METHODS,
    PLAN_SAMPLE_PERIOD,
    QUICK_METHODS,
    REST_RATE,
    TICK,
    WALK_BOUND,
    WALK_STEP,
)
from benchmarks.server import serve
from planner.model.mechanism import TABLE1
from planner.mujoco.replay import DEFAULT_GAINS
from planner.mujoco.simulation import Simulation
from planner.paper_motions import EQ30_WAYPOINTS
from planner.plain import plain

__all__ = ["FIGURE_SECONDS", "SEED", "main", "run"]

SERVER_LOG = "replan_server.log"  # the server's log (warnings and errors) in DIR
SEED = 2026  # of the target walk, the same for every method
FIGURE_SECONDS = 5.0  # [s] of the first method's run drawn in the figure
CORE_REPEATS, QUICK_CORE_REPEATS = 7, 3  # timed repeats of the core (median), each time


def _settings(quick: bool, seconds: dict[str, float], seed: int, sim: Simulation) -> dict[str, Any]:
    return {
        "quick": quick,
        "seed": seed,
        "tick": TICK,
        "timestep": sim.options.timestep,
        "integrator": sim.options.integrator,
        "kp": list(DEFAULT_GAINS.kp),
        "kd": list(DEFAULT_GAINS.kd),
        "limits": LIMITS,
        "walk_step": WALK_STEP,
        "walk_bound": WALK_BOUND,
        "home": list(HOME),
        "lead_time": LEAD_TIME,
        "plan_sample_period": PLAN_SAMPLE_PERIOD,
        "rest_rate": REST_RATE,
        "seconds": seconds,
        "requests": {m: asdict(METHODS[m]) for m in seconds},
        "core_gridpoints": FLOOR_N,
        "mujoco": sim.mujoco.__version__,
        "cpus": os.cpu_count(),
        "python": sys.version.split()[0],
    }


def _core(repeats: int, log: Callable[[str], None]) -> float:
    """toppra's bare core at FLOOR_N gridpoints [s] (benchmarks.perf.targets.floor_seconds)."""
    seconds: float = floor_seconds(EQ30_WAYPOINTS, FLOOR_N, repeats)["seconds"]
    log(f"core: {seconds * 1e3:.1f} ms")
    return seconds


def _method(
    base_url: str, name: str, seconds: float, seed: int, keep: float
) -> tuple[LoopRecord, dict[str, Any]]:
    """One method's loop (its solver processes warmed first) on a simulation of its own: the
    record and its figures, with the server's own mean time per plan over the loop."""
    sim = Simulation(TABLE1)
    warm_up(base_url, name, Settings().workers)
    before = server_counts(base_url)
    ws_url = base_url.replace("http://", "ws://", 1) + "/v1/stream"
    cpu = cpu_times()
    record = run_loop(ws_url, name, seconds, seed, sim, figure_seconds=keep)
    figures_cpu = cpu_shares(cpu, cpu_times())
    after = server_counts(base_url)
    change = {k: v - before.get(k, 0.0) for k, v in after.items()}
    figures = summarize(record)
    figures["cpu"] = figures_cpu  # the machine's cores over the loop (benchmarks.cpu_share)
    plans = change.get(f"plan_count/{name}", 0.0)
    figures["server_plan_mean"] = change[f"plan_sum/{name}"] / plans if plans else None
    figures["server_restarts"] = {
        k.split("/", 1)[1]: int(v) for k, v in change.items() if k.startswith("restarts/") and v
    }
    return record, figures


def run(
    out: Path | None = None,
    quick: bool = False,
    methods: Sequence[str] | None = None,
    seconds: float | None = None,
    seed: int = SEED,
    log: Callable[[str], None] = lambda message: None,
) -> dict[str, Any]:
    """Every method's closed loop against one server; writes the files into ``out``.
    ``seconds`` [s] replaces every method's simulated time (METHODS' own by default)."""
    names = list(methods or (QUICK_METHODS if quick else METHODS))
    durations = {
        m: seconds or (METHODS[m].quick_seconds if quick else METHODS[m].seconds) for m in names
    }
    repeats = QUICK_CORE_REPEATS if quick else CORE_REPEATS
    sim = Simulation(TABLE1)  # its settings are every method's (each runs on one of its own)
    load = [os.getloadavg()]
    per_method: dict[str, dict[str, Any]] = {}
    figure_record: LoopRecord | None = None
    with serve() as server:  # the default settings (SPM_* of the environment left out)
        cores = [_core(repeats, log)]
        for name in names:
            keep = FIGURE_SECONDS if figure_record is None else 0.0
            record, figures = _method(server.url, name, durations[name], seed, keep)
            cores.append(_core(repeats, log))
            figures["core_seconds"] = min(cores[-2:])  # the measurements either side
            add_ratios(figures, figures["core_seconds"])
            log(f"{name}: {json.dumps(plain(figures))}")
            per_method[name] = figures
            figure_record = figure_record or record
        server_log = server.log.read_text(errors="replace")  # its warnings and errors
    load.append(os.getloadavg())
    results: dict[str, Any] = {
        "core_seconds": min(cores),
        "core_measurements": cores,
        "methods": per_method,
        "targets": verdicts(per_method),
        "settings": {**_settings(quick, durations, seed, sim), "load_average": load},
        "figures": {},
    }
    if out is not None:
        from benchmarks.replan.figures import write_figure
        from benchmarks.replan.report import render_markdown

        out.mkdir(parents=True, exist_ok=True)
        if figure_record is not None:
            results["figures"] = write_figure(figure_record, FIGURE_SECONDS, out)
        (out / "replan.json").write_text(json.dumps(plain(results), indent=2) + "\n")
        (out / SERVER_LOG).write_text(server_log)
        (out / "replan.md").write_text(render_markdown(results) + "\n")
    return results


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.replan", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--out", type=Path, required=True, help="folder of the outputs")
    parser.add_argument("--quick", action="store_true", help="a few simulated seconds a method")
    parser.add_argument("--methods", nargs="+", choices=list(METHODS), help="default: all")
    parser.add_argument("--seconds", type=float, help="simulated seconds of every method")
    parser.add_argument("--seed", type=int, default=SEED, help="of the target walk")
    args = parser.parse_args(argv)
    started = time.perf_counter()

    def log(message: str) -> None:
        print(f"[{time.perf_counter() - started:7.1f} s] {message}", file=sys.stderr, flush=True)

    results = run(args.out, args.quick, args.methods, args.seconds, args.seed, log)
    summary = {k: results[k] for k in ("core_seconds", "targets")}
    sys.stdout.write(json.dumps(plain(summary), indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
