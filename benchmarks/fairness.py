"""A cheap plan while expensive ones run: ``python -m benchmarks.fairness --out DIR``.

Against the real server (default settings unless ``--workers`` or ``--cheap-workers`` say
otherwise; 127.0.0.1, started here), in this order:

1. **unloaded**: PROBES different 3-waypoint ``toppra`` plans one after the other (each solved:
   benchmarks.load.three_waypoint_plan), their median latency;
2. **load**: EXPENSIVE maximal ``collocation`` plans sent at once, each from its own client
   (MAX_WAYPOINTS waypoints of a spiral, the service's largest ``time_limit``: what the service
   accepts that takes longest), and waited for until the server counts them all in flight
   (``spm_plans_in_flight``);
3. **loaded**: PROBES more cheap plans while those run, their statuses and latencies.

The figure is ``ratio``: the loaded median over the unloaded median. Without the solver process
kept for cheap plans (``--cheap-workers 0``) the cheap plans wait for a collocation to end, or
are answered 503 busy after ``SPM_QUEUE_TIMEOUT``. ``measure(base_url)`` returns every figure
(tests/api/test_fairness.py calls it on a server of its own); ``main`` writes
``DIR/fairness.json`` and prints the ratio. The collocation plans are waited for at the end
(at most their time_limit and the margin); every loop is bounded in count and time and
addresses only the loopback server.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from api.limits import DEFAULT_MAX_TIME_LIMIT, DEFAULT_SOLVE_MARGIN, MAX_WAYPOINTS
from benchmarks import server
from benchmarks.load import three_waypoint_plan

__all__ = ["EXPENSIVE", "PROBES", "in_flight", "maximal_collocation", "measure", "probe"]

EXPENSIVE = 2  # [-] maximal collocation plans at once
PROBES = 5  # [-] cheap plans, unloaded and loaded each
HTTP_TIMEOUT = DEFAULT_MAX_TIME_LIMIT + DEFAULT_SOLVE_MARGIN + 30.0  # [s] of one request
IN_FLIGHT_TIMEOUT = 60.0  # [s] for the server to count the expensive plans in flight
POLL = 0.05  # [s]
SPIRAL_TURNS = 1 / 73.0  # [turn] per waypoint of the spiral (the faults tests' slow path)


def maximal_collocation(variant: int, time_limit: float = DEFAULT_MAX_TIME_LIMIT) -> dict[str, Any]:
    """A collocation plan through MAX_WAYPOINTS waypoints of a spiral, allowed ``time_limit``;
    each variant a different plan."""
    k = MAX_WAYPOINTS
    s = np.linspace(0.0, 2.0 * np.pi * k * SPIRAL_TURNS, k)
    radius = 10.0 * np.linspace(0.3, 1.0, k) + 1e-3 * variant  # [deg]
    waypoints = np.stack([radius * np.sin(s), radius * (np.cos(s) - 1.0)], axis=1)
    return {
        "waypoints": waypoints.tolist(),
        "angle_unit": "deg",
        "method": "collocation",
        "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
        "sample_period": 0.01,
        "time_limit": time_limit,
    }


def in_flight(base_url: str) -> float:
    """``spm_plans_in_flight`` of the server's /metrics."""
    text = httpx.get(f"{base_url}/metrics", timeout=HTTP_TIMEOUT).text
    match = re.search(r"^spm_plans_in_flight (\S+)$", text, re.M)
    return float(match[1]) if match else 0.0


def probe(http: httpx.Client, variant: int) -> tuple[int, float]:
    """One cheap plan: its status and latency [s]."""
    started = time.perf_counter()
    response = http.post("/v1/plan", json=three_waypoint_plan(variant))
    return response.status_code, time.perf_counter() - started


def _send_expensive(
    base_url: str, count: int, time_limit: float, statuses: list[str]
) -> list[threading.Thread]:
    """``count`` maximal collocation plans in threads of their own (daemon: a test may stop the
    server under them); each appends its status, or the error's name."""

    def send(variant: int) -> None:
        try:
            with httpx.Client(base_url=base_url, timeout=HTTP_TIMEOUT) as http:
                body = maximal_collocation(variant, time_limit)
                statuses.append(str(http.post("/v1/plan", json=body).status_code))
        except httpx.HTTPError as exc:
            statuses.append(type(exc).__name__)

    threads = [threading.Thread(target=send, args=(i,), daemon=True) for i in range(count)]
    for thread in threads:
        thread.start()
    return threads


def measure(
    base_url: str,
    expensive: int = EXPENSIVE,
    probes: int = PROBES,
    time_limit: float = DEFAULT_MAX_TIME_LIMIT,
    wait: bool = True,
    first_variant: int = 0,
) -> dict[str, Any]:
    """The figures of the module's docstring; ``wait``: wait for the expensive plans too."""
    with httpx.Client(base_url=base_url, timeout=HTTP_TIMEOUT) as http:
        probe(http, first_variant - 1)  # a warm connection, unmeasured
        unloaded = [probe(http, first_variant + i) for i in range(probes)]
        statuses: list[str] = []
        before = in_flight(base_url)
        threads = _send_expensive(base_url, expensive, time_limit, statuses)
        deadline = time.monotonic() + IN_FLIGHT_TIMEOUT
        while in_flight(base_url) < before + expensive and time.monotonic() < deadline:
            time.sleep(POLL)
        counted = in_flight(base_url) - before
        loaded = [probe(http, first_variant + probes + i) for i in range(probes)]
    if wait:
        for thread in threads:
            thread.join(HTTP_TIMEOUT)
    quiet = statistics.median(s for _, s in unloaded)
    busy = statistics.median(s for _, s in loaded)
    return {
        "expensive": expensive,
        "expensive_in_flight": counted,
        "expensive_statuses": sorted(statuses),
        "unloaded_seconds": [s for _, s in unloaded],
        "loaded_seconds": [s for _, s in loaded],
        "loaded_statuses": [status for status, _ in loaded],
        "unloaded_median_ms": 1e3 * quiet,
        "loaded_median_ms": 1e3 * busy,
        "loaded_max_ms": 1e3 * max(s for _, s in loaded),
        "ratio": busy / quiet,
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="directory for fairness.json")
    parser.add_argument("--workers", type=int, help="SPM_WORKERS of the server")
    parser.add_argument("--cheap-workers", type=int, help="SPM_CHEAP_WORKERS of the server")
    parser.add_argument("--probes", type=int, default=PROBES)
    args = parser.parse_args(argv)
    env = server.clean_env()
    if args.workers is not None:
        env["SPM_WORKERS"] = str(args.workers)
    if args.cheap_workers is not None:
        env["SPM_CHEAP_WORKERS"] = str(args.cheap_workers)
    with server.serve(env) as running:
        results = measure(running.url, probes=args.probes)
    results["settings"] = {k: v for k, v in env.items() if k.startswith("SPM_")}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "fairness.json").write_text(json.dumps(results, indent=2) + "\n")
    print(
        f"a 3-waypoint toppra plan: {results['unloaded_median_ms']:.1f} ms alone, "
        f"{results['loaded_median_ms']:.1f} ms (statuses {results['loaded_statuses']}) while "
        f"{results['expensive']} maximal collocation plans run: ratio {results['ratio']:.2f}; "
        f"the collocation plans answered {results['expensive_statuses']}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
