"""The solver processes of ``POST /v1/plan``: one process per worker, spawned, BLAS pinned.

CasADi and Ipopt are not thread-safe and a solve is CPU-bound, so every plan runs in a process of
its own pool, never on the event loop or in a thread. The pool is ``size`` workers, each one
process (``spawn`` start method) with a socket to it (api.plan.process, which says why not a
``ProcessPoolExecutor``): a solve that overruns its bound can then be stopped by killing its
own process, without breaking the solves of the other requests.

Start-up (``SolverPool.start``): every worker's process is spawned, its initializer imports the
planner, and it runs the pool's ``warm_up`` call (one small plan), all before ``ready`` turns
true; so the first user's plan pays none of it. A worker that replaces a dead one is started
the same way at once, in the background.

The life of a plan (``SolverPool.run``):

1. It takes an idle worker, waiting at most ``queue_timeout`` [s]; if none frees up in time, it
   raises ``PoolBusy`` (the service answers 503 with Retry-After). ``on_queue`` gets the wait.
2. A worker whose process is found dead (killed while idle) is replaced before the plan is
   handed to it; a worker still starting is awaited (bounded by WORKER_START_TIMEOUT, not
   counted in the plan's bound).
3. The plan runs in the worker, awaited without blocking the loop, at most ``timeout`` [s] (the
   route passes ``time_limit + solve_margin``). Past that bound the worker's process is killed
   (SIGKILL) and replaced, and ``WorkerTimeout`` is raised.
4. A worker whose process dies during the plan (a crash of a native solver, an out-of-memory
   kill) is replaced and the plan runs once more on the new worker (plans are deterministic and
   free of side effects); if that one dies too, ``WorkerFailed`` is raised (503 worker-failed).
5. Otherwise, also when the call raised in the worker (a planner error), the worker goes back
   to the idle queue. Workers live as long as the app, so what a planner caches per process
   (CasADi functions) is reused by later requests.

Lanes (api.plan.lanes): ``reserved`` of the workers are kept for cheap calls
(``run(..., cheap=True)``: plans predicted cheap, api.plan.cost); an expensive call waits only
for the others, a cheap one takes a cheap worker first, else any. So a small plan does not
wait behind large ones however many of those arrive.

Memory: a worker whose resident memory (``/proc/<pid>/statm``, api.plan.memory; the figure of
``spm_worker_resident_memory_bytes``) is over ``max_rss`` [B] after a call is replaced once the
call has returned (its result is not touched): a solver process keeps what a large plan made it
grow to (CasADi's functions, the allocator's arenas), and so is bounded by how large the largest
plan since its start was. The bound is never less than MEMORY_FLOOR above what the worker was
resident in once started and warmed up: replacing it could not make it smaller (a warning says
when ``max_rss`` is below a fresh process).

Every replacement is counted in ``restarts`` by cause (RESTART_CAUSES: ``timeout``, ``crash``,
``cancelled``, ``memory``) and reported to ``on_restart``.

BLAS threads: each worker sets them to 1 in its initializer (api.plan.blas), before it imports
numpy. That holds because this module, which a spawned process imports to find the initializer,
imports only the standard library and its own light modules at its top (``api/__init__.py``
imports nothing); ``worker_info`` reports it.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing
import os
import signal
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, TypeVar

from api.plan.blas import BLAS_THREAD_VARIABLES, pin_blas_threads
from api.plan.lanes import CHEAP, CHEAP_CALL, GENERAL, GENERAL_CALL, Lanes
from api.plan.memory import resident_bytes
from api.plan.process import ProcessDied, SolverProcess

__all__ = [
    "MEMORY_FLOOR",
    "RESTART_CAUSES",
    "WORKER_START_TIMEOUT",
    "PoolBusy",
    "SolverPool",
    "WorkerFailed",
    "WorkerTimeout",
    "initialize_worker",
    "worker_info",
]

A = TypeVar("A")
R = TypeVar("R")

WORKER_START_TIMEOUT = 120.0  # [s] for a new process to spawn, import the planner and warm up
# no fork: the server's threads and event loop stay out of the workers
START_METHOD: Literal["spawn"] = "spawn"
ATTEMPTS = 2  # runs of one plan: the first, and one more on a fresh worker if its process died
# why a worker was replaced: past its bound, died, its call cancelled while running, grown past
# max_rss (the label values of spm_worker_restarts_total)
RESTART_CAUSES = ("timeout", "crash", "cancelled", "memory")
# [B] a worker is never replaced for memory within this of its resident memory once started: a
# fresh process would be as large (the small plans' own growth is less, measured: ~80 MB)
MEMORY_FLOOR = 128 * 2**20

_numpy_before_initializer: bool | None = None  # set in a worker by initialize_worker
log = logging.getLogger(__name__)


def initialize_worker() -> None:
    """Runs first in every worker process: pin BLAS threads, ignore Ctrl-C, import the planner."""
    global _numpy_before_initializer
    _numpy_before_initializer = "numpy" in sys.modules
    pin_blas_threads()
    # The server stops its workers itself; a terminal's Ctrl-C reaches the whole process group.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import planner.planning  # noqa: F401  # numpy, scipy and the solvers, once per process


def worker_info(_: object = None) -> dict[str, Any]:
    """What a worker reports about itself: its pid, the BLAS variables, whether numpy was
    already imported when its initializer ran (it must not have been). The argument is
    ignored (``SolverPool.run`` passes one)."""
    return {
        "pid": os.getpid(),
        "numpy_before_initializer": _numpy_before_initializer,
        "environment": {name: os.environ.get(name) for name in BLAS_THREAD_VARIABLES},
    }


class PoolBusy(Exception):
    """No worker became free in time, or a new worker process did not start."""


class WorkerTimeout(Exception):
    """A call ran past its bound; its worker process was stopped and replaced."""


class WorkerFailed(Exception):
    """A call's worker process died, and so did the fresh one it was run on again."""


