"""The service under load and over a soak: ``python -m benchmarks.load --out DIR [--quick]``.

Against the real server (``python -m uvicorn api.main:app`` with its default settings, on a
free 127.0.0.1 port, started here and waited for until ``/readyz`` is 200; or any base URL
given to the functions), with threads of one httpx client each:

- **latency**: one client, ``LATENCY_PLANS`` different 3-waypoint ``toppra`` plans (each one
  solved: a waypoint is moved by a micro-degree per request, so the cache never answers), p50
  and p99 [ms]; and the same plan again (answered from the cache), p50.
- **load**: 16 and 64 clients, each level bounded in plans and in time: throughput [plans/s],
  p50/p99 [ms] and the share of 503s (with Retry-After: the queue was full); any other status
  than 200 or 503 is counted as an error.
- **soak**: ``SOAK_PLANS`` (2000) plans at 16 clients, and the resident memory of the server
  and of each solver process at the start and at the end, read from the server's own
  ``/metrics`` (``process_resident_memory_bytes``, ``spm_worker_resident_memory_bytes``): the
  growth must stay under 10 %. The soak starts after the load levels, whose different plans
  have filled the result cache (api.plan.cache) to its bound: what grows after that is a leak.

``run(base_url, ...)`` returns every figure as a dict (``benchmarks.perf`` can call it with a
server of its own) and ``render_markdown`` makes its tables; ``main`` writes ``DIR/load.json``
and ``DIR/load.md``. Request loops are bounded in count and in
time and only ever address the loopback server.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import threading
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import httpx

from benchmarks import server

__all__ = [
    "LoadLevel",
    "Memory",
    "measure_latency",
    "measure_load",
    "memory",
    "render_markdown",
    "run",
    "serve",
    "three_waypoint_plan",
]

REPO_ROOT = Path(__file__).resolve().parent.parent
HTTP_TIMEOUT = 120.0  # [s] of one request
LATENCY_PLANS = 60  # [-] plans of the one-client latency figure
LEVELS = (16, 64)  # [-] clients of the load figures
PLANS_PER_LEVEL = 400  # [-] at most, per load level
LEVEL_TIME = 60.0  # [s] at most, per load level
SOAK_PLANS = 2000  # [-] of the soak
SOAK_CLIENTS = 16
SOAK_TIME = 900.0  # [s] at most
MAX_MEMORY_GROWTH = 0.10  # [-] allowed growth of any process's resident memory over the soak
MICRO_DEG = 1e-6  # [deg] by which each request moves a waypoint: a different plan every time


def three_waypoint_plan(variant: int = 0) -> dict[str, Any]:
    """A 3-waypoint ``toppra`` plan, JSON; each ``variant`` a different plan (the cache misses)."""
    return {
        "waypoints": [[0.0, 0.0], [6.0, -4.0], [-3.0, 7.0 + MICRO_DEG * variant]],
        "angle_unit": "deg",
        "method": "toppra",
        "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    }


def _percentile(values: Sequence[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))]


@dataclass(frozen=True)
class LoadLevel:
    clients: int
    plans: int  # answered (any status)
    seconds: float  # [s] wall time of the level
    throughput: float  # [plans/s] answered 200 per second
    p50_ms: float | None  # of the 200s
    p99_ms: float | None
    share_503: float  # [-] of the answers
    errors: int  # answers neither 200 nor 503 with Retry-After, and transport errors
    statuses: dict[str, int]


def measure_load(
    base_url: str,
    clients: int,
    plans: int,
    max_seconds: float,
    first_variant: int = 0,
    repeat: bool = False,
) -> LoadLevel:
    """``plans`` plans from ``clients`` threads (or fewer, if ``max_seconds`` runs out).

    Plan i is ``three_waypoint_plan(first_variant + i)``, or variant ``first_variant`` for every
    request if ``repeat`` (the cache's answers)."""
    lock = threading.Lock()
    counter = iter(range(plans))
    latencies: list[float] = []
    statuses: Counter[str] = Counter()
    errors = 0
    deadline = time.monotonic() + max_seconds

    def client() -> None:
        nonlocal errors
        with httpx.Client(base_url=base_url, timeout=HTTP_TIMEOUT) as http:
            while time.monotonic() < deadline:
                with lock:
                    i = next(counter, None)
                if i is None:
                    return
                body = three_waypoint_plan(first_variant + (0 if repeat else i))
                started = time.perf_counter()
                try:
                    response = http.post("/v1/plan", json=body)
                except httpx.TransportError:
                    with lock:
                        errors += 1
                        statuses["transport"] += 1
                    continue
                seconds = time.perf_counter() - started
                with lock:
                    statuses[str(response.status_code)] += 1
                    if response.status_code == 200:
                        latencies.append(seconds)
                    elif response.status_code != 503 or "retry-after" not in response.headers:
                        errors += 1

    started = time.perf_counter()
    threads = [threading.Thread(target=client) for _ in range(clients)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    seconds = time.perf_counter() - started
    answered = sum(v for k, v in statuses.items() if k != "transport")
    return LoadLevel(
        clients=clients,
        plans=answered,
        seconds=seconds,
        throughput=len(latencies) / seconds if seconds > 0 else 0.0,
        p50_ms=None if not latencies else 1e3 * statistics.median(latencies),
        p99_ms=None if not latencies else 1e3 * (_percentile(latencies, 0.99) or 0.0),
        share_503=statuses["503"] / answered if answered else 0.0,
        errors=errors,
        statuses=dict(statuses),
    )


def measure_latency(base_url: str, plans: int, first_variant: int = 0) -> dict[str, Any]:
    """One client: p50/p99 of ``plans`` different plans, and p50 of one plan answered again."""
    solved = measure_load(base_url, 1, plans, LEVEL_TIME, first_variant)
    cached = measure_load(base_url, 1, max(10, plans // 4), LEVEL_TIME, first_variant, repeat=True)
    return {"solved": asdict(solved), "cached_p50_ms": cached.p50_ms}


@dataclass(frozen=True)
class Memory:
    server: float  # [B] resident
    workers: dict[str, float]  # [B] resident, by worker index


def memory(base_url: str) -> Memory:
    """Resident memory of the server and each solver process, from its ``/metrics``."""
    text = httpx.get(f"{base_url}/metrics", timeout=HTTP_TIMEOUT).text
    server = re.search(r"^process_resident_memory_bytes (\S+)$", text, re.M)
    workers = re.findall(r'^spm_worker_resident_memory_bytes\{worker="(\d+)"\} (\S+)$', text, re.M)
    return Memory(float(server[1]) if server else float("nan"), {w: float(v) for w, v in workers})


def soak(base_url: str, plans: int, clients: int, first_variant: int) -> dict[str, Any]:
    """``plans`` different plans at ``clients``; memory before and after, and its growth."""
    before = memory(base_url)
    level = measure_load(base_url, clients, plans, SOAK_TIME, first_variant)
    after = memory(base_url)
    growth = {"server": after.server / before.server - 1.0}
    for worker, rss in after.workers.items():
        if worker in before.workers:
            growth[f"worker {worker}"] = rss / before.workers[worker] - 1.0
    return {
        "load": asdict(level),
        "memory_before": asdict(before),
        "memory_after": asdict(after),
        "growth": growth,
        "max_growth": max(growth.values()),
        "within_limit": max(growth.values()) <= MAX_MEMORY_GROWTH,
    }


def run(
    base_url: str,
    latency_plans: int = LATENCY_PLANS,
    levels: Sequence[int] = LEVELS,
    plans_per_level: int = PLANS_PER_LEVEL,
    soak_plans: int = SOAK_PLANS,
) -> dict[str, Any]:
    """Every figure of the module's docstring against the server at ``base_url``."""
    measure_load(base_url, 2, 10, LEVEL_TIME, first_variant=10**8)  # warm connections, unmeasured
    variant = 0
    latency = measure_latency(base_url, latency_plans, variant)
    variant += latency_plans
    load = []
    for clients in levels:
        load.append(asdict(measure_load(base_url, clients, plans_per_level, LEVEL_TIME, variant)))
        variant += plans_per_level
    return {
        "request": "toppra, 3 waypoints, rigid_body, 2.5 N m, 2 rad/s, 1 kHz samples, JSON",
        "latency": latency,
        "load": load,
        "soak": soak(base_url, soak_plans, SOAK_CLIENTS, variant) if soak_plans else None,
    }


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}" if value >= 10 else f"{value:.1f}"


def render_markdown(results: dict[str, Any]) -> str:
    """The figures of ``run`` as Markdown tables (for the README's Speed section)."""
    solved = results["latency"]["solved"]
    lines = [
        f"Request: {results['request']}; every plan different (solved) unless said.",
        "",
        "| clients | plans/s | p50 [ms] | p99 [ms] | 503s | other errors |",
        "| ---: | ---: | ---: | ---: | ---: | ---: |",
        f"| 1 | {solved['throughput']:.1f} | {_ms(solved['p50_ms'])} | {_ms(solved['p99_ms'])} "
        f"| {solved['share_503']:.1%} | {solved['errors']} |",
    ]
    for level in results["load"]:
        lines.append(
            f"| {level['clients']} | {level['throughput']:.1f} | {_ms(level['p50_ms'])} | "
            f"{_ms(level['p99_ms'])} | {level['share_503']:.1%} | {level['errors']} |"
        )
    lines += [
        "",
        f"The same plan again (from the cache), 1 client: p50 "
        f"{_ms(results['latency']['cached_p50_ms'])} ms.",
    ]
    soaked = results.get("soak")
    if soaked:
        level = soaked["load"]
        lines += [
            "",
            f"Soak: {level['plans']} plans at {level['clients']} clients in "
            f"{level['seconds']:.0f} s ({level['throughput']:.1f} plans/s, p99 "
            f"{_ms(level['p99_ms'])} ms, 503s {level['share_503']:.1%}, other errors "
            f"{level['errors']}). Resident memory [MB], start -> end:",
            "",
            "| process | start | end | growth |",
            "| --- | ---: | ---: | ---: |",
        ]
        before, after = soaked["memory_before"], soaked["memory_after"]
        rows = [("server", before["server"], after["server"])]
        rows += [
            (f"worker {w}", before["workers"][w], rss)
            for w, rss in after["workers"].items()
            if w in before["workers"]
        ]
        for name, start, end in rows:
            lines.append(
                f"| {name} | {start / 1e6:.1f} | {end / 1e6:.1f} | {end / start - 1:+.1%} |"
            )
    return "\n".join(lines) + "\n"


@contextmanager
def serve(
    env: dict[str, str] | None = None, cwd: Path = REPO_ROOT, ready_path: str = "/readyz"
) -> Iterator[str]:
    """The real server of the tree at ``cwd`` with its default settings on a free loopback
    port, once ``ready_path`` answers 200 (``/healthz`` for a tree without ``/readyz``): the
    harness of benchmarks.server."""
    with server.serve(env, cwd, ready_path) as running:
        yield running.url


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="directory for load.json")
    parser.add_argument("--quick", action="store_true", help="small counts (a smoke run)")
    args = parser.parse_args(argv)
    counts = {"latency_plans": 10, "plans_per_level": 40, "soak_plans": 100} if args.quick else {}
    with serve() as base_url:
        results = run(base_url, **counts)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "load.json").write_text(json.dumps(results, indent=2) + "\n")
    (args.out / "load.md").write_text(render_markdown(results))
    latency, cached = results["latency"]["solved"], results["latency"]["cached_p50_ms"]
    print(f"1 client: p50 {latency['p50_ms']:.1f} ms, answered from the cache {cached:.1f} ms")
    for level in results["load"]:
        print(
            f"{level['clients']} clients: {level['throughput']:.1f} plans/s, p50 "
            f"{level['p50_ms']:.0f} ms, p99 {level['p99_ms']:.0f} ms, 503 {level['share_503']:.1%}"
        )
    if results["soak"]:
        print(f"soak: max memory growth {results['soak']['max_growth']:.1%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
