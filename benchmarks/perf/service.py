"""The service timed on loopback (sections "service" and "load" of ``python -m benchmarks.perf``).

One real server for both (``benchmarks.server.serve``: ``python -m uvicorn api.main:app`` on a
free 127.0.0.1 port, the environment as it is, ``SPM_WORKERS`` included; used once ``/readyz``
answers 200, that is once its solver processes are warm):

- "service": 1, 4 and 16 concurrent clients (threads, one httpx client each) sending a mix of
  ``POST /v1/plan`` requests (every method the server offers, on eq. 29 and on 3 waypoints,
  each request's last waypoint moved by a micro-degree more, so that every one solves rather
  than being answered from the result cache), each level bounded in requests and in time,
  after an unmeasured warm-up (``--quick`` leaves collocation out of the mix: each solver
  process builds its NLP once per structure, seconds a smoke run need not spend);
- "load": ``benchmarks.load.run`` against the same server (one-client latency, 16 and 64
  clients, a soak with the resident memory of every process), smaller counts with ``--quick``.
"""

from __future__ import annotations

import itertools
import os
import statistics
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from benchmarks import load
from benchmarks.server import serve
from planner.paper_motions import EQ29_WAYPOINTS

__all__ = [
    "CLIENTS",
    "LOAD_COUNTS",
    "QUICK_LOAD_COUNTS",
    "SERVER_SECTIONS",
    "bench_load",
    "bench_server",
    "bench_service",
]

SERVER_SECTIONS = ("service", "load")  # the sections that need the server
CLIENTS = (1, 4, 16)  # concurrent clients of the mixed-request levels
LEVEL_REQUESTS = 48  # requests per concurrency level at the most (and at least one per client)
QUICK_LEVEL_REQUESTS = 8
WARM_UP_CLIENTS = 2  # concurrent warm-up clients: every solver process of the server warms up
WARM_UP_ROUNDS = 2  # unmeasured passes over the request mix before the levels
QUICK_WARM_UP_ROUNDS = 1
QUICK_LEFT_OUT = ("collocation",)  # --quick: its NLP is built per worker and structure (seconds)
LEVEL_SECONDS = 60.0  # [s] a level stops sending after this
QUICK_LEVEL_SECONDS = 20.0
REQUEST_TIMEOUT = 120.0  # [s] of one HTTP request
SAMPLE_PERIOD = 0.05  # [s] of the trajectories the mix asks for (small responses)
PLAN_TIME_LIMIT = 30.0  # [s] the time_limit of every request of the mix
LEVEL_VARIANTS = 10_000  # [-] request variants kept apart per level (> any level's requests)
LOAD_COUNTS: dict[str, Any] = {}  # benchmarks.load.run's own defaults: 64 clients, 2000-plan soak
QUICK_LOAD_COUNTS: dict[str, Any] = {  # --quick: the same figures, a smoke run's counts
    "latency_plans": 5,
    "levels": (16, 64),
    "plans_per_level": 64,  # one plan per client of the 64-client level at the least
    "soak_plans": 32,  # two plans a client of the soak
}


def _plan_requests(methods: Sequence[str]) -> list[tuple[str, str, dict[str, Any]]]:
    """(label, path, body) of the mix: every offered method on the paper's eq. 29 segment and a
    3-waypoint path."""
    eq29 = np.degrees(EQ29_WAYPOINTS).tolist()
    three = [[0.0, 0.0], [6.0, -4.0], [-3.0, 7.0]]
    limits = {
        "torque": [2.5, 2.5],
        "velocity": [114.59, 114.59],
        "acceleration": [1145.9, 1145.9],
    }
    jerk_limits = {**limits, "jerk": [11459.0, 11459.0]}
    base = {"angle_unit": "deg", "sample_period": SAMPLE_PERIOD, "time_limit": PLAN_TIME_LIMIT}
    mix = []
    for method in methods:
        body: dict[str, Any] = {**base, "method": method, "limits": limits}
        if method == "ruckig":
            body["limits"] = jerk_limits
        if method == "collocation":
            body.update(objective="effort", duration=1.0)
        for name, waypoints in (("eq29", eq29), ("3wp", three)):
            mix.append((f"{method} {name}", "/v1/plan", {**body, "waypoints": waypoints}))
    if "socp" in methods:
        mix.append(
            (
                "socp peak_torque eq29",
                "/v1/plan",
                {
                    **base,
                    "method": "socp",
                    "objective": "peak_torque",
                    "duration": 1.0,
                    "limits": limits,
                    "waypoints": eq29,
                },
            )
        )
    return mix


def _distinct(body: dict[str, Any], variant: int) -> dict[str, Any]:
    """``body`` with its last waypoint moved by ``variant`` micro-degrees: a plan of its own,
    which the service's result cache (api.plan.cache) has not seen, so every request solves."""
    *first, (a, b) = body["waypoints"]
    return {**body, "waypoints": [*first, [a, b + load.MICRO_DEG * variant]]}


def _offered_methods(client: Any) -> list[str]:
    schema = client.get("/openapi.json").json()
    prop = schema["components"]["schemas"]["PlanRequest"]["properties"]["method"]
    for branch in [prop, *prop.get("anyOf", []), *prop.get("allOf", [])]:
        if "enum" in branch:
            return list(branch["enum"])
        if "$ref" in branch:
            ref = schema["components"]["schemas"][branch["$ref"].rsplit("/", 1)[1]]
            if "enum" in ref:
                return list(ref["enum"])
    return ["toppra"]


