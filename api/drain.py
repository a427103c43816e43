"""Graceful stop: on SIGTERM, refuse new plans, let the plans in flight finish, then stop.

``Drain.install`` (called by the app's lifespan, on the server's main thread) puts a SIGTERM
handler in front of uvicorn's own. On the first SIGTERM the service starts draining: ``/readyz``
answers 503 (a load balancer takes it out), a new plan gets 503 ``draining`` with Retry-After,
every other route still answers, and the plans in flight run on. Once none is left, or when the
grace period (``Settings.grace_period``) is over, the open ``/v1/stream`` sessions are asked to
close (``closing``: each answers its frame in progress, then closes with 1001, going away; at
most SESSION_CLOSE_TIMEOUT), and uvicorn's handler is called: uvicorn stops
listening, finishes its connections and runs the lifespan's shutdown, which stops the solver
processes. If the grace period ran out, ``on_grace_over`` (the pool's ``close``) is called first,
so that the plans still running end at once (503) instead of holding uvicorn's shutdown. A
second SIGTERM stops at once. Under a TestClient (not the main thread) nothing is installed and
``begin`` and ``close_sessions`` can be called directly.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import signal
import threading
import time
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any

from api.metrics import PLANS_IN_FLIGHT

__all__ = ["Drain", "Draining"]

log = logging.getLogger(__name__)
SESSION_CLOSE_TIMEOUT = 2.0  # [s] for the open sessions to close once the plans are done


class Draining(Exception):
    """The service is stopping and takes no new plans."""


class Drain:
    """The plans in flight and the draining state of one app."""

    def __init__(self, grace: float, on_grace_over: Callable[[], None] | None = None) -> None:
        self.grace = grace  # [s] longest wait for the plans in flight after SIGTERM
        self.on_grace_over = on_grace_over
        self.draining = False
        self.in_flight = 0
        self._idle = asyncio.Event()
        self._idle.set()
        self.sessions = 0  # open /v1/stream sessions (api.routes.stream)
        self.closing = asyncio.Event()  # set when the open sessions are to close
        self._no_sessions = asyncio.Event()
        self._no_sessions.set()
        self._previous: Any = None  # the SIGTERM handler before ours (uvicorn's)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stopping: asyncio.Task[None] | None = None

    @contextlib.contextmanager
    def plan(self) -> Iterator[None]:
        """Count one plan in flight for the block; raise Draining if the service is stopping."""
        self.check()
        self.in_flight += 1
        self._idle.clear()
        PLANS_IN_FLIGHT.inc()
        try:
            yield
        finally:
            self.in_flight -= 1
            PLANS_IN_FLIGHT.dec()
            if self.in_flight == 0:
                self._idle.set()

    def check(self) -> None:
        """Raise Draining if the service is stopping."""
        if self.draining:
            raise Draining("the service is stopping and takes no new plans")

    @contextlib.contextmanager
    def session(self) -> Iterator[None]:
        """Count one open ``/v1/stream`` session for the block (it watches ``closing``)."""
        self.sessions += 1
        self._no_sessions.clear()
        try:
            yield
        finally:
            self.sessions -= 1
            if self.sessions == 0:
                self._no_sessions.set()

    async def close_sessions(self, timeout: float = SESSION_CLOSE_TIMEOUT) -> bool:
        """Ask the open sessions to close and wait for them, at most ``timeout`` [s]; whether
        all closed."""
        self.closing.set()
        try:
            await asyncio.wait_for(self._no_sessions.wait(), timeout)
        except TimeoutError:
            log.warning("%d stream sessions still open after %g s", self.sessions, timeout)
            return False
        return True

    def begin(self) -> None:
        """Start draining: no new plans from now on."""
        if not self.draining:
            self.draining = True
            log.info("draining: %d plans in flight, grace period %g s", self.in_flight, self.grace)

    async def wait(self) -> bool:
        """Wait for the plans in flight, at most ``grace`` [s]; whether all finished."""
        started = time.monotonic()
        try:
            await asyncio.wait_for(self._idle.wait(), self.grace)
        except TimeoutError:
            log.warning("grace period over with %d plans in flight", self.in_flight)
            return False
        log.info("drained in %.3f s", time.monotonic() - started)
        return True

    def install(self) -> None:
        """Put the SIGTERM handler in front of the current one (on the main thread only)."""
        if threading.current_thread() is not threading.main_thread():
            return
        self._loop = asyncio.get_running_loop()
        self._previous = signal.getsignal(signal.SIGTERM)
        signal.signal(signal.SIGTERM, self._on_signal)

    def uninstall(self) -> None:
        """Give SIGTERM back to the handler that was there before ``install``."""
        if self._loop is not None and signal.getsignal(signal.SIGTERM) == self._on_signal:
            signal.signal(signal.SIGTERM, self._previous)
        self._loop = None

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        if self.draining or self._loop is None:  # a second SIGTERM: stop now
            self._pass_on(signum, frame)
            return
        self._loop.call_soon_threadsafe(self._start_stopping, signum, frame)

    def _start_stopping(self, signum: int, frame: FrameType | None) -> None:
        self.begin()

        async def stop() -> None:
            if not await self.wait() and self.on_grace_over is not None:
                self.on_grace_over()
            await self.close_sessions()
            self._pass_on(signum, frame)

        self._stopping = asyncio.ensure_future(stop())

    def _pass_on(self, signum: int, frame: FrameType | None) -> None:
        previous = self._previous
        if callable(previous):
            previous(signum, frame)
        else:  # no handler of uvicorn's: the default action
            self.uninstall()
            signal.raise_signal(signum)
