"""The solver processes (api.plan.pool): BLAS pinned, errors passed on, stuck workers replaced,
dead workers replaced and their call run once more; a cheap call never waits behind expensive
ones (the lanes, api.plan.lanes); a worker grown past its memory bound replaced after its call.

The calls sent to the workers are standard-library functions (picklable, importable anywhere):
``time.sleep`` stands for a solve that overruns its bound, ``os._exit`` for a crash,
``re.compile`` of a long pattern (kept in re's cache) for a plan that grows its process; the tests
also kill worker processes with SIGKILL, idle and in the middle of a call.
"""

from __future__ import annotations

import asyncio
import math
import os
import re
import signal
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import pytest

from api.drain import Drain, Draining
from api.plan.blas import BLAS_THREAD_VARIABLES
from api.plan.lanes import CHEAP, CHEAP_CALL, GENERAL, GENERAL_CALL, Lanes
from api.plan.pool import (
    MEMORY_FLOOR,
    RESTART_CAUSES,
    PoolBusy,
    SolverPool,
    WorkerFailed,
    WorkerTimeout,
    worker_info,
)

pytestmark = pytest.mark.slow(seconds=30)  # the longest files first (tests/conftest.py)

T = TypeVar("T")
BOUND = 0.5  # [s] the bound of a call that overruns
SLOW = 30.0  # [s] a call that would overrun any bound here
PROMPT = 5.0  # [s] a stopped call answers within this after its bound


def with_pool(
    size: int,
    test: Callable[[SolverPool], Awaitable[T]],
    queue: float = 30.0,
    reserved: int = 0,
    max_rss: int | None = None,
    memory_floor: int = MEMORY_FLOOR,
) -> T:
    """Run ``test`` on a fresh pool on a fresh event loop; close the pool after."""

    async def run() -> T:
        pool = SolverPool(
            size, queue, reserved=reserved, max_rss=max_rss, memory_floor=memory_floor
        )
        try:
            return await test(pool)
        finally:
            pool.close()

    return asyncio.run(run())


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_workers_pin_blas_threads_before_numpy() -> None:
    async def test(pool: SolverPool) -> list[dict[str, object]]:
        return list(await asyncio.gather(*(pool.run(worker_info, None, 60.0) for _ in range(2))))

    infos = with_pool(2, lambda pool: test(pool))
    for info in infos:
        assert info["numpy_before_initializer"] is False
        assert info["environment"] == dict.fromkeys(BLAS_THREAD_VARIABLES, "1")
        assert info["pid"] != os.getpid()


def test_an_error_in_the_worker_is_raised_and_the_worker_kept() -> None:
    async def test(pool: SolverPool) -> None:
        before = (await pool.run(worker_info, None, 60.0))["pid"]
        with pytest.raises(ValueError, match="math domain error"):
            await pool.run(math.sqrt, -1.0, 60.0)
        assert (await pool.run(worker_info, None, 60.0))["pid"] == before
        assert pool.replaced == 0

    with_pool(1, test)


def test_messages_larger_than_the_sockets_buffers_pass_whole_both_ways() -> None:
    """A call's argument and its value of megabytes (a cached plan rendered again, a large
    plan's arrays) cross the socket intact, as do the 4-byte length headers around them."""

    async def test(pool: SolverPool) -> None:
        size = 3 * 2**20 + 7  # [B] far past a socket's buffer, not a multiple of a page
        assert await pool.run(len, b"x" * size, 60.0) == size
        assert await pool.run(bytes, size, 60.0) == bytes(size)
        assert await pool.run(math.sqrt, 4.0, 60.0) == 2.0  # the stream stays in step
        assert pool.replaced == 0

    with_pool(1, test)


def test_a_call_past_its_bound_is_stopped_and_its_worker_replaced() -> None:
    async def test(pool: SolverPool) -> None:
        old = int((await pool.run(worker_info, None, 60.0))["pid"])
        started = time.monotonic()
        with pytest.raises(WorkerTimeout):
            await pool.run(time.sleep, SLOW, BOUND)
        assert time.monotonic() - started < BOUND + PROMPT
        assert pool.replaced == 1
        new = int((await pool.run(worker_info, None, 60.0))["pid"])
        assert new != old
        deadline = time.monotonic() + PROMPT
        while alive(old) and time.monotonic() < deadline:
            await asyncio.sleep(0.05)
        assert not alive(old), "the stopped worker process is still running"

    with_pool(1, test)


def test_a_stuck_worker_does_not_stop_the_others(tmp_path: Path) -> None:
    started = tmp_path / "started"

    async def test(pool: SolverPool) -> None:
        # the call marks when it runs in its process: cancelled before that it would be
        # withdrawn, not replaced (what a fixed sleep here raced against on a loaded machine)
        call = f"touch {started} && exec sleep {SLOW:g}"
        stuck = asyncio.ensure_future(pool.run(os.system, call, 2 * BOUND + 60.0))
        for _ in range(6000):  # at most 60 s
            if started.exists():
                break
            await asyncio.sleep(0.01)
        assert started.exists(), "the stuck call never started"
        assert await pool.run(math.sqrt, 4.0, 60.0) == 2.0  # the other worker
        stuck.cancel()
        with pytest.raises(asyncio.CancelledError):
            await stuck
        assert pool.replaced == 1  # cancelled while running: replaced, not reused busy
        assert await pool.run(math.sqrt, 9.0, 60.0) == 3.0

    with_pool(2, test)


