"""The idle solver processes of the pool in two lanes, and the calls waiting for one.

A worker belongs to one lane: CHEAP (kept for plans predicted cheap, api.plan.cost) or GENERAL.
A call names the lanes it may use, in the order it prefers them: a cheap plan takes
``(CHEAP, GENERAL)`` (its own lane first, so that the general workers stay free for what only
they may run), any other ``(GENERAL,)``. ``Lanes.get`` gives an idle worker of the first lane
that has one, or waits; ``Lanes.put`` hands a worker that comes back to the longest-waiting call
that may use its lane, else keeps it idle. So calls are served first come, first served within
what each may use, and a cheap plan never waits behind expensive ones while a cheap worker is
free. A cheap worker is never given to an expensive plan: that is what keeps it free.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import TYPE_CHECKING, Generic, Protocol, TypeVar

if TYPE_CHECKING:
    import asyncio

__all__ = ["CHEAP", "CHEAP_CALL", "GENERAL", "GENERAL_CALL", "LANES", "Laned", "Lanes"]

CHEAP = "cheap"
GENERAL = "general"
LANES = (CHEAP, GENERAL)
CHEAP_CALL = (CHEAP, GENERAL)  # the lanes a cheap call may use, preferred first
GENERAL_CALL = (GENERAL,)


class Laned(Protocol):
    lane: str  # CHEAP or GENERAL


W = TypeVar("W", bound=Laned)


class Lanes(Generic[W]):
    """Idle workers by lane, and the calls waiting for one, oldest first."""

    def __init__(self) -> None:
        self._idle: dict[str, deque[W]] = {lane: deque() for lane in LANES}
        self._waiting: deque[tuple[Sequence[str], asyncio.Future[W]]] = deque()

    def idle(self, lane: str) -> int:
        """[-] idle workers of ``lane``."""
        return len(self._idle[lane])

    @property
    def waiting(self) -> int:
        """[-] calls waiting for a worker."""
        return sum(not future.done() for _, future in self._waiting)

    def put(self, worker: W) -> None:
        """``worker`` is free: to the oldest waiting call that may use its lane, else idle."""
        while self._waiting and self._waiting[0][1].done():
            self._waiting.popleft()  # gone: timed out or cancelled
        for entry in self._waiting:
            lanes, future = entry
            if worker.lane in lanes and not future.done():
                self._waiting.remove(entry)
                future.set_result(worker)
                return
        self._idle[worker.lane].append(worker)

    async def get(self, lanes: Sequence[str], timeout: float) -> W:
        """An idle worker of the first of ``lanes`` that has one, or the first to come back
        within ``timeout`` [s]; TimeoutError after that."""
        import asyncio  # here: the lane names come with api.plan.worker into a CLI plan's process

        for lane in lanes:
            if self._idle[lane]:
                return self._idle[lane].popleft()
        future: asyncio.Future[W] = asyncio.get_running_loop().create_future()
        entry = (lanes, future)
        self._waiting.append(entry)
        try:
            async with asyncio.timeout(timeout):
                return await asyncio.shield(future)
        except BaseException:
            if entry in self._waiting:
                self._waiting.remove(entry)
            if future.done() and not future.cancelled():
                self.put(future.result())  # handed over as the wait ended: pass it on
            else:
                future.cancel()
            raise