@dataclass(eq=False)  # hashed by identity: the pool keeps a set of them
class _Worker:
    """One solver process (api.plan.process)."""

    process: SolverProcess
    lane: str = GENERAL  # api.plan.lanes: CHEAP (kept for cheap calls) or GENERAL
    pid: int | None = None  # known once the process has started
    fresh_rss: int | None = None  # [B] resident once started (and warmed up)
    starting: asyncio.Task[None] | None = None  # its start-up, once begun

    def alive(self) -> bool:
        """Whether the process is running (True before it has been spawned)."""
        return self.process.alive()

    def stop(self) -> None:
        """Kill the process, whatever it is doing: a call it is answering raises ProcessDied."""
        self.process.stop()
        if self.starting is not None:
            self.starting.cancel()


class SolverPool:
    """``size`` worker processes and a queue of the idle ones (see the module's docstring).

    Build it, and call ``start``, ``run`` and ``close``, on the event loop that serves the
    requests. ``warm_up(lane)`` (picklable) runs once in every new worker process, told its
    lane (api.plan.lanes);
    ``on_restart(cause)`` and ``on_queue(seconds)`` are told of replacements and waits.
    ``reserved`` workers (fewer than ``size``) are kept for cheap calls; a worker over
    ``max_rss`` [B] after a call, and ``memory_floor`` [B] over its size once started, is
    replaced (None: never).
    """

    def __init__(
        self,
        size: int,
        queue_timeout: float,
        warm_up: Callable[[str], object] | None = None,
        on_restart: Callable[[str], None] | None = None,
        on_queue: Callable[[float], None] | None = None,
        reserved: int = 0,
        max_rss: int | None = None,
        memory_floor: int = MEMORY_FLOOR,
    ) -> None:
        if size < 1:
            raise ValueError(f"a solver pool needs at least 1 worker, got {size}")
        if not 0 <= reserved < size:
            raise ValueError(
                f"reserved workers must be in [0, {size - 1}] of {size}, got {reserved}"
            )
        self.size = size
        self.reserved = reserved  # [-] workers of the CHEAP lane
        self.max_rss = max_rss  # [B]
        self.memory_floor = memory_floor  # [B] (MEMORY_FLOOR; a test may take 0)
        self.queue_timeout = queue_timeout  # [s]
        self.warm_up = warm_up
        self.on_restart = on_restart
        self.on_queue = on_queue
        self._context = multiprocessing.get_context(START_METHOD)
        self._lanes: Lanes[_Worker] = Lanes()
        self._workers: set[_Worker] = set()
        self.restarts: Counter[str] = Counter()  # workers stopped and replaced, by cause
        self.started = False  # every first worker has started and warmed up (``start``)
        self.closed = False  # ``close`` was called: no new workers, calls fail at once
        for index in range(size):
            self._lanes.put(self._new_worker(CHEAP if index < reserved else GENERAL))

    @property
    def replaced(self) -> int:
        """Workers stopped and replaced so far, for any cause."""
        return sum(self.restarts.values())

    @property
    def pids(self) -> list[int]:
        """The pids of the worker processes that have started."""
        return sorted(w.pid for w in self._workers if w.pid is not None)

    def _new_worker(self, lane: str) -> _Worker:
        worker = _Worker(SolverProcess(self._context, initialize_worker), lane)
        self._workers.add(worker)
        return worker

    def _replace(self, worker: _Worker, cause: str) -> _Worker:
        """Stop ``worker`` and return a new one, already starting in the background."""
        worker.stop()
        if self.closed:
            raise WorkerFailed("the service stopped its solver processes before the call ended")
        self._workers.discard(worker)
        self.restarts[cause] += 1
        log.warning("solver process %s stopped and replaced (%s)", worker.pid, cause)
        if self.on_restart is not None:
            self.on_restart(cause)
        new = self._new_worker(worker.lane)
        self._begin_start(new)
        return new

    async def start(self) -> None:
        """Spawn and warm up every worker; ``started`` is true once all have."""
        await asyncio.gather(*(self._ensure_started(w) for w in list(self._workers)))
        self.started = True

    async def _acquire(self, cheap: bool) -> _Worker:
        try:
            return await self._lanes.get(CHEAP_CALL if cheap else GENERAL_CALL, self.queue_timeout)
        except TimeoutError:
            usable = self.size if cheap else self.size - self.reserved
            raise PoolBusy(
                f"all {usable} solver processes this plan may use stayed busy for "
                f"{self.queue_timeout:g} s"
            ) from None

    def _memory_bound(self, worker: _Worker) -> int | None:
        """[B] past which ``worker`` is replaced after a call: ``max_rss``, but never within
        MEMORY_FLOOR of what it was resident in once started (a fresh one would be as large)."""
        if self.max_rss is None:
            return None
        return max(self.max_rss, (worker.fresh_rss or 0) + self.memory_floor)

    def _release(self, worker: _Worker) -> None:
        """``worker`` back to its lane; replaced first if it has grown past its bound."""
        started = worker.starting is not None and worker.starting.done()
        bound = self._memory_bound(worker)
        if bound is not None and not self.closed and started and worker.pid is not None:
            rss = resident_bytes(worker.pid)
            if rss is not None and rss > bound:
                log.info(
                    "solver process %d is resident in %.0f MB, over %.0f MB",
                    worker.pid,
                    rss / 2**20,
                    bound / 2**20,
                )
                worker = self._replace(worker, "memory")
        self._lanes.put(worker)

    def _begin_start(self, worker: _Worker) -> asyncio.Task[None]:
        if worker.starting is None:
            worker.starting = asyncio.ensure_future(self._start(worker))
            # A start nobody awaits (a replacement) must not log "exception never retrieved".
            worker.starting.add_done_callback(lambda task: task.cancelled() or task.exception())
        return worker.starting

    async def _ensure_started(self, worker: _Worker) -> None:
        await asyncio.shield(self._begin_start(worker))

    async def _start(self, worker: _Worker) -> None:
        async def call(fn: Callable[..., Any], *args: Any) -> Any:
            return await worker.process.call(fn, *args)

        async def start() -> None:
            began = time.perf_counter()
            info = await call(worker_info)
            worker.pid = int(info["pid"])
            if self.warm_up is not None:
                await call(self.warm_up, worker.lane)
            worker.fresh_rss = fresh = resident_bytes(worker.pid)
            log.info(
                "solver process %d ready in %.2f s, resident in %.0f MB",
                worker.pid,
                time.perf_counter() - began,
                (fresh or 0) / 2**20,
            )
            if self.max_rss is not None and fresh is not None and fresh > self.max_rss:
                log.warning(
                    "a fresh solver process is resident in %.0f MB, over the bound of %.0f MB "
                    "(SPM_WORKER_MAX_RSS_MB): each is replaced only past %.0f MB more",
                    fresh / 2**20,
                    self.max_rss / 2**20,
                    self.memory_floor / 2**20,
                )

        try:
            await asyncio.wait_for(start(), WORKER_START_TIMEOUT)
        except TimeoutError:
            raise PoolBusy(
                f"a solver process did not start within {WORKER_START_TIMEOUT:g} s"
            ) from None

    async def _ready_worker(self, worker: _Worker) -> _Worker:
        """``worker``, or its replacement if its process is found dead, once started."""
        for _ in range(ATTEMPTS):
            if not worker.alive():
                worker = self._replace(worker, "crash")
            try:
                await self._ensure_started(worker)
                return worker
            except ProcessDied:  # died while starting
                worker = self._replace(worker, "crash")
            except asyncio.CancelledError:
                starting = worker.starting
                if self.closed and starting is not None and starting.cancelled():
                    raise WorkerFailed("the service stopped its solver processes") from None
                raise
        raise WorkerFailed("new solver processes died while starting")

    async def run(self, fn: Callable[[A], R], arg: A, timeout: float, cheap: bool = False) -> R:
        """``fn(arg)`` in a worker process, at most ``timeout`` [s] once the process has started;
        ``cheap``: it may also run on the workers kept for cheap calls.

        ``fn``, ``arg`` and the result must be picklable; what ``fn`` raises is raised here.
        Raises PoolBusy, WorkerTimeout or WorkerFailed (see the module's docstring; also
        WorkerFailed once the pool is closed).
        """
        if self.closed:
            raise WorkerFailed("the service has stopped its solver processes")
        queued = time.perf_counter()
        worker = await self._acquire(cheap)
        if self.on_queue is not None:
            self.on_queue(time.perf_counter() - queued)
        try:
            for attempt in range(1, ATTEMPTS + 1):
                worker = await self._ready_worker(worker)
                if self.closed:  # closed while the worker started: its process is stopped
                    raise WorkerFailed("the service stopped its solver processes")
                try:
                    result: R = await asyncio.wait_for(worker.process.call(fn, arg), timeout)
                    return result
                except TimeoutError:
                    worker = self._replace(worker, "timeout")
                    raise WorkerTimeout(f"the call did not finish within {timeout:g} s") from None
                except ProcessDied:
                    worker = self._replace(worker, "crash")
                    if attempt == ATTEMPTS:
                        raise WorkerFailed(
                            f"the solver process died during the call, {ATTEMPTS} times in a row"
                        ) from None
                except asyncio.CancelledError:  # the process is busy with it: replace it
                    worker = self._replace(worker, "cancelled")
                    raise
            raise AssertionError("unreachable: the last attempt returns or raises")
        finally:
            self._release(worker)

    def close(self) -> None:
        """Stop every worker process, idle or busy; calls still running raise WorkerFailed."""
        self.closed = True
        for worker in list(self._workers):
            worker.stop()
        self._workers.clear()
        self.started = False
