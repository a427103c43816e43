"""benchmarks.planners at a small size: its files, its summaries, and the Dask path.

One run on a local process pool (eq. 29 and one 2-waypoint random problem, so one collocation
NLP per objective serves both) is shared by the module; the Dask run uses a local cluster on
loopback with one worker process, started and closed by the test.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchmarks.planners.execute import execute
from benchmarks.planners.run import main
from benchmarks.planners.setup import (
    EQUAL_DURATION_FACTOR,
    LIMIT_SETS,
    RANDOM_BOX_DEG,
    paper_problems,
    random_problems,
)
from benchmarks.planners.task import method_unavailable, run_task
from planner.path import make_path

pytestmark = pytest.mark.slow

GAP_TOL = 1e-3  # toppra and socp on the same grid agree to this (relative)
DURATION_RTOL = 1e-6  # the equal-duration runs last T_eq this closely
PEAK_TOL = 1e-3  # peak_torque's peak is no higher than the slowed motion's, within this
SMALL = ["--paper-paths", "eq29", "--count", "1", "--waypoints", "2", "--workers", "2"]
RUN_FILES = ("planners.json", "planners.md", "planners_solve_times.png")


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("planners")
    assert main(["--out", str(out), *SMALL]) == 0
    return out, json.loads((out / "planners.json").read_text())


def _runs(results: dict[str, Any]) -> dict[tuple[str, str, str], dict[str, Any]]:
    return {(r["problem"], r["method"], r["run"]): r for r in results["runs"]}


def test_files_and_keys(small: tuple[Path, dict[str, Any]]) -> None:
    out, results = small
    for name in RUN_FILES:
        assert (out / name).stat().st_size > 0, name
    for name in results["figures"]:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert set(results) >= {"settings", "problems", "runs", "summary", "figures", "runtime"}
    assert [p["name"] for p in results["problems"]] == ["eq29", "random00"]
    md = (out / "planners.md").read_text()
    assert "# The planners compared" in md and "| eq29 |" in md


def test_every_method_ran_and_verifies(small: tuple[Path, dict[str, Any]]) -> None:
    _, results = small
    runs = _runs(results)
    expected = {
        ("toppra", "time"),
        ("socp", "time"),
        ("socp", "time_effort"),
        ("collocation", "time"),
        ("ruckig", "time"),
        ("collocation", "effort@T_eq"),
        ("socp", "peak_torque@T_eq"),
    }
    for problem in ("eq29", "random00"):
        assert {(m, r) for p, m, r in runs if p == problem} == expected
    for r in results["runs"]:
        assert r["status"] == "ok", r
        assert r["verify_ok"] is True
        assert r["peak_torque_ratio"] <= 1 + 1e-6 and r["peak_velocity_ratio"] <= 1 + 1e-6
        assert r["duration"] > 0 and r["effort"] > 0 and r["solve_time"] > 0
        assert ("jerk" in r["given_limits"]) == (r["method"] == "ruckig")


def test_summaries(small: tuple[Path, dict[str, Any]]) -> None:
    _, results = small
    runs = _runs(results)
    s = results["summary"]["default"]
    assert s["failures"]["count"] == 0 and s["skipped"]["count"] == 0
    assert s["runs"] == s["succeeded"] == 14
    assert s["certificate"]["max_abs_relative_gap"] < GAP_TOL
    for problem in ("eq29", "random00"):
        top = runs[(problem, "toppra", "time")]
        # the free path is never slower than the fixed one under the same limits
        assert s["free_path_saving"]["per_problem"][problem] >= -1e-6
        eq = s["equal_duration"]["per_problem"][problem]
        t_eq = EQUAL_DURATION_FACTOR * top["duration"]
        for key in ("toppra_slowed", "socp_peak_torque", "collocation_effort"):
            assert abs(eq[key]["duration"] - t_eq) <= DURATION_RTOL * t_eq, key
        assert eq["saving_vs_slowed"] > 0 and eq["saving_vs_peak_torque"] > 0
        # minimax torque at T_eq: no higher than the slowed time-optimal motion's peak
        peak, slow = eq["socp_peak_torque"], eq["toppra_slowed"]
        assert peak["peak_torque_ratio"] <= slow["peak_torque_ratio"] + PEAK_TOL
        # socp's time_effort trades time for effort against the time optimum
        te = runs[(problem, "socp", "time_effort")]
        assert te["duration"] > top["duration"] and te["effort"] < top["effort"]


def test_random_problems_are_seeded_and_valid() -> None:
    a, b = random_problems(3, seed=7), random_problems(3, seed=7)
    assert [p.waypoints for p in a] == [p.waypoints for p in b]
    assert a[0].waypoints != random_problems(1, seed=8)[0].waypoints
    for p in a:
        phi = np.asarray(p.waypoints)
        assert phi.shape == (4, 2) and np.abs(np.degrees(phi)).max() <= RANDOM_BOX_DEG
        make_path(phi, "spline")  # raises if the spline leaves the workspace


def test_a_planner_error_is_a_result() -> None:
    limits = LIMIT_SETS["default"]
    spec = {
        "problem": "eq29",
        "waypoints": [[0.17, -0.17], [-0.17, 0.17]],
        "limit_set": "weak",
        "limits": {"torque": [0.1, 0.1], "velocity": list(limits.velocity)},
        "method": "toppra",
        "objective": "time",
        "run": "time",
        "duration_target": None,
        "time_limit": 10.0,
    }
    result = run_task(spec)
    assert result["status"] == "failed"
    assert result["error"]["type"] == "Infeasible" and "gravity" in result["error"]["message"]
    json.dumps(result)  # plain data


def test_an_unavailable_method_is_skipped_with_its_reason() -> None:
    with ThreadPoolExecutor(max_workers=1) as pool:
        runs = execute(
            pool,
            paper_problems(["eq29"]),
            {"default": LIMIT_SETS["default"]},
            methods=("toppra", "no_such_method"),
            progress=False,
        )
    assert [(r["method"], r["status"]) for r in runs] == [
        ("toppra", "ok"),
        ("no_such_method", "skipped"),
    ]
    assert "not in planner.planning.METHODS" in runs[1]["error"]["message"]
    assert method_unavailable("no_such_method") == runs[1]["error"]["message"]
    assert method_unavailable("ruckig") is None


def test_dask_cluster(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        args = ["--out", str(tmp_path), "--paper-paths", "eq29", "--count", "0"]
        args += ["--methods", "toppra", "socp", "--executor", "dask", "--scheduler", address]
        assert main(args) == 0
    results = json.loads((tmp_path / "planners.json").read_text())
    assert results["settings"]["executor"] == f"dask cluster at {address}"
    runs = results["runs"]
    assert {(r["method"], r["run"]) for r in runs} == {
        ("toppra", "time"),
        ("socp", "time"),
        ("socp", "time_effort"),
        ("socp", "peak_torque@T_eq"),
    }
    assert all(r["status"] == "ok" and r["verify_ok"] for r in runs)
    workers = {r["worker"] for r in runs}
    assert len(workers) == 1 and not workers.pop().endswith(f":{os.getpid()}")
    assert results["summary"]["default"]["certificate"]["max_abs_relative_gap"] < GAP_TOL
