"""The suite's Hypothesis profile, and the fixtures of the API tests: an in-process client, and
a real uvicorn on a loopback port.

``live_server`` starts ``python -m uvicorn api.main:app`` as a subprocess on a free port of
127.0.0.1 (nothing listens elsewhere), waits for ``/readyz`` (bounded: its solver processes are
warm) and stops it at the end of the session; the harness is benchmarks.server's, the one the
benchmarks use. ``server_process`` starts one of a test's own (other settings, or to kill its
processes). ``live_server`` runs with the default settings, as ``make serve`` does.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import tempfile
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from api.main import create_app
from api.settings import Settings
from benchmarks.server import (  # the one server harness, shared with the benchmarks
    LOOPBACK,
    Server,
    clean_env,
    free_port,
    running_server,
    server_process,
    uvicorn_command,
)

# No test waits for a C compiler: the collocation's point functions run in CasADi's virtual
# machine, the same numbers bit for bit (tests/planner/planners/collocation/test_native.py
# compiles, with a cache of its own). Servers started by the tests inherit it (clean_env).
os.environ.setdefault("SPM_NATIVE", "0")
# Nor does a server the tests start build the common collocation NLPs at its start (7.5 s of a
# core in the virtual machine, at each of the suite's dozens of server starts): each is built at
# its first plan. tests/api/test_worker.py checks the warm-up both ways.
os.environ.setdefault("SPM_WARM_UP_COLLOCATION", "0")
# What the project keeps per machine (planner.cache_dir: the command line's dataclass code, the
# compiled functions) goes to a folder of this run's own, not the user's.
os.environ["SPM_CACHE_DIR"] = tempfile.mkdtemp(prefix="spm-planner-tests-")
atexit.register(shutil.rmtree, os.environ["SPM_CACHE_DIR"], ignore_errors=True)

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

# what the tests import from here: the harness's names, and the fixtures' helpers
__all__ = [
    "LOOPBACK",
    "REPO_ROOT",
    "Server",
    "ServerRunner",
    "TestClient",
    "clean_env",
    "free_port",
    "server_process",
    "uvicorn_command",
]

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def client() -> Iterator[TestClient]:
    """A TestClient on a fresh app with the default settings but no warm-up (its solver
    processes start on its first plan, so a test without plans spawns none); a server error
    fails the test."""
    with TestClient(create_app(Settings(warm_up=False))) as test_client:
        yield test_client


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


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The files marked slow first, the longest first (``slow(seconds=N)``: about N seconds of
    the file's tests on the 2-core machine; a stable sort, so each file's tests stay together
    and in order), so that under pytest-xdist's ``--dist loadfile`` (``make test``), which hands
    whole files to its processes in this order, the longest files start early and the many
    short ones fill in after them, instead of a long file running alone at the end while the
    other process idles (the Dockerfile's replay, collected last, did: 40 s alone)."""
    items.sort(key=lambda item: -_expected_seconds(item))


def _expected_seconds(item: pytest.Item) -> float:
    """The ``seconds`` of an item's slow marker (1 without it); 0 for an item not marked."""
    marker = item.get_closest_marker("slow")
    return 0.0 if marker is None else float(marker.kwargs.get("seconds", 1.0))
