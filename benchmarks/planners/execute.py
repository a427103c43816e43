"""The batch of benchmarks.planners on an executor: every spec submitted, results collected.

Tasks (``benchmarks.planners.task.run_task``) go to any ``concurrent.futures.Executor``: a local
process pool by default, a Dask cluster with ``--executor dask`` (``--scheduler ADDRESS``, or a
local loopback cluster without one; its workers must be able to import this project)
(``make_executor``). The equal-duration runs of a problem are submitted when its ``toppra`` run
is done. One progress line per finished task goes to stderr.
"""

from __future__ import annotations

import concurrent.futures as cf
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from benchmarks.planners.setup import (
    EFFORT_WEIGHT,
    EQUAL_DURATION_FACTOR,
    METHOD_ORDER,
    PLAN_TIME_LIMIT,
    Problem,
)
from benchmarks.planners.task import RESULT_KEYS, limits_dict, method_unavailable, run_task
from planner.trajectory import Limits

__all__ = ["execute", "make_executor"]


def _spec(
    problem: Problem,
    limit_set: str,
    limits: Limits,
    method: str,
    objective: str,
    run: str,
    time_limit: float,
    **extra: Any,
) -> dict[str, Any]:
    spec = {
        "problem": problem.name,
        "waypoints": problem.waypoints,
        "limit_set": limit_set,
        "limits": limits_dict(limits),
        "method": method,
        "objective": objective,
        "run": run,
        "duration_target": extra.get("duration"),
        "time_limit": time_limit,
    }
    spec.update(extra)
    return spec


def _first_specs(
    problem: Problem, limit_set: str, limits: Limits, methods: Sequence[str], time_limit: float
) -> list[dict[str, Any]]:
    """The runs that need nothing else: every method's time optimum, socp's time_effort."""
    specs = []
    for method in methods:
        extra: dict[str, Any] = {"slow_factor": EQUAL_DURATION_FACTOR} if method == "toppra" else {}
        specs.append(_spec(problem, limit_set, limits, method, "time", "time", time_limit, **extra))
        if method == "socp":
            specs.append(
                _spec(
                    problem,
                    limit_set,
                    limits,
                    "socp",
                    "time_effort",
                    "time_effort",
                    time_limit,
                    effort_weight=EFFORT_WEIGHT,
                )
            )
    return specs


def _equal_duration_specs(
    toppra_spec: dict[str, Any], toppra_duration: float, methods: Sequence[str]
) -> list[dict[str, Any]]:
    """The runs at T_eq, once the problem's toppra time is known."""
    duration = EQUAL_DURATION_FACTOR * toppra_duration
    out = []
    for method, objective in (("collocation", "effort"), ("socp", "peak_torque")):
        if method in methods:
            spec = {k: v for k, v in toppra_spec.items() if k != "slow_factor"}
            spec.update(
                method=method,
                objective=objective,
                run=f"{objective}@T_eq",
                duration=duration,
                duration_target=duration,
            )
            out.append(spec)
    return out


def _equal_duration_count(methods: Sequence[str]) -> int:
    return ("collocation" in methods) + ("socp" in methods)


def execute(
    executor: cf.Executor,
    problems: Sequence[Problem],
    limit_sets: dict[str, Limits],
    methods: Sequence[str] = METHOD_ORDER,
    time_limit: float = PLAN_TIME_LIMIT,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run every task on ``executor``; the results in submission order."""
    started = time.perf_counter()
    pending: dict[cf.Future[dict[str, Any]], tuple[int, dict[str, Any]]] = {}
    results: dict[int, dict[str, Any]] = {}
    order = 0
    first = [
        spec
        for name, limits in limit_sets.items()
        for problem in problems
        for spec in _first_specs(problem, name, limits, methods, time_limit)
    ]
    total = len(first) + _equal_duration_count(methods) * len(problems) * len(limit_sets) * (
        "toppra" in methods
    )

    unavailable = {m: method_unavailable(m) for m in methods}
    failed = 0

    def submit(spec: dict[str, Any]) -> None:
        nonlocal order
        reason = unavailable[spec["method"]]
        if reason is None:
            pending[executor.submit(run_task, spec)] = (order, spec)
        else:
            results[order] = {key: spec[key] for key in RESULT_KEYS}
            results[order].update(status="skipped", error={"type": "Skipped", "message": reason})
            if progress:
                _progress(len(results), total, failed, started, results[order])
        order += 1

    for spec in first:
        submit(spec)
    while pending:
        done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
        for future in done:
            index, spec = pending.pop(future)
            try:
                result = future.result()
            except Exception as error:  # a task that crashed, not a planner error
                result = {key: spec[key] for key in RESULT_KEYS}
                result.update(
                    status="failed",
                    error={"type": type(error).__name__, "message": str(error)},
                )
            results[index] = result
            failed += result["status"] != "ok"
            if spec["method"] == "toppra":
                if result["status"] == "ok":
                    for follow in _equal_duration_specs(spec, result["duration"], methods):
                        submit(follow)
                else:
                    total -= _equal_duration_count(methods)
            if progress:
                _progress(len(results), total, failed, started, result)
    return [results[k] for k in sorted(results)]


def _progress(done: int, total: int, failed: int, started: float, result: dict[str, Any]) -> None:
    what = f"{result['limit_set']}/{result['problem']} {result['method']} {result['run']}"
    if result["status"] == "ok":
        outcome = f"ok T = {result['duration']:.4f} s"
    elif result["status"] == "skipped":
        outcome = f"skipped ({result['error']['message']})"
    else:
        outcome = f"FAILED {result.get('error', {}).get('type', '?')}"
    wall = result.get("wall_time")
    took = f" in {wall:.2f} s" if wall is not None else ""
    print(
        f"[{done}/{total}] {what}: {outcome}{took} "
        f"({failed} failed, {time.perf_counter() - started:.1f} s elapsed)",
        file=sys.stderr,
        flush=True,
    )


@contextmanager
def make_executor(
    kind: str, workers: int, scheduler: str | None
) -> Iterator[tuple[cf.Executor, str]]:
    """A process pool, or the executor of a Dask client (``scheduler``, or a local cluster)."""
    if kind == "process":
        with cf.ProcessPoolExecutor(max_workers=workers) as pool:
            yield pool, f"process pool of {workers}"
        return
    if kind != "dask":
        raise ValueError(f"unknown executor {kind!r}")
    from distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler) as client:  # type: ignore[no-untyped-call]
            yield client.get_executor(pure=False), f"dask cluster at {scheduler}"
        return
    with (
        LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        Client(cluster) as client,  # type: ignore[no-untyped-call]
    ):
        yield client.get_executor(pure=False), f"local dask cluster of {workers}"
