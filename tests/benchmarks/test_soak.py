"""benchmarks.soak, quick: some 12 s of the mixed plans (their small form, ``--quick``) against
a server of its own whose solver processes are bounded as low as can be (SPM_WORKER_MAX_RSS_MB=1:
a process is replaced once it has grown by api.plan.pool.MEMORY_FLOOR since its start; no
warm-up, so that a process starts small and its first plans grow it), so that the bound is met
within the run: every answer 200, 422 or 503 with Retry-After, processes replaced for memory and
counted so (``spm_worker_restarts_total{cause="memory"}``), and once the load is over every
solver process within its bound (what its start-up log line says it began with, and the
floor)."""

from __future__ import annotations

import re
from collections.abc import Iterator

import numpy as np
import pytest

from api.plan.pool import MEMORY_FLOOR
from benchmarks import soak
from tests.conftest import REPO_ROOT, Server, clean_env, free_port, server_process
from tests.conftest import uvicorn_command as command

pytestmark = [pytest.mark.server, pytest.mark.slow(seconds=20)]

BOUND_MB = 1  # [MB] below any process: the bound is each process's start and MEMORY_FLOOR
READY = re.compile(r"solver process \d+ ready in \S+ s, resident in (\d+) MB")
SECONDS = 12.0  # [s] of plans (those in flight at the end finish after it)


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    port = free_port()
    log = tmp_path_factory.mktemp("soak") / "uvicorn.log"
    env = {**clean_env(), "SPM_WORKER_MAX_RSS_MB": str(BOUND_MB), "SPM_WARM_UP": "0"}
    with server_process(command(port), port, REPO_ROOT, env, log) as running:
        yield running


def test_the_mix_covers_every_method_and_kind_of_limit() -> None:
    rng = np.random.default_rng(0)
    drawn = [soak.mixed_plan(rng) for _ in range(400)]
    bodies = [body for body, _ in drawn]
    assert {b["method"] for b in bodies} == set(soak.WAYPOINTS)
    assert {(b["method"], b["objective"]) for b in bodies} == {
        (m, o) for m, objectives in soak.OBJECTIVES.items() for o in objectives
    }
    assert any("acceleration" in b["limits"] for b in bodies)
    assert any("jerk" in b["limits"] for b in bodies)
    assert {accept for _, accept in drawn} == set(soak.FORMATS.values())
    counts = [len(b["waypoints"]) for b in bodies]
    assert min(counts) == 2 and max(counts) > 100  # toppra's


def test_a_quick_soak_keeps_the_solver_processes_bounded(server: Server) -> None:
    results = soak.run(
        server.url,
        SECONDS,
        clients=2,
        interval=5.0,
        waypoints=soak.QUICK_WAYPOINTS,
        time_limit=soak.QUICK_TIME_LIMIT,
    )
    assert results["errors"] == 0, results["statuses"]
    assert results["plans"] > 0 and "200" in results["statuses"]
    final = results["final"]
    assert final["restarts"].get("memory", 0) >= 1, results["curve"]
    assert final["restarts"].get("crash", 0) == 0
    assert final["workers"], final
    started = [int(mb) for mb in READY.findall(server.log.read_text())]
    assert len(started) >= 1 + final["restarts"]["memory"]  # every replacement started
    bound = (max(started) + 1) * 2**20 + MEMORY_FLOOR
    for worker, resident in final["workers"].items():
        assert resident <= bound, (worker, resident / 2**20, bound / 2**20)
    assert "Largest worker reading" in soak.render_markdown(results)
