"""``spm-planner replay`` and ``spm-planner mjcf``: the replay's summary is the library's
recipe (docs/simulation.md, "A plan with its drive") computed directly, a plan that keeps its
envelope does not saturate, one that leaves gravity out does (exit 4), a bad request and a
missing mujoco exit 2; the MJCF is the bytes of GET /v1/mechanism/mjcf."""

from __future__ import annotations

import json
import math
import re
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner, Result
from fastapi.testclient import TestClient

from api.cli import EXIT_INVALID, EXIT_SATURATED, cli
from api.cli.replay import NO_MUJOCO
from api.cli.request import plan_job

REPO_ROOT = Path(__file__).resolve().parents[2]
SECTION = "## `replay`, `mjcf`"  # of docs/cli.md
# A 4.2 deg ruckig move of 0.21 s with a drive (a 1e-4 kg m^2 rotor behind a 22:1 gearbox), SI
REQUEST: dict[str, Any] = {
    "waypoints": np.radians([[2.0, -2.0], [-1.0, 1.0]]).tolist(),
    "method": "ruckig",
    "limits": {
        "torque": [5.0, 5.0],
        "velocity": [2.0, 2.0],
        "acceleration": [20.0, 20.0],
        "jerk": [400.0, 400.0],
    },
    "drive": {"inertia": 0.05, "viscous": 0.5, "coulomb": 0.2},
}
ENVELOPE = [[0.0, 5.0], [1.0, 4.5], [2.0, 3.0]]  # [rad/s, N m] 5 N m at rest, 3 at 2 rad/s
TRACKING = 1e-5  # [rad] the feedforward with the drive tracks within this (2.5e-6 measured)
LEFT_OUT = 100.0  # [-] leaving the drive out tracks at least this many times worse (2,300)


def run(*args: str) -> Result:
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def request_file(tmp_path: Path, **changes: Any) -> Path:
    path = tmp_path / "request.json"
    path.write_text(json.dumps({**REQUEST, **changes}))
    return path


