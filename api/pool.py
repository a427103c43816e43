"""The solver processes of ``POST /v1/plan``: one process per worker, spawned, BLAS pinned.

CasADi and Ipopt are not thread-safe and a solve is CPU-bound, so every plan runs in a process of
its own pool, never on the event loop or in a thread. The pool is ``size`` workers, each a
``concurrent.futures.ProcessPoolExecutor`` of one process (``spawn`` start method) rather than
one executor of ``size`` processes: a solve that overruns its bound can then be stopped by
killing its own process, without breaking the solves of the other requests.

The life of a plan (``SolverPool.run``):

1. It takes an idle worker, waiting at most ``queue_timeout`` [s]; if none frees up in time, it
   raises ``PoolBusy`` (the service answers 503 with Retry-After).
2. A worker whose process has not started yet starts it first (spawn, then the initializer
   imports the planner, a second or two), bounded by WORKER_START_TIMEOUT; this is not counted
   in the plan's own bound.
3. The plan runs in the worker, awaited without blocking the loop, at most ``timeout`` [s] (the
   route passes ``time_limit + solve_margin``; the planners check their own ``time_limit`` only
   between steps, so they may overrun it a little). Past that bound the worker's process is
   killed (SIGKILL), its executor shut down and a new worker, whose process starts on first
   use, takes its place; it raises ``WorkerTimeout`` (the service answers 503 solver-timeout
   with Retry-After). A worker whose process dies (a crash, an out-of-memory kill) is replaced
   the same way and the caller gets the ``BrokenProcessPool`` (a 500, logged).
4. Otherwise, also when the call raised in the worker (a planner error), the worker goes back
   to the idle queue. Workers live as long as the app, so what a
   planner caches per process (CasADi functions) is reused by later requests.

BLAS threads: each worker sets BLAS_THREAD_VARIABLES to 1 in its initializer, before it imports
numpy. That holds because this module, which a spawned process imports to find the initializer,
imports only the standard library at its top (``api/__init__.py`` imports nothing either);
``worker_info`` reports it.
"""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = [
    "BLAS_THREAD_VARIABLES",
    "WORKER_START_TIMEOUT",
    "PoolBusy",
    "SolverPool",
    "WorkerTimeout",
    "initialize_worker",
    "worker_info",
]

A = TypeVar("A")
R = TypeVar("R")

BLAS_THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)
WORKER_START_TIMEOUT = 120.0  # [s] for a new process to spawn and import the planner
START_METHOD = "spawn"  # no fork: the server's threads and event loop stay out of the workers

_numpy_before_initializer: bool | None = None  # set in a worker by initialize_worker


def initialize_worker() -> None:
    """Runs first in every worker process: pin BLAS threads, ignore Ctrl-C, import the planner."""
    global _numpy_before_initializer
    _numpy_before_initializer = "numpy" in sys.modules
    for name in BLAS_THREAD_VARIABLES:
        os.environ[name] = "1"
    # The server stops its workers itself; a terminal's Ctrl-C reaches the whole process group.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import planner.plan  # noqa: F401  # numpy, scipy and the solvers, once per process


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


@dataclass(eq=False)  # hashed by identity: the pool keeps a set of them
class _Worker:
    """One solver process, behind an executor of its own."""

    executor: ProcessPoolExecutor
    pid: int | None = None  # known once the process has started

    def stop(self) -> None:
        """Kill the process, whatever it is doing, and drop the executor."""
        pids = {self.pid} if self.pid is not None else set()
        # Before the pid is known (a start that timed out) only the executor knows the process.
        pids |= set(getattr(self.executor, "_processes", None) or {})
        for pid in pids:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        self.executor.shutdown(wait=False, cancel_futures=True)


class SolverPool:
    """``size`` worker processes and a queue of the idle ones (see the module's docstring).

    Build it, and call ``run`` and ``close``, on the event loop that serves the requests.
    """

    def __init__(self, size: int, queue_timeout: float) -> None:
        if size < 1:
            raise ValueError(f"a solver pool needs at least 1 worker, got {size}")
        self.size = size
        self.queue_timeout = queue_timeout  # [s]
        self._context = multiprocessing.get_context(START_METHOD)
        self._idle: asyncio.Queue[_Worker] = asyncio.Queue()
        self._workers: set[_Worker] = set()
        self.replaced = 0  # workers stopped and replaced so far (a timeout or a crash)
        for _ in range(size):
            self._idle.put_nowait(self._new_worker())

    def _new_worker(self) -> _Worker:
        executor = ProcessPoolExecutor(
            max_workers=1, mp_context=self._context, initializer=initialize_worker
        )
        worker = _Worker(executor)
        self._workers.add(worker)
        return worker

    def _replace(self, worker: _Worker) -> _Worker:
        worker.stop()
        self._workers.discard(worker)
        self.replaced += 1
        return self._new_worker()

    async def _acquire(self) -> _Worker:
        try:
            return await asyncio.wait_for(self._idle.get(), self.queue_timeout)
        except TimeoutError:
            raise PoolBusy(
                f"all {self.size} solver processes stayed busy for {self.queue_timeout:g} s"
            ) from None

    async def _start(self, worker: _Worker) -> None:
        if worker.pid is not None:
            return
        started = asyncio.wrap_future(worker.executor.submit(worker_info))
        try:
            info = await asyncio.wait_for(started, WORKER_START_TIMEOUT)
        except TimeoutError:
            raise PoolBusy(
                f"a solver process did not start within {WORKER_START_TIMEOUT:g} s"
            ) from None
        worker.pid = int(info["pid"])

    async def run(self, fn: Callable[[A], R], arg: A, timeout: float) -> R:
        """``fn(arg)`` in a worker process, at most ``timeout`` [s] once the process has started.

        ``fn``, ``arg`` and the result must be picklable; what ``fn`` raises is raised here.
        Raises PoolBusy or WorkerTimeout (see the module's docstring).
        """
        worker = await self._acquire()
        idle = False  # whether the worker's process is free again when this ends
        try:
            await self._start(worker)
            future = worker.executor.submit(fn, arg)
            try:
                return await asyncio.wait_for(asyncio.wrap_future(future), timeout)
            except TimeoutError:
                raise WorkerTimeout(f"the call did not finish within {timeout:g} s") from None
            finally:
                # Free: the call never ran, or it returned or raised in the worker (a planner
                # error, say). Busy or dead: past the bound, cancelled while running, crashed.
                idle = future.cancelled() or (
                    future.done() and not isinstance(future.exception(), BrokenProcessPool)
                )
        finally:
            self._idle.put_nowait(worker if idle else self._replace(worker))

    def close(self) -> None:
        """Stop every worker process, idle or busy."""
        for worker in list(self._workers):
            worker.stop()
        self._workers.clear()