def test_busy_pool() -> None:
    async def test(pool: SolverPool) -> None:
        stuck = asyncio.ensure_future(pool.run(time.sleep, 3.0, 60.0))
        await asyncio.sleep(0.1)
        with pytest.raises(PoolBusy, match="busy"):
            await pool.run(math.sqrt, 4.0, 60.0)
        await stuck
        assert await pool.run(math.sqrt, 4.0, 60.0) == 2.0

    with_pool(1, test, queue=0.2)


def test_a_call_that_kills_every_worker_fails_after_one_retry() -> None:
    async def test(pool: SolverPool) -> None:
        with pytest.raises(WorkerFailed, match="2 times"):
            await pool.run(os._exit, 3, 60.0)
        assert pool.restarts == {"crash": 2}
        assert await pool.run(math.sqrt, 16.0, 60.0) == 4.0

    with_pool(1, test)


def test_a_worker_killed_while_idle_is_replaced_before_the_next_call() -> None:
    restarts: list[str] = []

    async def test(pool: SolverPool) -> None:
        pool.on_restart = restarts.append
        await pool.start()
        assert pool.started
        (old,) = pool.pids
        os.kill(old, signal.SIGKILL)
        deadline = time.monotonic() + PROMPT
        while alive(old) and time.monotonic() < deadline:
            await asyncio.sleep(0.01)
        info = await pool.run(worker_info, None, 60.0)
        assert info["pid"] not in (old, os.getpid())
        assert pool.restarts == {"crash": 1}

    with_pool(1, test)
    assert restarts == ["crash"]


def test_a_worker_killed_mid_call_is_replaced_and_the_call_run_again() -> None:
    async def test(pool: SolverPool) -> float:
        await pool.start()
        (old,) = pool.pids
        started = time.monotonic()
        call = asyncio.ensure_future(pool.run(time.sleep, 1.0, 60.0))
        await asyncio.sleep(0.3)  # the call is running in ``old``
        os.kill(old, signal.SIGKILL)
        assert await call is None  # time.sleep's result, from the second run
        assert pool.restarts == {"crash": 1}
        assert pool.pids and pool.pids[0] != old
        return time.monotonic() - started

    elapsed = with_pool(1, test)
    assert elapsed >= 1.3  # 0.3 s of the first run, then the whole second one


def test_queue_waits_are_reported() -> None:
    waits: list[float] = []

    async def test(pool: SolverPool) -> None:
        pool.on_queue = waits.append
        stuck = asyncio.ensure_future(pool.run(time.sleep, 0.5, 60.0))
        await asyncio.sleep(0.05)
        await pool.run(math.sqrt, 1.0, 60.0)
        await stuck

    with_pool(1, test)
    assert len(waits) == 2 and min(waits) < 0.1 and 0.3 < max(waits) < 5.0


def test_close_stops_every_process() -> None:
    async def test(pool: SolverPool) -> list[int]:
        infos = await asyncio.gather(*(pool.run(worker_info, None, 60.0) for _ in range(2)))
        return [int(info["pid"]) for info in infos]

    pids = with_pool(2, test)
    deadline = time.monotonic() + PROMPT
    while any(alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(pid) for pid in pids)


def test_a_pool_needs_a_worker() -> None:
    with pytest.raises(ValueError, match="at least 1"):
        SolverPool(0, 1.0)


def test_a_close_just_as_a_worker_is_ready_fails_the_call_as_stopped(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The pool closed between its worker's start and the hand-over of the call (a race the
    suite once met): the call raises WorkerFailed, never the executor's RuntimeError."""

    async def test(pool: SolverPool) -> None:
        ready = pool._ready_worker

        async def closing(worker: Any) -> Any:
            started = await ready(worker)
            pool.close()
            return started

        monkeypatch.setattr(pool, "_ready_worker", closing)
        with pytest.raises(WorkerFailed, match="stopped"):
            await pool.run(math.sqrt, 4.0, 60.0)

    with_pool(1, test)


@pytest.mark.parametrize("warm", [True, False], ids=["running", "starting"])
def test_close_ends_the_calls_still_running_at_once(warm: bool) -> None:
    async def test(pool: SolverPool) -> float:
        if warm:
            await pool.start()
        running = asyncio.ensure_future(pool.run(time.sleep, SLOW, SLOW + 60.0))
        await asyncio.sleep(0.5)
        closed = time.monotonic()
        pool.close()
        with pytest.raises(WorkerFailed, match="stopped"):
            await running
        with pytest.raises(WorkerFailed):
            await pool.run(math.sqrt, 4.0, 60.0)
        return time.monotonic() - closed

    assert with_pool(1, test) < PROMPT


