"""The suite's Hypothesis profile, and the fixtures of the API tests: an in-process client, and
a real uvicorn on a loopback port.

``live_server`` starts ``python -m uvicorn api.main:app`` as a subprocess on a free port of
127.0.0.1 (nothing listens elsewhere), waits for ``/readyz`` (bounded: its solver processes are
warm) and stops it at the end of the session. ``server_process`` starts one of a test's own
(other settings, or to kill its processes). ``live_server`` runs with the default settings, as
``make serve`` does.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
from hypothesis import HealthCheck, settings

from api.main import create_app
from api.settings import ENV_PREFIX, Settings

with warnings.catch_warnings():
    # Starlette 1.x prefers httpx2 to the declared dev dependency httpx; both work the same.
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

# Hypothesis: under CI (CI is set) every run draws the same examples, so a run's outcome depends
# on the code alone; elsewhere examples vary between runs and failures are kept in the local
# database and replayed first. Both print the blob that reproduces a failure (@reproduce_failure).
settings.register_profile(
    "ci",
    derandomize=True,
    database=None,
    print_blob=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", print_blob=True, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

REPO_ROOT = Path(__file__).resolve().parent.parent
LOOPBACK = "127.0.0.1"
STARTUP_TIMEOUT = 120.0  # [s] for the server to be ready (its solver processes warm)
SHUTDOWN_TIMEOUT = 10.0  # [s] after SIGTERM before the server is killed
POLL_INTERVAL = 0.1  # [s] between /healthz polls


@pytest.fixture
def client() -> Iterator[TestClient]:
    """A TestClient on a fresh app with the default settings but no warm-up (its solver
    processes start on its first plan, so a test without plans spawns none); a server error
    fails the test."""
    with TestClient(create_app(Settings(warm_up=False))) as test_client:
        yield test_client


def free_port() -> int:
    """A TCP port of 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((LOOPBACK, 0))
        port: int = sock.getsockname()[1]
        return port


def clean_env() -> dict[str, str]:
    """The environment without ``SPM_*`` settings, so that servers run with the defaults."""
    return {k: v for k, v in os.environ.items() if not k.startswith(ENV_PREFIX)}


def wait_for_health(
    base_url: str, process: subprocess.Popen[bytes], log: Path, path: str = "/readyz"
) -> None:
    """Poll ``path`` (readiness: the solver processes are warm) until it answers 200; fail with
    the server's log if it never does."""
    deadline = time.monotonic() + STARTUP_TIMEOUT
    while time.monotonic() < deadline:
        if process.poll() is not None:
            pytest.fail(f"server exited with {process.returncode}:\n{log.read_text()}")
        try:
            if httpx.get(f"{base_url}{path}", timeout=2.0).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(POLL_INTERVAL)
    pytest.fail(f"server did not answer {path} within {STARTUP_TIMEOUT} s:\n{log.read_text()}")


def stop(process: subprocess.Popen[bytes]) -> None:
    """SIGTERM, then SIGKILL if it has not exited within SHUTDOWN_TIMEOUT."""
    process.terminate()
    try:
        process.wait(timeout=SHUTDOWN_TIMEOUT)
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
    command: Sequence[str], port: int, cwd: Path, env: Mapping[str, str], log: Path
) -> Iterator[Server]:
    """Run ``command`` (a server listening on 127.0.0.1:``port``) until the block ends.

    Yields it once ``/readyz`` answers 200; the server's output goes to ``log``.
    """
    with log.open("wb") as out:
        process = subprocess.Popen(
            list(command), cwd=cwd, env=dict(env), stdout=out, stderr=subprocess.STDOUT
        )
    try:
        base_url = f"http://{LOOPBACK}:{port}"
        wait_for_health(base_url, process, log)
        yield Server(base_url, process, log)
    finally:
        stop(process)


@contextlib.contextmanager
def running_server(
    command: Sequence[str], port: int, cwd: Path, env: Mapping[str, str], log: Path
) -> Iterator[str]:
    """``server_process``, yielding only the base URL."""
    with server_process(command, port, cwd, env, log) as server:
        yield server.url


def uvicorn_command(port: int) -> list[str]:
    """``python -m uvicorn api.main:app`` on 127.0.0.1:``port``, as ``make serve`` runs it."""
    command = [sys.executable, "-m", "uvicorn", "api.main:app", "--host", LOOPBACK]
    return [*command, "--port", str(port)]


ServerRunner = Callable[
    [Sequence[str], int, Path, Mapping[str, str], Path], contextlib.AbstractContextManager[str]
]


@pytest.fixture
def server_runner() -> ServerRunner:
    """``running_server``, for tests that start a server of their own."""
    return running_server


@pytest.fixture(scope="session")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """Base URL (``http://127.0.0.1:<port>``) of a real uvicorn serving ``api.main:app``."""
    port = free_port()
    log = tmp_path_factory.mktemp("live_server") / "uvicorn.log"
    with running_server(uvicorn_command(port), port, REPO_ROOT, clean_env(), log) as url:
        yield url