def test_the_summary_is_the_librarys_replay(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    from planner.mujoco.actuators import plan_options, saturation
    from planner.mujoco.replay import reference, track, without_drive
    from planner.mujoco.simulation import Simulation
    from planner.planning import plan

    path = request_file(tmp_path)
    result = run("replay", str(path), "--json")
    assert result.exit_code == 0, result.stderr
    body = json.loads(result.stdout)

    inp = plan_job(path.read_bytes(), None).input  # the recipe, step by step
    options = plan_options(inp)
    sim = Simulation(inp.mech, inp.mode, options)
    trajectory = plan(inp)
    ref = reference(trajectory, options.timestep)
    fed = track(sim, ref, drive=inp.drive)
    left_out = track(sim, without_drive(ref, inp.drive))
    sat = saturation(fed.torque, fed.theta_dot, options)
    error, left = np.abs(fed.theta - ref.theta), np.abs(left_out.theta - ref.theta)

    assert body["method"] == "ruckig" and body["duration"] == trajectory.duration
    assert body["steps"] == len(ref.time) - 1 == 207 and body["timestep"] == 1e-3
    for i, row in enumerate(body["actuators"]):
        assert row["max_error"] == error[:, i].max()
        # the same sum in another order (numpy's pairwise sum of a column): the last bit
        assert row["rms_error"] == pytest.approx(math.sqrt(np.mean(error[:, i] ** 2)), rel=1e-12)
        assert row["drive_left_out_max_error"] == left[:, i].max()
        assert row["drive_left_out_rms_error"] == pytest.approx(
            math.sqrt(np.mean(left[:, i] ** 2)), rel=1e-12
        )
        assert row["peak_torque"] == np.abs(fed.torque[:, i]).max()
        assert row["peak_ratio"] == sat.max_ratio[i] == row["peak_torque"] / 5.0
        assert row["saturated_steps"] == 0 and row["force_range"] == 5.0
        assert row["max_error"] < TRACKING
        assert row["drive_left_out_max_error"] > LEFT_OUT * row["max_error"]
        assert 0.95 < row["peak_ratio"] < 1.0  # time-optimal: close to the limit, not past it
    assert body["max_orientation_error"] == fed.orientation_error.max()
    assert body["drive_left_out_max_orientation_error"] == left_out.orientation_error.max()
    assert body["saturated_steps"] == 0 and body["angle_unit"] == "rad"


def test_a_plan_that_keeps_its_envelope_does_not_saturate(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    envelope = json.dumps(ENVELOPE)
    path = request_file(tmp_path, limits={**REQUEST["limits"], "torque": [6.0, 6.0]})
    out = tmp_path / "replay.json"
    result = run("replay", str(path), "--torque-speed", envelope, "-o", str(out))
    assert result.exit_code == 0, result.stderr
    body = json.loads(out.read_text())
    for row in body["actuators"]:
        assert row["force_range"] == 5.0  # the envelope's peak, below the 6 N m limit
        assert row["saturated_steps"] == 0 and row["peak_ratio"] < 1.0
        assert row["max_error"] < TRACKING
    text = run("replay", str(path), "--torque-speed", envelope)
    assert text.exit_code == 0 and text.stdout.endswith("no step saturates\n")
    assert text.stdout.startswith("ruckig plan of ")


def test_a_plan_without_gravity_saturates_and_exits_4(tmp_path: Path) -> None:
    """The plan leaves gravity out, MuJoCo does not: the PD asks more than the force range
    where the plan is at its limit."""
    pytest.importorskip("mujoco")
    path = request_file(tmp_path, gravity=False)
    result = run("replay", str(path), "--json")
    assert result.exit_code == EXIT_SATURATED == 4
    body = json.loads(result.stdout)
    assert body["saturated_steps"] == sum(r["saturated_steps"] for r in body["actuators"]) > 0
    assert max(r["peak_ratio"] for r in body["actuators"]) > 1.0


def test_degrees_report_the_errors_in_both_units(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    deg = {**REQUEST, "waypoints": [[2.0, -2.0], [-1.0, 1.0]], "angle_unit": "deg"}
    deg["limits"] = {k: [math.degrees(v) for v in vs] for k, vs in REQUEST["limits"].items()}
    deg["limits"]["torque"] = REQUEST["limits"]["torque"]
    path = tmp_path / "deg.json"
    path.write_text(json.dumps(deg))
    body = json.loads(run("replay", str(path), "--json").stdout)
    assert body["angle_unit"] == "deg"
    for row in body["actuators"]:
        assert row["max_error_deg"] == math.degrees(row["max_error"])
        assert row["drive_left_out_rms_error_deg"] == math.degrees(row["drive_left_out_rms_error"])
    assert "max [deg]" in run("replay", str(path)).stdout


def test_a_bad_request_exits_2_naming_the_field(tmp_path: Path) -> None:
    path = request_file(tmp_path, drive={"coulomb": [5.5, 0.2]})
    result = run("replay", str(path))
    assert result.exit_code == EXIT_INVALID == 2
    problem = json.loads(result.stderr)
    assert problem["field"] == "drive.coulomb" and problem["index"] == 0


def test_without_mujoco_it_says_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    result = run("replay", str(request_file(tmp_path)))
    assert result.exit_code == EXIT_INVALID
    assert result.stderr.strip() == NO_MUJOCO and "pip install -e '.[sim]'" in NO_MUJOCO


def test_mjcf_is_the_routes_bytes(client: TestClient, tmp_path: Path) -> None:
    assert run("mjcf").stdout_bytes == client.get("/v1/mechanism/mjcf").content
    params: dict[str, Any] = {
        "angle_unit": "deg",
        "alpha1": 35.0,
        "mass": 8.0,
        "working_mode": "negative",
        "inertia": [0.05],
        "viscous": [0.5, 0.4],
        "coulomb": [0.2],
        "torque": [5.0, 4.0],
    }
    expected = client.get("/v1/mechanism/mjcf", params=params)
    assert expected.status_code == 200
    out = tmp_path / "spm.xml"
    flags = ["--deg", "--mechanism", '{"alpha1": 35, "mass": 8}', "--working-mode", "negative"]
    flags += ["--inertia", "0.05", "--viscous", "0.5,0.4", "--coulomb", "0.2"]
    result = run("mjcf", *flags, "--torque", "5,4", "-o", str(out))
    assert result.exit_code == 0, result.stderr
    assert out.read_bytes() == expected.content
    assert b"armature" in expected.content and b"forcerange" in expected.content


def test_mjcf_refuses_what_the_route_refuses(client: TestClient) -> None:
    refused = run("mjcf", "--torque", "-1")
    assert refused.exit_code == EXIT_INVALID
    route = client.get("/v1/mechanism/mjcf", params={"torque": -1})
    assert route.status_code == 422
    assert json.loads(refused.stderr) == route.json()


def cli_md_blocks() -> list[tuple[str, str]]:
    """The (language, text) blocks of docs/cli.md's replay and mjcf section."""
    page = (REPO_ROOT / "docs" / "cli.md").read_text()
    section = page.split(SECTION, 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```(\w+)\n(.*?)```", section, flags=re.S)


def test_cli_md_shows_what_replay_prints(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("mujoco")
    (sh, command), (text, printed) = cli_md_blocks()[:2]  # the command, then what it prints
    assert (sh, text) == ("sh", "text")
    monkeypatch.chdir(REPO_ROOT)
    result = run(*shlex.split(command)[1:])
    assert result.exit_code == 0, result.stderr
    assert result.stdout == printed, "docs/cli.md shows another replay summary: paste its output"


def test_cli_md_mjcf_and_curl_write_the_same_file(
    client: TestClient, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    block = next(text for lang, text in cli_md_blocks() if lang == "sh" and "mjcf" in text)
    mjcf_line, curl_line = block.splitlines()
    monkeypatch.chdir(tmp_path)
    result = run(*shlex.split(mjcf_line)[1:])
    assert result.exit_code == 0, result.stderr
    url = shlex.split(curl_line)[2]
    route = client.get(url.removeprefix("http://127.0.0.1:8000"))
    assert route.status_code == 200
    assert (tmp_path / "spm_2dof.xml").read_bytes() == route.content
