"""The command line: ``spm-planner plan`` gives the service's bytes (and its problems), ``batch``
plans a directory in solver processes with a summary, ``ik``/``fk`` answer as the routes do,
``serve`` and ``bench`` hand over to uvicorn and the benchmarks."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import tomllib
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numba  # noqa: F401  # see below
import numpy as np
import pytest
from click.testing import CliRunner, Result

from api.cli import EXIT_INVALID, EXIT_SOLVER, EXIT_SOME_FAILED, cli
from api.main import create_app
from api.plan import render
from api.plan.rosbag import MCAP_MEDIA_TYPE
from api.settings import Settings

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

# numba imported: the in-process plans of ``run("plan", ...)`` take the compiled kernels, as the
# service's solver processes do (api.cli.one_shot's ``interpreted_scans`` keeps them where numba
# is loaded already), so that both give the same bits. Without it, whether they did depended on
# which test file had imported numba into this process before: the numpy form of a one-shot
# plan agrees with the compiled one to rounding, not to the bit
# (tests/planner/model/test_closure_kernel.py).
REPO_ROOT = Path(__file__).resolve().parents[2]
EQ29 = {
    "waypoints": [[10, -10], [-10, 10]],
    "angle_unit": "deg",
    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    "sample_period": 0.05,
}
THREE = {
    "waypoints": [[0.0, 0.0], [0.1, -0.1], [0.15, 0.05]],
    "limits": {"torque": [3, 3], "velocity": [2, 2]},
    "path": "linear",
    "sample_period": 0.1,
}
UNREACHABLE = {**EQ29, "waypoints": [[10, -10], [-25, 10]]}
SCHEMA_VIOLATION = {**EQ29, "limits": {"torque": [2.5, 2.5], "velocity": [114.59, -1]}}
INFEASIBLE = {**EQ29, "limits": {"torque": [0.001, 0.001], "velocity": [114.59, 114.59]}}
TIMING_STATS = ("solve_time",)  # wall-clock times: the only numbers that differ between runs


@pytest.fixture(scope="module")
def service() -> Iterator[TestClient]:
    """One app (and its solver processes) for the whole module."""
    with TestClient(create_app(Settings(workers=1, warm_up=False))) as client:
        yield client


def run(*args: str) -> Result:
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def write(tmp_path: Path, name: str, body: dict[str, Any]) -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(body))
    return path


def without_timing(body: dict[str, Any]) -> dict[str, Any]:
    stats = {k: v for k, v in body["stats"].items() if k not in TIMING_STATS}
    return {**body, "stats": stats}


def test_plan_json_is_the_services_response(tmp_path: Path, service: TestClient) -> None:
    request = write(tmp_path, "eq29.json", EQ29)
    result = run("plan", str(request))
    assert result.exit_code == 0, result.stderr
    expected = service.post("/v1/plan", json=EQ29)
    assert expected.status_code == 200
    ours, theirs = json.loads(result.stdout_bytes), expected.json()
    assert without_timing(ours) == without_timing(theirs)
    assert ours["duration"] == pytest.approx(0.5018, rel=1e-3)  # the eq. 29 segment, toppra
    assert len(ours["time"]) == 12 and ours["verification"]["ok"] is True
    # the same bytes, once the wall-clock numbers are set equal
    ours["stats"]["solve_time"] = theirs["stats"]["solve_time"]
    assert render.json_bytes(ours) == expected.content


def same_picture(a: bytes, b: bytes, share: float = 1e-3) -> bool:
    """Two PNGs of the same size whose pixels differ in at most ``share`` of the picture."""
    from PIL import Image

    first, second = (np.asarray(Image.open(io.BytesIO(x)).convert("RGB")) for x in (a, b))
    if first.shape != second.shape:
        return False
    return bool(np.mean(np.any(first != second, axis=-1)) <= share)


def test_plan_csv_and_png_by_suffix(tmp_path: Path, service: TestClient) -> None:
    request = write(tmp_path, "three.json", THREE)
    result = run("plan", str(request), "-o", str(tmp_path / "plan.csv"))
    assert result.exit_code == 0, result.stderr
    expected = service.post("/v1/plan", json=THREE, headers={"Accept": "text/csv"})
    assert (tmp_path / "plan.csv").read_bytes() == expected.content  # byte for byte
    assert expected.content.startswith(b"time [s],theta1 [rad],theta2 [rad]")
    result = run("plan", str(request), "-o", str(tmp_path / "plan.png"))
    assert result.exit_code == 0, result.stderr
    picture = (tmp_path / "plan.png").read_bytes()
    assert picture[:8] == b"\x89PNG\r\n\x1a\n" and len(picture) > 20_000
    served = service.post("/v1/plan", json=THREE, headers={"Accept": "image/png"}).content
    # the same picture: the numbers are the same bytes (above); the rendering of a worker and of
    # this process may differ in a few antialiased pixels (font state is per process)
    assert same_picture(picture, served)
    # to stdout, in the format asked for
    result = run("plan", str(request), "--format", "csv")
    assert result.stdout_bytes == expected.content
    result = run("plan", str(request), "-o", str(tmp_path / "plan.txt"))
    assert result.exit_code == 2 and "suffix" in result.output
    # the ROS 2 bag, where the service renders one
    result = run("plan", str(request), "-o", str(tmp_path / "plan.mcap"))
    assert result.exit_code == 0, result.stderr
    bag = service.post("/v1/plan", json=THREE, headers={"Accept": MCAP_MEDIA_TYPE})
    assert bag.status_code == 200
    assert (tmp_path / "plan.mcap").read_bytes() == bag.content
    assert bag.content.startswith(b"\x89MCAP0\r\n")


@pytest.mark.parametrize(
    ("body", "status", "exit_code", "field", "index"),
    [
        (SCHEMA_VIOLATION, 422, EXIT_INVALID, "limits.velocity", 1),
        (UNREACHABLE, 422, EXIT_INVALID, "waypoints", 1),
        (INFEASIBLE, 422, EXIT_SOLVER, "limits.torque", 0),
        ({**EQ29, "method": "ruckig", "objective": "effort"}, 422, EXIT_INVALID, "objective", None),
    ],
    ids=["schema", "unreachable", "infeasible", "objective"],
)
def test_plan_problems_are_the_services(
    tmp_path: Path,
    service: TestClient,
    body: dict[str, Any],
    status: int,
    exit_code: int,
    field: str,
    index: int | None,
) -> None:
    result = run("plan", str(write(tmp_path, "bad.json", body)))
    assert result.exit_code == exit_code
    assert result.stdout_bytes == b""
    expected = service.post("/v1/plan", json=body)
    assert expected.status_code == status
    assert result.stderr_bytes.rstrip(b"\n") == expected.content  # the same problem, bytes
    problem = json.loads(result.stderr_bytes)
    assert (problem["field"], problem["index"]) == (field, index)


def test_plan_of_broken_json_names_the_position(tmp_path: Path, service: TestClient) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"waypoints": [')
    result = run("plan", str(path))
    assert result.exit_code == EXIT_INVALID
    expected = service.post(
        "/v1/plan", content=path.read_bytes(), headers={"Content-Type": "application/json"}
    )
    assert result.stderr_bytes.rstrip(b"\n") == expected.content
    assert json.loads(expected.content)["errors"][0]["position"] == 15


def test_convenience_flags_build_the_same_request(tmp_path: Path) -> None:
    waypoints = tmp_path / "path.csv"
    waypoints.write_text("phi_y,phi_x\n10,-10\n-10,10\n")
    flags = run(
        "plan", "--waypoints", str(waypoints), "--deg", "--torque", "2.5,2.5",
        "--velocity", "114.59,114.59", "--sample-period", "0.05", "--format", "csv",
    )  # fmt: skip
    assert flags.exit_code == 0, flags.stderr
    request = run("plan", str(write(tmp_path, "eq29.json", EQ29)), "--format", "csv")
    assert flags.stdout_bytes == request.stdout_bytes
    # flags override a request file's members
    faster = run(
        "plan", str(write(tmp_path, "eq29.json", EQ29)), "--velocity", "200,200", "--torque",
        "5,5", "--method", "socp",
    )  # fmt: skip
    assert faster.exit_code == 0, faster.stderr
    body = json.loads(faster.stdout_bytes)
    assert body["method"] == "socp" and body["duration"] < 0.5018
    assert run("plan").exit_code == 2  # neither a request nor waypoints
    bad = run("plan", "--waypoints", str(waypoints), "--torque", "2.5", "--velocity", "1,1")
    assert bad.exit_code == 2 and "two numbers" in bad.output


def test_batch_plans_a_directory_with_a_summary(tmp_path: Path) -> None:
    requests = tmp_path / "requests"
    requests.mkdir()
    write(requests, "eq29.json", EQ29)
    write(requests, "three.json", THREE)
    write(requests, "unreachable.json", UNREACHABLE)
    lines = [json.dumps(THREE), "", json.dumps(SCHEMA_VIOLATION)]
    (requests / "more.jsonl").write_text("\n".join(lines) + "\n")
    out = tmp_path / "plans"
    result = run("batch", str(requests), "-o", str(out), "--workers", "1", "--format", "csv")
    assert result.exit_code == EXIT_SOME_FAILED  # two failed, the others were planned
    rows = {row["name"]: row for row in json.loads((out / "summary.json").read_text())}
    assert set(rows) == {"eq29", "three", "unreachable", "more-1", "more-3"}
    statuses = {name: row["status"] for name, row in rows.items()}
    assert statuses == {
        "eq29": "ok",
        "three": "ok",
        "more-1": "ok",
        "unreachable": "unreachable",
        "more-3": "invalid-input",
    }
    alone = json.loads(run("plan", str(requests / "eq29.json")).stdout_bytes)
    assert rows["eq29"]["duration"] == alone["duration"]  # the same plan, the same number
    assert rows["eq29"]["max_velocity_ratio"] == pytest.approx(1.0, abs=1e-6)
    assert rows["three"]["solve_time"] > 0
    # one output per request: the same bytes as a single plan
    single = run("plan", str(requests / "three.json"), "--format", "csv")
    assert (out / "three.csv").read_bytes() == single.stdout_bytes
    assert (out / "more-1.csv").read_bytes() == single.stdout_bytes
    problem = json.loads((out / "unreachable.problem.json").read_text())
    assert (problem["field"], problem["index"]) == ("waypoints", 1)
    # the summary table on stdout, the progress bar on stderr
    for name in ("eq29", "more-3", "unreachable", "invalid-input", "0.50", "duration [s]"):
        assert name in result.stdout
    assert "5/5" in result.stderr


def test_ik_and_fk_answer_as_the_routes(service: TestClient) -> None:
    result = run("ik", "--deg", "0,0", "10,-10", "-25,0", "--null-unreachable")
    assert result.exit_code == 0, result.stderr
    body = {"orientations": [[0, 0], [10, -10], [-25, 0]], "angle_unit": "deg"}
    expected = service.post("/v1/ik", json={**body, "on_unreachable": "null"}).json()
    assert json.loads(result.stdout) == expected
    assert expected["reachable"] == [True, True, False]
    assert expected["actuators"][0] == pytest.approx([56.2219139, 56.2219139])
    refused = run("ik", "--deg", "0,0", "-25,0")
    assert refused.exit_code == EXIT_INVALID
    two = {"orientations": [[0, 0], [-25, 0]], "angle_unit": "deg"}
    assert refused.stderr_bytes.rstrip(b"\n") == service.post("/v1/ik", json=two).content
    home = run("fk", "--deg", "56.221913894901355,56.221913894901355")
    assert home.exit_code == 0
    assert json.loads(home.stdout)["orientations"][0] == pytest.approx([0, 0], abs=1e-9)


def test_serve_and_bench_hand_over(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import uvicorn

    import benchmarks.paper.run

    calls: list[Any] = []
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: calls.append((app, kw)))
    assert run("serve", "--port", "8123").exit_code == 0
    assert calls == [("api.main:app", {"host": "127.0.0.1", "port": 8123})]

    def fake_main(argv: list[str]) -> int:
        calls.append(argv)
        return 0

    monkeypatch.setattr(benchmarks.paper.run, "main", fake_main)
    result = run("bench", "paper", "--out", str(tmp_path), "--quick")
    assert result.exit_code == 0
    assert calls[-1] == ["--out", str(tmp_path), "--quick"]


@pytest.mark.parametrize("command", ["plan", "batch", "ik", "fk", "serve", "bench"])
def test_every_command_has_help(command: str) -> None:
    result = run(command, "--help")
    assert result.exit_code == 0 and "Usage: " in result.output


def test_the_cli_imports_no_numpy_at_its_top() -> None:
    """A solver process of batch, spawned from the console script, imports this module before
    its initializer pins the BLAS threads (api.plan.pool): numpy must not come with it."""
    code = "import sys, api.cli; print(sorted({'numpy', 'planner'} & set(sys.modules)))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.strip() == "[]", result.stderr


def test_the_console_script_is_declared() -> None:
    project = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]
    assert project["scripts"]["spm-planner"] == "api.cli:main"


def test_the_one_shot_jit_switch_is_the_planners() -> None:
    """api.cli.one_shot names numba's switch itself (setting it must import no planner)."""
    from api.cli.one_shot import NO_JIT
    from planner.jit import NO_JIT as planners

    assert NO_JIT == planners == "NUMBA_DISABLE_JIT"


def test_a_plan_inside_another_program_freezes_nothing(tmp_path: Path) -> None:
    """Called as ``cli`` (not the console script), a plan leaves the collector as it was: no
    object moved to its permanent generation (which would keep any cyclic garbage for good)."""
    import gc

    request = tmp_path / "request.json"
    request.write_text(json.dumps(EQ29))
    before = gc.get_freeze_count()
    assert run("plan", str(request)).exit_code == 0
    assert gc.get_freeze_count() == before and gc.isenabled()
