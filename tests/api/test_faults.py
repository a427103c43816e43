"""Faults tried as an operator would meet them, against a real server on loopback.

A server of this module's own (one solver process, JSON logs) has its solver process killed with
SIGKILL: while idle (the next plan is answered 200 by a fresh process), in the middle of a plan
(the plan is run once more on a fresh process and answered 200), and twice in a row (503
``worker-failed`` with Retry-After and the request id). Never a 500. Last, it gets SIGTERM in
the middle of a plan: it drains (``/readyz`` 503, new plans 503 ``draining``, the plan in flight
answered 200) and then exits.

The pids of the solver processes come from the server's log ("solver process <pid> ready",
logged once a process has warmed up, right before it takes its first plan).
"""

from __future__ import annotations

import json
import os
import re
import signal
import time
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
import pytest

from api.limits import MAX_DEFAULT_DRAIN_TIMEOUT, RETRY_AFTER
from api.problems import PROBLEM_MEDIA_TYPE, TYPE_PREFIX
from api.settings import Settings
from tests.conftest import REPO_ROOT, Server, clean_env, free_port, server_process, uvicorn_command

pytestmark = [pytest.mark.server, pytest.mark.slow(seconds=20)]

HTTP_TIMEOUT = 60.0  # [s] per request
PROMPT = 10.0  # [s] for a killed process to be gone, a server to exit
READY_TIMEOUT = 90.0  # [s] for a new solver process to be ready (slow on a busy machine)
BUSY_CPU = 0.02  # [s] of CPU time a solver process has spent on a plan when it counts as busy
WAYPOINTS = 1000  # [-] of the slow plan: api.limits.MAX_WAYPOINTS
SAMPLE_PERIOD = 1.3e-4  # [s] of the slow plan: its 12.3 s in at most 100,000 samples (max_samples)
READY = re.compile(r"solver process (\d+) ready")
SMALL_PLAN = {
    "waypoints": [[0.0, 0.0], [8.0, -6.0], [-4.0, 7.0]],
    "angle_unit": "deg",
    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    "sample_period": 0.01,
}


def slow_plan(variant: int) -> dict[str, object]:
    """A toppra plan through WAYPOINTS waypoints of a spiral, sampled at 7.7 kHz: 12.3 s of
    motion, 95,000 samples, 28 MB of JSON, so 0.5 to 1.5 s of solving, sampling, verifying and
    rendering (measured 2026-12-21; 0.2 to 0.4 s for the 300 waypoints it had, once the solver
    processes froze their heaps, less than the fixed wait these tests then took before a kill);
    ``variant`` makes each one a different plan (no cache)."""
    k = WAYPOINTS
    s = np.linspace(0.0, 2.0 * np.pi * k / 73.0, k)
    radius = 10.0 * np.linspace(0.3, 1.0, k)  # [deg]
    waypoints = np.stack([radius * np.sin(s), radius * (np.cos(s) - 1.0)], axis=1)
    return {
        "waypoints": waypoints.tolist(),
        "angle_unit": "deg",
        "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
        "sample_period": SAMPLE_PERIOD + 1e-9 * variant,
    }


def ready_pids(log: Path) -> list[int]:
    """The pids of the solver processes that became ready, in order, from the JSON log."""
    pids = []
    for line in log.read_text().splitlines():
        if not line.startswith("{"):
            continue  # uvicorn's lines before the service's logging is configured
        match = READY.search(json.loads(line)["message"])
        if match:
            pids.append(int(match[1]))
    return pids


def wait_for_new_worker(log: Path, known: set[int]) -> int:
    deadline = time.monotonic() + READY_TIMEOUT
    while time.monotonic() < deadline:
        new = [pid for pid in ready_pids(log) if pid not in known]
        if new:
            return new[-1]
        time.sleep(0.02)
    pytest.fail(f"no new solver process became ready:\n{log.read_text()}")


def current_worker(log: Path) -> int:
    """The pid of the solver process serving now: the last one ready or, where that one has
    died (a test killed it, and its replacement is still starting), the next to be ready."""
    pids = ready_pids(log)
    return pids[-1] if not gone(pids[-1]) else wait_for_new_worker(log, set(pids))


def stat_fields(pid: int) -> list[str]:
    """The fields of /proc/<pid>/stat after the command's name: the state first (field 3)."""
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()


def cpu_seconds(pid: int) -> float:
    """User and system CPU time [s] of process ``pid`` so far (fields 14 and 15)."""
    fields = stat_fields(pid)
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def wait_until_busy(pid: int) -> None:
    """Return once solver process ``pid``, idle when called, has spent BUSY_CPU of CPU time:
    it has taken up the plan just sent. A kill then falls in the middle of that plan, however
    fast the machine plans it (a fixed wait did not: a plan can finish first)."""
    start = cpu_seconds(pid)
    deadline = time.monotonic() + READY_TIMEOUT
    while time.monotonic() < deadline:
        if cpu_seconds(pid) - start >= BUSY_CPU:
            return
        time.sleep(0.002)
    pytest.fail(f"solver process {pid} took up no plan within {READY_TIMEOUT:g} s")


def gone(pid: int) -> bool:
    """Whether ``pid`` has exited (a zombie counts: its parent has not reaped it yet)."""
    try:
        return stat_fields(pid)[0] == "Z"
    except (FileNotFoundError, ProcessLookupError):  # reaped before, or while, it was read
        return True