def _load_level(
    base: str,
    mix: Sequence[tuple[str, str, dict[str, Any]]],
    clients: int,
    max_requests: int,
    seconds: float,
    first_variant: int,
) -> dict[str, Any]:
    """``clients`` threads share at most ``max_requests`` requests, cycling through ``mix``,
    and send none after ``seconds``; request k is moved by ``first_variant + k`` micro-degrees
    (``_distinct``)."""
    import httpx

    counter = itertools.count()
    lock = threading.Lock()
    records: list[dict[str, Any]] = []
    started = time.perf_counter()

    def client_loop() -> None:
        with httpx.Client(base_url=base, timeout=REQUEST_TIMEOUT) as client:
            while True:
                with lock:
                    k = next(counter)
                if k >= max_requests or time.perf_counter() - started > seconds:
                    return
                label, path, body = mix[k % len(mix)]
                t0 = time.perf_counter()
                try:
                    response = client.post(path, json=_distinct(body, first_variant + k))
                    status = response.status_code
                    error = None if status == 200 else f"HTTP {status}"
                except httpx.HTTPError as exc:
                    status, error = None, f"{type(exc).__name__}: {exc}"
                record = {
                    "label": label,
                    "latency": time.perf_counter() - t0,
                    "status": status,
                    "error": error,
                }
                with lock:
                    records.append(record)

    threads = [threading.Thread(target=client_loop) for _ in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - started
    latencies = np.array([r["latency"] for r in records])
    by_label: dict[str, list[float]] = {}
    for r in records:
        by_label.setdefault(r["label"], []).append(r["latency"])
    errors = [r for r in records if r["error"]]
    return {
        "clients": clients,
        "requests": len(records),
        "errors": len(errors),
        "error_kinds": sorted({r["error"] for r in errors}),
        "wall_time": wall,
        "throughput": len(records) / wall if wall > 0 else None,
        "p50": float(np.percentile(latencies, 50)) if len(records) else None,
        "p99": float(np.percentile(latencies, 99)) if len(records) else None,
        "mean": float(latencies.mean()) if len(records) else None,
        "max": float(latencies.max()) if len(records) else None,
        "p50_by_request": {k: float(statistics.median(v)) for k, v in by_label.items()},
    }


def bench_service(
    base_url: str,
    clients: Sequence[int],
    max_requests: int,
    seconds: float,
    warm_up_rounds: int,
    log: Callable[[str], None],
    left_out: Sequence[str] = (),
) -> dict[str, Any]:
    """The mixed-request levels of the module docstring against the server at ``base_url``,
    every offered method but those ``left_out`` in the mix."""
    import httpx

    with httpx.Client(base_url=base_url, timeout=REQUEST_TIMEOUT) as c:
        offered = _offered_methods(c)
    methods = [m for m in offered if m not in left_out]
    mix = _plan_requests(methods)
    warm_up_requests = warm_up_rounds * len(mix)
    warm_started = time.perf_counter()
    _load_level(base_url, mix, WARM_UP_CLIENTS, warm_up_requests, seconds, first_variant=0)
    warm_up = time.perf_counter() - warm_started
    log(f"service: warm-up of {warm_up_requests} requests in {warm_up:.1f} s")
    levels = []
    for i, n in enumerate(clients, start=1):
        variant = i * LEVEL_VARIANTS
        level = _load_level(base_url, mix, n, max(max_requests, n), seconds, variant)
        levels.append(level)
        log(
            f"service, {n} clients: {level['requests']} requests, "
            f"{level['throughput']:.2f} req/s, p50 {level['p50']:.3f} s, "
            f"p99 {level['p99']:.3f} s, {level['errors']} errors"
        )
    return {
        "server": "python -m uvicorn api.main:app (loopback, default settings)",
        "server_workers": os.environ.get("SPM_WORKERS", "default"),
        "methods": methods,
        "left_out": [m for m in offered if m in left_out],
        "mix": [label for label, _, _ in mix],
        "max_requests_per_level": max_requests,
        "warm_up_requests": warm_up_requests,
        "level_time_limit": seconds,
        "warm_up_time": warm_up,
        "levels": levels,
    }


def bench_load(base_url: str, quick: bool, log: Callable[[str], None]) -> dict[str, Any]:
    """``benchmarks.load.run`` against the server at ``base_url`` (QUICK_LOAD_COUNTS if
    ``quick``), with the counts it ran."""
    counts = QUICK_LOAD_COUNTS if quick else LOAD_COUNTS
    results = load.run(base_url, **counts)
    solved = results["latency"]["solved"]
    log(f"load, 1 client: p50 {solved['p50_ms']:.1f} ms over {solved['plans']} plans")
    for level in results["load"]:
        log(
            f"load, {level['clients']} clients: {level['throughput']:.1f} plans/s, "
            f"503s {level['share_503']:.1%}, {level['errors']} errors"
        )
    if results["soak"]:
        log(f"load, soak: max memory growth {results['soak']['max_growth']:.1%}")
    return {**results, "counts": dict(counts)}


def bench_server(
    sections: Sequence[str], quick: bool, log: Callable[[str], None]
) -> dict[str, dict[str, Any]]:
    """The SERVER_SECTIONS among ``sections``, against one server, by section name."""
    out: dict[str, dict[str, Any]] = {}
    # the environment as it is (SPM_WORKERS included, reported); ready at /readyz (workers warm)
    with serve(env=dict(os.environ)) as server:
        if "service" in sections:
            out["service"] = bench_service(
                server.url,
                CLIENTS,
                QUICK_LEVEL_REQUESTS if quick else LEVEL_REQUESTS,
                QUICK_LEVEL_SECONDS if quick else LEVEL_SECONDS,
                QUICK_WARM_UP_ROUNDS if quick else WARM_UP_ROUNDS,
                log,
                QUICK_LEFT_OUT if quick else (),
            )
        if "load" in sections:
            out["load"] = bench_load(server.url, quick, log)
    return out
