"""``spm-planner batch`` stopped and run again: the real console script in a subprocess.

A batch of REQUESTS plans (each a few tenths of a second in one solver process, so the batch
runs for seconds) gets SIGINT once its second output is recorded: it stops taking requests,
finishes the one in flight, writes summary.json and exits with 130; what the progress bar says
is what was written. Run again with the same arguments, it plans only the rest, says how many it
skipped, and every request has its output exactly once. A request changed since, and an output
cut short, are planned again. Two signals abandon the plan in flight: nothing partial is left.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from api.cli import EXIT_INTERRUPTED, EXIT_OK
from api.cli.resume import RECORDS
from tests.conftest import REPO_ROOT, clean_env

CONSOLE_SCRIPT = Path(sys.executable).parent / "spm-planner"
REQUESTS = 16  # [-] of the batch
WAYPOINTS = 120  # [-] of each request: socp, some 0.3 s a plan in one process
RUN_TIMEOUT = 240.0  # [s] for one run of the batch
RECORDED_TIMEOUT = 120.0  # [s] for the first outputs to be recorded (the worker starts first)
POLL = 0.01  # [s]
PROGRESS = re.compile(r"(\d+)/(\d+)")


def request(variant: int) -> dict[str, Any]:
    """A socp plan through WAYPOINTS waypoints of a spiral; each variant a different plan."""
    s = np.linspace(0.0, 2.0 * np.pi * WAYPOINTS / 73.0, WAYPOINTS)
    radius = 10.0 * np.linspace(0.3, 1.0, WAYPOINTS) + 1e-3 * variant  # [deg]
    waypoints = np.stack([radius * np.sin(s), radius * (np.cos(s) - 1.0)], axis=1)
    return {
        "waypoints": waypoints.tolist(),
        "angle_unit": "deg",
        "method": "socp",
        "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
        "sample_period": 0.01,
    }


def write_requests(folder: Path) -> list[str]:
    folder.mkdir()
    names = [f"r{i:02d}" for i in range(REQUESTS)]
    for i, name in enumerate(names):
        (folder / f"{name}.json").write_text(json.dumps(request(i)))
    return names


def batch(requests: Path, out: Path, log: Path) -> subprocess.Popen[bytes]:
    env = {**clean_env(), "COLUMNS": "200"}  # the progress line whole on a file
    command = [str(CONSOLE_SCRIPT), "batch", str(requests), "-o", str(out), "--workers", "1"]
    with log.open("wb") as stderr:
        return subprocess.Popen(
            command, cwd=REPO_ROOT, env=env, stdout=subprocess.DEVNULL, stderr=stderr
        )


def finished(process: subprocess.Popen[bytes], log: Path) -> int:
    try:
        return process.wait(timeout=RUN_TIMEOUT)
    except subprocess.TimeoutExpired:
        process.kill()
        pytest.fail(f"the batch did not end within {RUN_TIMEOUT:g} s:\n{log.read_text()}")


def run_to_end(requests: Path, out: Path, log: Path) -> int:
    return finished(batch(requests, out, log), log)


def wait_for_records(out: Path, count: int, process: subprocess.Popen[bytes]) -> None:
    deadline = time.monotonic() + RECORDED_TIMEOUT
    while time.monotonic() < deadline and process.poll() is None:
        records = out / RECORDS
        if records.is_dir() and len(list(records.glob("*.json"))) >= count:
            return
        time.sleep(POLL)
    pytest.fail(f"{count} outputs were not recorded in time (exit {process.poll()})")


def summary(out: Path) -> dict[str, dict[str, Any]]:
    return {row["name"]: row for row in json.loads((out / "summary.json").read_text())}


def outputs(out: Path) -> list[str]:
    """Every file the batch left in ``out`` (its records and summary aside)."""
    return sorted(p.name for p in out.iterdir() if p.is_file() and p.name != "summary.json")


def progress_done(log: Path) -> int:
    """What the last progress line says was planned."""
    counts = PROGRESS.findall(log.read_text())
    assert counts, log.read_text()
    done, _ = counts[-1]
    return int(done)


def assert_whole(out: Path, names: list[str]) -> None:
    for name in names:
        body = json.loads((out / f"{name}.json").read_text())  # raises if cut short
        assert body["verification"]["ok"] is True


@pytest.mark.slow
def test_sigint_then_rerun_plans_every_request_once(tmp_path: Path) -> None:
    names = write_requests(tmp_path / "requests")
    out, log = tmp_path / "plans", tmp_path / "first.log"
    process = batch(tmp_path / "requests", out, log)
    wait_for_records(out, 2, process)
    process.send_signal(signal.SIGINT)
    assert finished(process, log) == EXIT_INTERRUPTED, log.read_text()
    rows = summary(out)
    planned = sorted(name for name, row in rows.items() if row["status"] == "ok")
    assert set(rows) == set(names) and 2 <= len(planned) < REQUESTS
    assert {row["status"] for name, row in rows.items() if name not in planned} == {"interrupted"}
    assert outputs(out) == [f"{name}.json" for name in planned]  # whole, no temporary file
    assert_whole(out, planned)
    assert progress_done(log) == len(planned)
    kept = {name: os.stat(out / f"{name}.json").st_mtime_ns for name in planned}

    log = tmp_path / "second.log"
    assert run_to_end(tmp_path / "requests", out, log) == EXIT_OK, log.read_text()
    text = log.read_text()
    assert f"skipped {len(planned)} of {REQUESTS} requests" in text
    assert progress_done(log) == REQUESTS - len(planned)
    assert outputs(out) == [f"{name}.json" for name in names]  # each exactly once
    assert_whole(out, names)
    rows = summary(out)
    assert all(row["status"] == "ok" for row in rows.values())
    assert sorted(name for name, row in rows.items() if row["skipped"]) == planned
    assert {name: os.stat(out / f"{name}.json").st_mtime_ns for name in planned} == kept

    # a changed request and an output cut short are planned again, nothing else
    changed, cut = names[0], names[-1]
    (tmp_path / "requests" / f"{changed}.json").write_text(json.dumps(request(100)))
    (out / f"{cut}.json").write_bytes((out / f"{cut}.json").read_bytes()[:100])
    (out / f".{cut}.json.x1y2.tmp").write_bytes(b"{")  # what a killed run would leave
    log = tmp_path / "third.log"
    assert run_to_end(tmp_path / "requests", out, log) == EXIT_OK, log.read_text()
    assert f"skipped {REQUESTS - 2} of {REQUESTS} requests" in log.read_text()
    assert outputs(out) == [f"{name}.json" for name in names]
    assert_whole(out, names)
    rows = summary(out)
    replanned = sorted(name for name, row in rows.items() if not row["skipped"])
    assert replanned == sorted([changed, cut])


@pytest.mark.slow
def test_a_second_signal_abandons_the_plan_in_flight(tmp_path: Path) -> None:
    names = write_requests(tmp_path / "requests")
    out, log = tmp_path / "plans", tmp_path / "first.log"
    process = batch(tmp_path / "requests", out, log)
    wait_for_records(out, 1, process)
    process.send_signal(signal.SIGTERM)
    process.send_signal(signal.SIGINT)
    assert finished(process, log) == EXIT_INTERRUPTED, log.read_text()
    rows = summary(out)
    planned = sorted(name for name, row in rows.items() if row["status"] == "ok")
    assert outputs(out) == [f"{name}.json" for name in planned]  # nothing partial
    assert_whole(out, planned)
    assert progress_done(log) == len(planned) < REQUESTS
    log = tmp_path / "second.log"
    assert run_to_end(tmp_path / "requests", out, log) == EXIT_OK, log.read_text()
    assert f"skipped {len(planned)} of {REQUESTS} requests" in log.read_text()
    assert outputs(out) == [f"{name}.json" for name in names]
