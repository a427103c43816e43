"""``spm-planner batch --scheduler tcp://HOST:PORT`` on a real Dask cluster on loopback.

The test starts ``dask scheduler`` and one ``dask worker`` (one thread, BLAS on one thread, as
docs/cli.md says to run them) on 127.0.0.1, waits for both (bounded), runs the same batch here
and on the cluster with the console script, and stops them. The outputs are the same bytes once
the wall-clock figures (``stats.solve_time`` and its solver's own) are set equal, a problem
exactly the same bytes, and the summaries the same but for the solve time.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from api.cli import EXIT_SOME_FAILED
from api.plan import render
from api.plan.blas import BLAS_THREAD_VARIABLES
from tests.conftest import LOOPBACK, REPO_ROOT, clean_env, free_port

pytest.importorskip("distributed")
pytestmark = pytest.mark.slow(seconds=14)

BIN = Path(sys.executable).parent
START_TIMEOUT = 90.0  # [s] for the scheduler to listen and the worker to register
RUN_TIMEOUT = 300.0  # [s] of one batch
STOP_TIMEOUT = 10.0  # [s] after SIGTERM before SIGKILL
# the stats that are wall-clock times (solve_time, ipopt_time, clarabel_solve_time, ...): the
# only numbers that differ between two runs
WALL_CLOCK_SUFFIX = "_time"
LIMITS = {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]}
THREE = [[0.0, 0.0], [6.0, -4.0], [-3.0, 7.0]]
REQUESTS: dict[str, dict[str, Any]] = {
    "toppra": {"waypoints": THREE, "angle_unit": "deg", "limits": LIMITS, "sample_period": 0.01},
    "socp": {"waypoints": THREE, "angle_unit": "deg", "method": "socp", "limits": LIMITS},
    "ruckig": {
        "waypoints": THREE,
        "angle_unit": "deg",
        "method": "ruckig",
        "limits": {**LIMITS, "acceleration": [3000, 3000], "jerk": [1e5, 1e5]},
        "sample_period": 0.01,
    },
    "collocation": {
        "waypoints": [[10, -10], [-10, 10]],
        "angle_unit": "deg",
        "method": "collocation",
        "limits": LIMITS,
        "sample_period": 0.01,
    },
    "unreachable": {"waypoints": [[10, -10], [-25, 10]], "angle_unit": "deg", "limits": LIMITS},
}


def wait_for(log: Path, text: str, process: subprocess.Popen[bytes]) -> None:
    deadline = time.monotonic() + START_TIMEOUT
    while time.monotonic() < deadline:
        if text in log.read_text(errors="replace"):
            return
        if process.poll() is not None:
            break
        time.sleep(0.1)
    pytest.fail(f"no {text!r} within {START_TIMEOUT:g} s:\n{log.read_text(errors='replace')}")


def stop(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The address of a Dask scheduler with one worker of one thread, on loopback."""
    folder = tmp_path_factory.mktemp("dask")
    port = free_port()
    address = f"tcp://{LOOPBACK}:{port}"
    env = {**clean_env(), **dict.fromkeys(BLAS_THREAD_VARIABLES, "1")}
    started: list[subprocess.Popen[bytes]] = []
    commands = (
        ("scheduler", [str(BIN / "dask"), "scheduler", "--host", LOOPBACK, "--port", str(port)]),
        ("worker", [str(BIN / "dask"), "worker", address, "--host", LOOPBACK, "--nthreads", "1"]),
    )
    ready = {"scheduler": "Scheduler at:", "worker": "Registered to:"}
    try:
        for name, command in commands:
            log = folder / f"{name}.log"
            with log.open("wb") as out:
                started.append(
                    subprocess.Popen(
                        [*command, "--no-dashboard"],
                        cwd=REPO_ROOT,
                        env=env,
                        stdout=out,
                        stderr=subprocess.STDOUT,
                    )
                )
            wait_for(log, ready[name], started[-1])
        yield address
    finally:
        for process in reversed(started):
            stop(process)


def run_batch(requests: Path, out: Path, *options: str) -> subprocess.CompletedProcess[str]:
    command = [str(BIN / "spm-planner"), "batch", str(requests), "-o", str(out), *options]
    env = {**clean_env(), "COLUMNS": "200"}
    return subprocess.run(
        command, cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=RUN_TIMEOUT
    )


def without_timing(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in row.items() if k != "solve_time"} for row in rows]


def test_the_cluster_gives_the_local_outputs(tmp_path: Path, scheduler: str) -> None:
    requests = tmp_path / "requests"
    requests.mkdir()
    for name, body in REQUESTS.items():
        (requests / f"{name}.json").write_text(json.dumps(body))
    here = run_batch(requests, tmp_path / "here", "--workers", "1")
    there = run_batch(requests, tmp_path / "there", "--scheduler", scheduler)
    for result in (here, there):
        assert result.returncode == EXIT_SOME_FAILED, result.stderr  # the unreachable one
    assert f"dask cluster at {scheduler}, 1 in flight" in there.stdout
    for name in REQUESTS:
        if name == "unreachable":
            problem = (tmp_path / "there" / f"{name}.problem.json").read_bytes()
            assert problem == (tmp_path / "here" / f"{name}.problem.json").read_bytes()
            continue
        local = (tmp_path / "here" / f"{name}.json").read_bytes()
        remote = json.loads((tmp_path / "there" / f"{name}.json").read_bytes())
        assert remote["verification"]["ok"] is True
        local_stats = json.loads(local)["stats"]
        for key, value in local_stats.items():
            if key.endswith(WALL_CLOCK_SUFFIX):
                remote["stats"][key] = value
        assert render.json_bytes(remote) == local, name  # the same bytes but the wall clock
    rows = [json.loads((tmp_path / d / "summary.json").read_text()) for d in ("here", "there")]
    assert without_timing(rows[0]) == without_timing(rows[1])
    assert {row["status"] for row in rows[1]} == {"ok", "unreachable"}