def kill(pid: int) -> None:
    os.kill(pid, signal.SIGKILL)
    deadline = time.monotonic() + PROMPT
    while not gone(pid) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert gone(pid)


def restarts(http: httpx.Client) -> float:
    """spm_worker_restarts_total{cause="crash"} of the server."""
    text = http.get("/metrics").text
    match = re.search(r'^spm_worker_restarts_total\{cause="crash"\} (\S+)$', text, re.M)
    return float(match[1]) if match else 0.0


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server with one solver process and JSON logs."""
    port = free_port()
    log = tmp_path_factory.mktemp("faults") / "uvicorn.log"
    env = {**clean_env(), "SPM_WORKERS": "1", "SPM_LOG_FORMAT": "json", "SPM_DRAIN_TIMEOUT": "20"}
    with server_process(uvicorn_command(port), port, REPO_ROOT, env, log) as running:
        yield running


@pytest.fixture
def http(server: Server) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, timeout=HTTP_TIMEOUT) as client:
        yield client


def test_a_worker_killed_while_idle_costs_the_next_plan_nothing(
    server: Server, http: httpx.Client
) -> None:
    before = restarts(http)
    kill(ready_pids(server.log)[-1])
    response = http.post("/v1/plan", json=SMALL_PLAN)
    assert response.status_code == 200, response.text
    assert response.json()["verification"]["ok"] is True
    assert restarts(http) == before + 1


def test_a_worker_killed_mid_solve_is_replaced_and_the_plan_answered(
    server: Server, http: httpx.Client
) -> None:
    before = restarts(http)
    pid = current_worker(server.log)
    with ThreadPoolExecutor(max_workers=1) as threads:
        answer = threads.submit(http.post, "/v1/plan", json=slow_plan(1))
        wait_until_busy(pid)
        assert not answer.done(), "the plan finished before its process was killed"
        kill(pid)
        response = answer.result()
    assert response.status_code == 200, response.text
    assert response.json()["verification"]["ok"] is True
    assert restarts(http) == before + 1
    assert ready_pids(server.log)[-1] != pid


def test_a_plan_whose_process_dies_twice_is_a_503_worker_failed(
    server: Server, http: httpx.Client
) -> None:
    before = restarts(http)
    first = current_worker(server.log)
    with ThreadPoolExecutor(max_workers=1) as threads:
        answer: Future[httpx.Response] = threads.submit(
            http.post, "/v1/plan", json=slow_plan(2), headers={"X-Request-ID": "fault-2"}
        )
        wait_until_busy(first)
        kill(first)
        second = wait_for_new_worker(server.log, set(ready_pids(server.log)) | {first})
        wait_until_busy(second)  # the plan runs again in ``second``
        assert not answer.done()
        kill(second)
        response = answer.result()
    assert response.status_code == 503, response.text
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    assert response.headers["retry-after"] == str(RETRY_AFTER)
    problem = response.json()
    assert problem["type"] == TYPE_PREFIX + "worker-failed"
    assert problem["request_id"] == response.headers["x-request-id"] == "fault-2"
    assert restarts(http) == before + 2
    assert http.post("/v1/plan", json=SMALL_PLAN).status_code == 200  # serving again
    lines = [json.loads(x) for x in server.log.read_text().splitlines() if x.startswith("{")]
    assert any(x["request_id"] == "fault-2" and "503" in x["message"] for x in lines)


def test_the_drain_grace_period_fits_kubernetes_default() -> None:
    """The default grace (Settings.grace_period) ends before Kubernetes' 30 s SIGKILL."""
    assert Settings().grace_period == MAX_DEFAULT_DRAIN_TIMEOUT <= 25.0
    assert Settings(drain_timeout=3.0).grace_period == 3.0
    assert Settings(max_time_limit=5.0, solve_margin=2.0).grace_period == 7.0


def test_sigterm_drains_the_plans_in_flight_then_stops(server: Server) -> None:
    """Last in this module: the module's server is stopped by it."""
    pids = ready_pids(server.log)
    with httpx.Client(base_url=server.url, timeout=HTTP_TIMEOUT) as http:
        with ThreadPoolExecutor(max_workers=1) as threads:
            in_flight = threads.submit(http.post, "/v1/plan", json=slow_plan(3))
            wait_until_busy(current_worker(server.log))
            server.process.send_signal(signal.SIGTERM)
            time.sleep(0.2)
            assert not in_flight.done()
            ready = http.get("/readyz")
            assert (ready.status_code, ready.json()["type"]) == (503, TYPE_PREFIX + "draining")
            assert ready.headers["retry-after"] == str(RETRY_AFTER)
            refused = http.post("/v1/plan", json=SMALL_PLAN)
            assert refused.status_code == 503
            assert refused.headers["retry-after"] == str(RETRY_AFTER)
            assert refused.json()["type"] == TYPE_PREFIX + "draining"
            assert http.get("/healthz").status_code == 200  # alive: do not restart it
            response = in_flight.result()
        assert response.status_code == 200, response.text
        assert response.json()["verification"]["ok"] is True
    server.process.wait(timeout=READY_TIMEOUT)
    assert all(gone(pid) for pid in pids)
    assert "drained in" in server.log.read_text()