def test_the_drain_stops_the_pool_when_its_grace_period_is_over() -> None:
    """SIGTERM's path without a signal: begin draining, wait out the grace, close, pass on."""
    passed_on: list[int] = []
    closed: list[bool] = []

    async def test() -> None:
        drain = Drain(0.3, on_grace_over=lambda: closed.append(True))
        drain._previous = lambda signum, frame: passed_on.append(signum)
        with drain.plan():  # a plan that outlives the grace period
            drain._start_stopping(15, None)
            assert drain.draining
            with pytest.raises(Draining), drain.plan():
                pass
            await asyncio.sleep(0.6)
        assert (closed, passed_on) == ([True], [15])

    asyncio.run(test())


def test_the_drain_passes_on_as_soon_as_the_plans_in_flight_end() -> None:
    passed_on: list[int] = []

    async def test() -> float:
        drain = Drain(30.0, on_grace_over=lambda: pytest.fail("the grace period is not over"))
        drain._previous = lambda signum, frame: passed_on.append(signum)
        started = time.monotonic()
        with drain.plan():
            drain._start_stopping(15, None)
            await asyncio.sleep(0.1)
        while not passed_on and time.monotonic() - started < PROMPT:
            await asyncio.sleep(0.01)
        return time.monotonic() - started

    assert asyncio.run(test()) < 1.0
    assert passed_on == [15]


@dataclass(eq=False)
class FakeWorker:
    lane: str


def test_lanes_serve_the_oldest_call_that_may_take_the_worker() -> None:
    async def test() -> None:
        lanes: Lanes[FakeWorker] = Lanes()
        general = asyncio.ensure_future(lanes.get(GENERAL_CALL, 5.0))
        cheap = asyncio.ensure_future(lanes.get(CHEAP_CALL, 5.0))
        await asyncio.sleep(0)
        assert lanes.waiting == 2
        kept = FakeWorker(CHEAP)
        lanes.put(kept)  # not for the older, general call: for the cheap one
        assert await cheap is kept and not general.done()
        other = FakeWorker(GENERAL)
        lanes.put(other)
        assert await general is other
        lanes.put(kept)
        lanes.put(other)
        # an idle worker of the preferred lane first; a general call never takes a cheap one
        assert await lanes.get(CHEAP_CALL, 1.0) is kept
        lanes.put(kept)
        assert await lanes.get(GENERAL_CALL, 1.0) is other
        with pytest.raises(TimeoutError):
            await lanes.get(GENERAL_CALL, 0.05)
        assert lanes.waiting == 0 and lanes.idle(CHEAP) == 1

    asyncio.run(test())


def test_a_cheap_call_does_not_wait_behind_expensive_ones() -> None:
    async def test(pool: SolverPool) -> None:
        await pool.start()
        first = asyncio.ensure_future(pool.run(time.sleep, 3.0, 60.0))
        await asyncio.sleep(0.2)
        second = asyncio.ensure_future(pool.run(time.sleep, 0.1, 60.0))  # queued behind it
        started = time.monotonic()
        assert await pool.run(math.sqrt, 4.0, 60.0, cheap=True) == 2.0
        assert time.monotonic() - started < 2.0  # on the cheap worker, while both wait
        assert not first.done() and not second.done()
        await asyncio.gather(first, second)

    with_pool(2, test, reserved=1)


def test_an_expensive_call_never_takes_the_cheap_worker() -> None:
    async def test(pool: SolverPool) -> None:
        await pool.start()
        busy = asyncio.ensure_future(pool.run(time.sleep, 1.5, 60.0))
        await asyncio.sleep(0.2)
        with pytest.raises(PoolBusy, match="all 1 solver processes this plan may use"):
            await pool.run(math.sqrt, 4.0, 60.0)  # the cheap worker idles meanwhile
        await busy

    with_pool(2, test, queue=0.3, reserved=1)


def test_reserved_workers_leave_one_for_expensive_calls() -> None:
    with pytest.raises(ValueError, match="reserved"):
        SolverPool(2, 1.0, reserved=2)


@pytest.mark.parametrize(
    ("bound", "floor", "replaced"),
    [(1, 0, True), (None, 0, False), (1, MEMORY_FLOOR, False)],
    ids=["over", "unbounded", "no larger than a fresh one"],
)
def test_a_worker_over_its_memory_bound_is_replaced_after_its_call(
    bound: int | None, floor: int, replaced: bool
) -> None:
    causes: list[str] = []
    pattern = "spm" * 300_000  # re keeps what it compiles: the worker stays some MB larger

    async def test(pool: SolverPool) -> None:
        pool.on_restart = causes.append
        await pool.start()
        (old,) = pool.pids
        compiled = await pool.run(re.compile, pattern, 60.0)
        assert compiled.pattern == pattern  # the answer is whole, the replacement after it
        new = (await pool.run(worker_info, None, 60.0))["pid"]
        assert (new != old) is replaced

    with_pool(1, test, max_rss=bound, memory_floor=floor)
    # 1 B is below any process: replaced unless grown by less than the floor since its start
    assert causes == (["memory"] if replaced else [])
    assert "memory" in RESTART_CAUSES
