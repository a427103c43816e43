"""One solver process and the socket to it: a call handed over and answered on the event loop.

``SolverProcess(context, initializer)`` spawns (on its first call) a process that runs
``initializer`` and then serves calls one at a time: ``await call(fn, *args)`` writes
``pickle((fn, args))`` to a Unix socket pair and reads back ``pickle((ok, value))``; the value
is returned, or raised when ``fn`` raised. Messages use ``multiprocessing.Connection``'s framing
(a 4-byte big-endian length, -1 and an 8-byte one past 2 GiB), which the process reads with
``Connection.recv_bytes``.

Why not a ``ProcessPoolExecutor`` of one process: its calls pass through two threads of the
server (the call queue's feeder and the result manager) and the loop's wake-up from them, five
hand-overs a call where this makes two; measured on 2 cores with a call every 20 ms (as a
controller's re-plans arrive), a round trip took 1.55 ms at the median and 4.0 ms at the 90th
percentile against 0.21 and 0.25 ms for the bare socket, on a plan of 10 to 15 ms.

A process that dies (killed, or a crash of a native solver) closes its end: the call being
answered, and any later one, raises ``ProcessDied``. ``stop`` kills it with SIGKILL. A call that
is cancelled (its bound passed, its request abandoned) leaves the socket mid-message: its owner
must stop the process (api.plan.pool does). The process is a daemon, so that the server's exit
stops it; one whose server died without stopping it reads the end of the socket and exits.

Like api.plan.pool, this module imports only the standard library at its top: a spawned process
imports it to find ``_serve`` before the initializer has pinned BLAS threads.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import pickle
import signal
import socket
import struct
import threading
from collections.abc import Callable
from multiprocessing.connection import Connection
from multiprocessing.context import SpawnContext
from multiprocessing.process import BaseProcess
from typing import Any

__all__ = ["ProcessDied", "SolverProcess"]

SHORT_MESSAGE = 0x7FFFFFFF  # [B] the largest message with a 4-byte length (Connection's framing)


class ProcessDied(Exception):
    """The solver process ended (killed, crashed, or stopped) before it answered."""


def _serve(connection: Connection, initializer: Callable[[], object] | None) -> None:
    """The process's loop: run ``initializer``, then answer each call until the socket ends."""
    if initializer is not None:
        initializer()
    while True:
        try:
            message = connection.recv_bytes()
        except (EOFError, OSError):  # the server went away
            return
        try:
            fn, args = pickle.loads(message)
            answer = pickle.dumps((True, fn(*args)), pickle.HIGHEST_PROTOCOL)
        except BaseException as exc:  # every failure is the caller's to raise
            answer = _pickled_error(exc)
        connection.send_bytes(answer)


def _pickled_error(exc: BaseException) -> bytes:
    """``exc`` as an answer; one that does not pickle as a RuntimeError that names it."""
    try:
        return pickle.dumps((False, exc), pickle.HIGHEST_PROTOCOL)
    except Exception:
        text = f"{type(exc).__name__}: {exc} (its exception does not pickle)"
        return pickle.dumps((False, RuntimeError(text)), pickle.HIGHEST_PROTOCOL)


def _framed(payload: bytes) -> bytes:
    """``payload`` with the length header ``Connection.recv_bytes`` reads."""
    if len(payload) > SHORT_MESSAGE:
        return struct.pack("!i", -1) + struct.pack("!Q", len(payload)) + payload
    return struct.pack("!i", len(payload)) + payload


class SolverProcess:
    """A spawned process that answers ``call`` (see the module's docstring)."""

    def __init__(
        self, context: SpawnContext, initializer: Callable[[], object] | None = None
    ) -> None:
        self._context = context
        self._initializer = initializer
        self.process: BaseProcess | None = None  # spawned by the first call
        self._streams: tuple[asyncio.StreamReader, asyncio.StreamWriter] | None = None
        self._socket: socket.socket | None = None
        self._stopped = False

    @property
    def pid(self) -> int | None:
        return None if self.process is None else self.process.pid

    def alive(self) -> bool:
        """Whether the process is running (True before it has been spawned)."""
        if self._stopped:
            return False
        return self.process is None or self.process.is_alive()

    async def call(self, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)`` in the process: its value, or what it raised. ProcessDied if the
        process ends first. One call at a time."""
        reader, writer = await self._open()
        try:
            writer.write(_framed(pickle.dumps((fn, args), pickle.HIGHEST_PROTOCOL)))
            await writer.drain()
            (size,) = struct.unpack("!i", await reader.readexactly(4))
            if size == -1:
                (size,) = struct.unpack("!Q", await reader.readexactly(8))
            answer = await reader.readexactly(size)
        except (asyncio.IncompleteReadError, ConnectionError) as exc:
            raise ProcessDied("the solver process ended before it answered") from exc
        ok, value = pickle.loads(answer)
        if ok:
            return value
        raise value

    async def _open(self) -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
        if self._stopped:
            raise ProcessDied("the solver process was stopped")
        if self._streams is None:
            ours, theirs = self._context.Pipe(duplex=True)  # a Unix socket pair
            self.process = self._context.Process(
                target=_serve, args=(theirs, self._initializer), daemon=True
            )
            self.process.start()
            theirs.close()
            self._socket = socket.socket(fileno=os.dup(ours.fileno()))
            ours.close()
            self._streams = await asyncio.open_unix_connection(sock=self._socket)
        return self._streams

    def stop(self) -> None:
        """Kill the process, whatever it is doing, and close the socket: a call being
        answered raises ProcessDied."""
        self._stopped = True
        if self.process is not None and self.process.pid is not None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.process.pid, signal.SIGKILL)
        if self._streams is not None:
            with contextlib.suppress(RuntimeError):  # its loop has ended (a batch's run)
                self._streams[1].close()
        if self._socket is not None:
            self._socket.close()
        if self.process is not None and self.process.pid is not None:
            # reaped in the background (SIGKILL ends it within milliseconds), not on the loop
            threading.Thread(target=self.process.join, name="reap", daemon=True).start()
