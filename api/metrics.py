"""Prometheus metrics of the service, with the official ``prometheus_client``.

==================================  =========  =============================================
name                                type       labels, meaning
==================================  =========  =============================================
``spm_plan_duration_seconds``       histogram  method, objective, status (HTTP): a plan from
                                               its request to its answer [s]
``spm_plan_queue_seconds``          histogram  wait for a free solver process [s]
``spm_plans_in_flight``             gauge      plans being answered now
``spm_worker_restarts_total``       counter    cause (timeout, crash, cancelled, memory:
                                               api.plan.pool.RESTART_CAUSES)
``spm_plan_gridpoints``             histogram  method: the planner's size figure (gridpoints,
                                               or collocation intervals) of a solved plan
``spm_plan_cache_total``            counter    result (hit, miss): solves saved by the cache
``spm_worker_resident_memory_bytes`` gauge     worker (its index): resident memory [B]
``spm_stream_sessions_open``        gauge      ``/v1/stream`` sessions open now
``spm_stream_sessions_total``       counter    ``/v1/stream`` sessions opened
``spm_stream_updates_total``        counter    status (200, 422, ..., superseded): frames
                                               of ``/v1/stream`` answered
``spm_stream_update_seconds``       histogram  a ``/v1/stream`` frame from its arrival to
                                               its answer [s]
``process_*``, ``python_*``                    the standard process metrics of the server
==================================  =========  =============================================

Multiprocess safety: the solver processes never touch a metric. What they report (a plan's size,
its status) comes back to the server process with the plan's result, and the server records it,
so the counts are right however many workers there are. When the server itself runs as several
processes (``uvicorn --workers N``), set ``PROMETHEUS_MULTIPROC_DIR`` to an empty directory
before start: ``/metrics`` then aggregates every server process with the client's
``MultiProcessCollector`` (the per-process memory and the worker gauges are then left out).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator

from prometheus_client import (
    CONTENT_TYPE_LATEST,
    REGISTRY,
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    generate_latest,
)
from prometheus_client.core import GaugeMetricFamily
from prometheus_client.multiprocess import MultiProcessCollector
from prometheus_client.registry import Collector

from api.plan.memory import resident_bytes
from api.plan.pool import RESTART_CAUSES

__all__ = [
    "CONTENT_TYPE",
    "PLANS_IN_FLIGHT",
    "PLAN_CACHE",
    "PLAN_DURATION",
    "PLAN_GRIDPOINTS",
    "PLAN_QUEUE",
    "STREAM_SESSIONS",
    "STREAM_SESSIONS_OPEN",
    "STREAM_UPDATES",
    "STREAM_UPDATE_SECONDS",
    "WORKER_RESTARTS",
    "WorkerMemory",
    "exposition",
    "resident_bytes",
]

CONTENT_TYPE = CONTENT_TYPE_LATEST
MULTIPROC_ENV = "PROMETHEUS_MULTIPROC_DIR"
# [s] from a few ms (a cached plan) to the largest time_limit and its margin
DURATION_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120)
QUEUE_BUCKETS = (0.001, 0.005, 0.01, 0.05, 0.1, 0.5, 1, 5, 10, 30)  # [s]
SIZE_BUCKETS = (10, 30, 100, 300, 1000, 3000, 10000, 30000)  # [-] gridpoints

PLAN_DURATION = Histogram(
    "spm_plan_duration_seconds",
    "Time from a plan's request to its answer, by method, objective and HTTP status",
    ("method", "objective", "status"),
    buckets=DURATION_BUCKETS,
)
PLAN_QUEUE = Histogram(
    "spm_plan_queue_seconds", "Time a plan waited for a free solver process", buckets=QUEUE_BUCKETS
)
PLANS_IN_FLIGHT = Gauge(
    "spm_plans_in_flight", "Plans being answered now", multiprocess_mode="livesum"
)
WORKER_RESTARTS = Counter(
    "spm_worker_restarts_total", "Solver processes stopped and replaced, by cause", ("cause",)
)
for _cause in RESTART_CAUSES:  # every cause exported from the start, at 0
    WORKER_RESTARTS.labels(_cause)
PLAN_GRIDPOINTS = Histogram(
    "spm_plan_gridpoints",
    "The planner's size figure of a solved plan (gridpoints or intervals), by method",
    ("method",),
    buckets=SIZE_BUCKETS,
)
PLAN_CACHE = Counter(
    "spm_plan_cache_total",
    "Plans answered from the result cache (hit) or solved (miss)",
    ("result",),
)
# Not a gauge ``spm_stream_sessions``: that is the family name of the counter below.
STREAM_SESSIONS_OPEN = Gauge(
    "spm_stream_sessions_open", "/v1/stream sessions open now", multiprocess_mode="livesum"
)
STREAM_SESSIONS = Counter("spm_stream_sessions_total", "/v1/stream sessions opened")
STREAM_UPDATES = Counter(
    "spm_stream_updates_total",
    "/v1/stream frames answered, by status (HTTP, or superseded)",
    ("status",),
)
STREAM_UPDATE_SECONDS = Histogram(
    "spm_stream_update_seconds",
    "Time from a /v1/stream frame's arrival to its answer",
    buckets=DURATION_BUCKETS,
)


class WorkerMemory(Collector):
    """``spm_worker_resident_memory_bytes`` of the pids that ``pids()`` gives at scrape time."""

    def __init__(self, pids: Callable[[], Iterable[int]]) -> None:
        self.pids = pids

    def collect(self) -> Iterator[GaugeMetricFamily]:
        family = GaugeMetricFamily(
            "spm_worker_resident_memory_bytes",
            "Resident memory of each solver process",
            labels=("worker",),
        )
        for index, pid in enumerate(sorted(self.pids())):
            rss = resident_bytes(pid)
            if rss is not None:
                family.add_metric((str(index),), float(rss))
        yield family


def exposition(workers: WorkerMemory | None = None) -> bytes:
    """The text of ``GET /metrics``: every metric above (see the module's docstring)."""
    if os.environ.get(MULTIPROC_ENV):
        registry = CollectorRegistry()
        MultiProcessCollector(registry)  # type: ignore[no-untyped-call]
        return generate_latest(registry)
    text = generate_latest(REGISTRY)
    if workers is not None:
        extra = CollectorRegistry()
        extra.register(workers)
        text += generate_latest(extra)
    return text
