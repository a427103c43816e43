"""A mixed soak with the solver processes' memory recorded: ``python -m benchmarks.soak
--minutes N --out DIR``.

Against the real server (default settings, ``SPM_WORKER_MAX_RSS_MB`` from ``--max-rss-mb`` if
given; 127.0.0.1, started here), CLIENTS threads send, for ``minutes``, plans drawn from a
seeded generator (``mixed_plan``): every method (toppra, socp, ruckig, collocation), every
objective it takes, waypoint counts from 2 to each method's WAYPOINTS bound, limits on torque and
velocity, with an acceleration limit or without, jerk limits for the methods that take them,
spline and linear paths, sample periods from 1 to 20 ms, JSON, CSV or PNG. Every
SAMPLE_INTERVAL the server's ``/metrics`` is read: the resident memory of the server and of each
solver process, and the solver processes replaced, by cause. The curve, the statuses and the
largest figures are returned by ``run(base_url, seconds)`` (tests/benchmarks/test_soak.py runs
its quick form) and written by ``main`` to ``DIR/soak.json`` and ``DIR/soak.md``.

A status other than 200, 422 (a drawn plan that is infeasible, or past its time limit) or 503
with Retry-After (every solver process busy) is an error. Loops are bounded in time and only
ever address the loopback server.
"""

from __future__ import annotations

import argparse
import json
import re
import threading
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from benchmarks import server

__all__ = [
    "QUICK_TIME_LIMIT",
    "QUICK_WAYPOINTS",
    "WAYPOINTS",
    "mixed_plan",
    "render_markdown",
    "run",
    "sample_metrics",
]

CLIENTS = 3  # [-] threads sending plans: one more than the default solver processes
SAMPLE_INTERVAL = 10.0  # [s] between two readings of /metrics
POLL = 0.2  # [s] between two looks at the clients
HTTP_TIMEOUT = 120.0  # [s] of one request
SETTLE = 30.0  # [s] at most, after the load, for replaced solver processes to be ready again
TIME_LIMIT = 10.0  # [s] of each drawn plan
OK_STATUSES = ("200", "422")
# [-] the most waypoints drawn, by method: each method's plans up to some seconds (api.plan.cost)
WAYPOINTS = {"toppra": 300, "socp": 150, "ruckig": 30, "collocation": 40}
QUICK_WAYPOINTS = {"toppra": 50, "socp": 30, "ruckig": 10, "collocation": 12}  # ``--quick``
QUICK_TIME_LIMIT = 3.0  # [s] of each plan of ``--quick``
OBJECTIVES = {
    "toppra": ("time",),
    "socp": ("time", "time_effort", "peak_torque"),
    "ruckig": ("time",),
    "collocation": ("time", "effort", "peak_torque"),
}
JERK_METHODS = ("ruckig", "collocation")
FORMATS = {"json": "application/json", "csv": "text/csv", "png": "image/png"}
FORMAT_WEIGHTS = (0.8, 0.15, 0.05)


def mixed_plan(
    rng: np.random.Generator,
    waypoints: Mapping[str, int] = WAYPOINTS,
    time_limit: float = TIME_LIMIT,
) -> tuple[dict[str, Any], str]:
    """A plan request of the mix (module docstring), and the media type to ask for;
    ``waypoints``: the most drawn, by method; ``time_limit`` [s] of each."""
    method = str(rng.choice(list(waypoints)))
    k = int(rng.integers(2, waypoints[method] + 1))
    turns = rng.uniform(0.2, 2.0) * k / 73.0
    s = np.linspace(0.0, 2.0 * np.pi * turns, k) + rng.uniform(0, 2 * np.pi)
    radius = rng.uniform(3.0, 10.0) * np.linspace(0.4, 1.0, k)  # [deg], inside the workspace
    path = np.stack([radius * np.sin(s), radius * np.cos(s)], axis=1)
    limits: dict[str, Any] = {
        "torque": [float(rng.uniform(1.5, 4.0))] * 2,
        "velocity": [float(rng.uniform(60.0, 180.0))] * 2,
    }
    if method == "ruckig" or rng.random() < 0.3:
        limits["acceleration"] = [float(rng.uniform(1500.0, 4000.0))] * 2
    if method in JERK_METHODS and (method == "ruckig" or rng.random() < 0.3):
        limits["jerk"] = [float(rng.uniform(5e4, 2e5))] * 2
    objective = str(rng.choice(OBJECTIVES[method]))
    body: dict[str, Any] = {
        "waypoints": np.round(path, 6).tolist(),
        "angle_unit": "deg",
        "method": method,
        "objective": objective,
        "limits": limits,
        "path": "linear" if rng.random() < 0.2 else "spline",
        "sample_period": float(rng.choice([0.001, 0.005, 0.01, 0.02])),
        "time_limit": time_limit,
    }
    if objective in ("peak_torque", "effort"):
        body["duration"] = float(0.3 * k + rng.uniform(1.0, 3.0))  # [s] slower than the optimum
    if objective == "time_effort":
        body["effort_weight"] = float(rng.uniform(0.01, 1.0))
    fmt = str(rng.choice(list(FORMATS), p=FORMAT_WEIGHTS))
    return body, FORMATS[fmt]


def sample_metrics(base_url: str) -> dict[str, Any]:
    """The resident memory of the server and each worker [B], and the restarts by cause."""
    text = httpx.get(f"{base_url}/metrics", timeout=HTTP_TIMEOUT).text
    served = re.search(r"^process_resident_memory_bytes (\S+)$", text, re.M)
    workers = re.findall(r'^spm_worker_resident_memory_bytes\{worker="(\d+)"\} (\S+)$', text, re.M)
    restarts = re.findall(r'^spm_worker_restarts_total\{cause="(\w+)"\} (\S+)$', text, re.M)
    return {
        "server": float(served[1]) if served else float("nan"),
        "workers": {w: float(v) for w, v in workers},
        "restarts": {cause: float(v) for cause, v in restarts},
    }


