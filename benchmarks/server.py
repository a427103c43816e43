"""The one harness that runs the real service in a subprocess on a loopback port.

``python -m uvicorn api.main:app`` (as ``make serve`` runs it) on a free port of 127.0.0.1
(nothing listens elsewhere), ready once ``/readyz`` answers 200 (its solver processes warm),
stopped with SIGTERM and, after STOP_TIMEOUT, SIGKILL. Used by the benchmarks that load the
service (benchmarks.perf, benchmarks.load) and by the test suite (tests/conftest.py's
``live_server`` and ``server_process``); a server that exits or never gets ready raises
``ServerFailed`` with the end of its log.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import httpx

__all__ = [
    "LOOPBACK",
    "READY_PATH",
    "REPO_ROOT",
    "SERVE_STOP_TIMEOUT",
    "START_TIMEOUT",
    "STOP_TIMEOUT",
    "Server",
    "ServerFailed",
    "clean_env",
    "free_port",
    "running_server",
    "serve",
    "server_process",
    "stop",
    "uvicorn_command",
    "wait_until_ready",
]

REPO_ROOT = Path(__file__).resolve().parent.parent
LOOPBACK = "127.0.0.1"
READY_PATH = "/readyz"  # answers 200 once the solver processes are warm
ENV_PREFIX = "SPM_"  # the service's settings (api.settings.ENV_PREFIX)
START_TIMEOUT = 120.0  # [s] for the server to be ready (its solver processes warm)
STOP_TIMEOUT = 10.0  # [s] after SIGTERM before the server is killed
SERVE_STOP_TIMEOUT = 30.0  # [s] the same for ``serve``: a benchmark may stop it mid-plan
POLL_INTERVAL = 0.1  # [s] between readiness polls
PROBE_TIMEOUT = 2.0  # [s] of one readiness request
LOG_TAIL = 4000  # [characters] of the server's log in a ServerFailed message


class ServerFailed(RuntimeError):
    """The server exited, or did not get ready in time; the message ends with its log."""


def free_port() -> int:
    """A TCP port of 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((LOOPBACK, 0))
        port: int = sock.getsockname()[1]
        return port


# the planner's own variables (planner.planners.collocation.native), not the service's settings:
# kept, so that a server compiles (or not) as its caller does
PLANNER_VARIABLES = ("SPM_NATIVE", "SPM_CACHE_DIR")
# ... and one setting of the service kept too: whether a server's start builds the collocation
# NLPs, as its caller chose (the test suite: not, tests/conftest.py)
KEPT_SETTINGS = ("SPM_WARM_UP_COLLOCATION",)


def clean_env() -> dict[str, str]:
    """The environment without ``SPM_*`` settings, so that servers run with the defaults (but
    for PLANNER_VARIABLES and KEPT_SETTINGS)."""
    kept = (*PLANNER_VARIABLES, *KEPT_SETTINGS)
    return {k: v for k, v in os.environ.items() if not k.startswith(ENV_PREFIX) or k in kept}


def uvicorn_command(port: int, log_level: str | None = None) -> list[str]:
    """``python -m uvicorn api.main:app`` on 127.0.0.1:``port``, as ``make serve`` runs it."""
    command = [sys.executable, "-m", "uvicorn", "api.main:app", "--host", LOOPBACK]
    command += ["--port", str(port)]
    return command if log_level is None else [*command, "--log-level", log_level]


def _tail(log: Path) -> str:
    try:
        return log.read_text(errors="replace")[-LOG_TAIL:]
    except OSError:
        return ""


def wait_until_ready(
    base_url: str,
    process: subprocess.Popen[bytes],
    log: Path,
    path: str = READY_PATH,
    timeout: float = START_TIMEOUT,
) -> None:
    """Poll ``path`` until it answers 200; raise ServerFailed if the process exits first or
    ``timeout`` [s] passes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise ServerFailed(f"server exited with {process.returncode}:\n{_tail(log)}")
        try:
            if httpx.get(f"{base_url}{path}", timeout=PROBE_TIMEOUT).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(POLL_INTERVAL)
    raise ServerFailed(f"server did not answer {path} within {timeout:g} s:\n{_tail(log)}")


def stop(process: subprocess.Popen[bytes], timeout: float = STOP_TIMEOUT) -> None:
    """SIGTERM, then SIGKILL if it has not exited within ``timeout`` [s]."""
    if process.poll() is not None:
        return
    process.terminate()
    try:
        process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


@dataclass(frozen=True)
class Server:
    """A server subprocess started by ``server_process``."""

    url: str  # http://127.0.0.1:<port>
    process: subprocess.Popen[bytes]
    log: Path  # its stdout and stderr


@contextlib.contextmanager
def server_process(
    command: Sequence[str],
    port: int,
    cwd: Path,
    env: Mapping[str, str],
    log: Path,
    ready_path: str = READY_PATH,
    stop_timeout: float = STOP_TIMEOUT,
) -> Iterator[Server]:
    """Run ``command`` (a server listening on 127.0.0.1:``port``) until the block ends.

    Yields it once ``ready_path`` answers 200; the server's output goes to ``log``.
    """
    with log.open("wb") as out:
        process = subprocess.Popen(
            list(command), cwd=cwd, env=dict(env), stdout=out, stderr=subprocess.STDOUT
        )
    try:
        base_url = f"http://{LOOPBACK}:{port}"
        wait_until_ready(base_url, process, log, ready_path)
        yield Server(base_url, process, log)
    finally:
        stop(process, stop_timeout)


@contextlib.contextmanager
def running_server(
    command: Sequence[str], port: int, cwd: Path, env: Mapping[str, str], log: Path
) -> Iterator[str]:
    """``server_process``, yielding only the base URL."""
    with server_process(command, port, cwd, env, log) as server:
        yield server.url


@contextlib.contextmanager
def serve(
    env: Mapping[str, str] | None = None,
    cwd: Path = REPO_ROOT,
    ready_path: str = READY_PATH,
    log_level: str | None = "warning",
    stop_timeout: float = SERVE_STOP_TIMEOUT,
) -> Iterator[Server]:
    """The real server of the tree at ``cwd`` (default settings unless ``env`` sets them) on a
    free loopback port, its log in a temporary file; for the benchmarks."""
    port = free_port()
    with tempfile.TemporaryDirectory(prefix="spm-server-") as folder:
        log = Path(folder) / "uvicorn.log"
        command = uvicorn_command(port, log_level)
        environment = clean_env() if env is None else env
        with server_process(
            command, port, cwd, environment, log, ready_path, stop_timeout
        ) as server:
            yield server