def _client(
    base_url: str,
    seed: int,
    deadline: float,
    statuses: Counter[str],
    waypoints: Mapping[str, int],
    time_limit: float,
) -> None:
    rng = np.random.default_rng(seed)
    with httpx.Client(base_url=base_url, timeout=HTTP_TIMEOUT) as http:
        while time.monotonic() < deadline:
            body, accept = mixed_plan(rng, waypoints, time_limit)
            try:
                response = http.post("/v1/plan", json=body, headers={"Accept": accept})
            except httpx.TransportError:
                statuses["transport"] += 1
                continue
            status = str(response.status_code)
            if status == "503" and "retry-after" not in response.headers:
                status = "503 without Retry-After"
            statuses[status] += 1


def _settled(base_url: str, started: float, workers: int) -> dict[str, Any]:
    """A reading of /metrics once ``workers`` solver processes are running again (those replaced
    at the end of the load start meanwhile), or after SETTLE seconds."""
    until = time.monotonic() + SETTLE
    while True:
        point = {"t": time.monotonic() - started, **sample_metrics(base_url)}
        if len(point["workers"]) >= workers or time.monotonic() >= until:
            return point
        time.sleep(POLL)


def run(
    base_url: str,
    seconds: float,
    clients: int = CLIENTS,
    seed: int = 0,
    interval: float = SAMPLE_INTERVAL,
    waypoints: Mapping[str, int] = WAYPOINTS,
    time_limit: float = TIME_LIMIT,
) -> dict[str, Any]:
    """Every figure of the module's docstring, ``seconds`` of the mix against ``base_url``
    (``waypoints`` and ``time_limit``: see ``mixed_plan``)."""
    started = time.monotonic()
    deadline = started + seconds
    statuses: Counter[str] = Counter()
    threads = [
        threading.Thread(
            target=_client, args=(base_url, seed + i, deadline, statuses, waypoints, time_limit)
        )
        for i in range(clients)
    ]
    curve = [{"t": 0.0, **sample_metrics(base_url)}]
    for thread in threads:
        thread.start()
    reading = started + interval
    while any(thread.is_alive() for thread in threads):
        time.sleep(POLL)
        if time.monotonic() >= reading:
            curve.append({"t": time.monotonic() - started, **sample_metrics(base_url)})
            reading += interval
    curve.append(_settled(base_url, started, max(len(p["workers"]) for p in curve)))
    peak = max((max(p["workers"].values(), default=0.0) for p in curve), default=0.0)
    errors = sum(n for s, n in statuses.items() if s not in (*OK_STATUSES, "503"))
    return {
        "seconds": time.monotonic() - started,
        "clients": clients,
        "seed": seed,
        "plans": sum(statuses.values()),
        "statuses": dict(statuses),
        "errors": errors,
        "curve": curve,
        "peak_worker_bytes": peak,
        "final": curve[-1],
    }


def render_markdown(results: dict[str, Any], every: float = 60.0) -> str:
    """The memory curve [MB], one row about every ``every`` seconds, and the totals."""
    lines = [
        f"{results['plans']} plans in {results['seconds'] / 60:.1f} min from "
        f"{results['clients']} clients (seed {results['seed']}): statuses "
        f"{json.dumps(results['statuses'], sort_keys=True)}, errors {results['errors']}.",
        "",
        "| t [min] | server [MB] | workers [MB] | restarts by cause |",
        "| ---: | ---: | --- | --- |",
    ]
    shown = -every
    for point in results["curve"]:
        if point["t"] - shown < every and point is not results["curve"][-1]:
            continue
        shown = point["t"]
        workers = ", ".join(f"{v / 2**20:.0f}" for _, v in sorted(point["workers"].items()))
        restarts = ", ".join(f"{c} {n:.0f}" for c, n in sorted(point["restarts"].items()) if n)
        lines.append(
            f"| {point['t'] / 60:.1f} | {point['server'] / 2**20:.0f} | {workers} | "
            f"{restarts or '-'} |"
        )
    lines.append("")
    lines.append(f"Largest worker reading: {results['peak_worker_bytes'] / 2**20:.0f} MB.")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="length of the soak")
    parser.add_argument("--out", type=Path, default=Path("out/soak"), help="for soak.json/md")
    parser.add_argument("--max-rss-mb", type=int, help="SPM_WORKER_MAX_RSS_MB (0: never)")
    parser.add_argument("--clients", type=int, default=CLIENTS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="smaller plans (QUICK_WAYPOINTS)")
    args = parser.parse_args(argv)
    env = server.clean_env()
    if args.max_rss_mb is not None:
        env["SPM_WORKER_MAX_RSS_MB"] = str(args.max_rss_mb)
    with server.serve(env) as running:
        quick = {"waypoints": QUICK_WAYPOINTS, "time_limit": QUICK_TIME_LIMIT}
        mix: dict[str, Any] = quick if args.quick else {}
        results = run(running.url, 60.0 * args.minutes, args.clients, args.seed, **mix)
    results["settings"] = {k: v for k, v in env.items() if k.startswith("SPM_")}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "soak.json").write_text(json.dumps(results, indent=2) + "\n")
    (args.out / "soak.md").write_text(render_markdown(results))
    print(render_markdown(results))
    return 1 if results["errors"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
