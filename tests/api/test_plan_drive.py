"""POST /v1/plan with a drive, duty-cycle options and payload ranges, and the CLI's same
options."""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from api.cli import cli
from api.main import create_app
from api.problems import PROBLEM_MEDIA_TYPE, TYPE_PREFIX
from api.settings import Settings
from planner.duty import Duty
from planner.model.drive import Drive
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.planning import plan
from planner.problem import PlanInput
from planner.trajectory import Limits

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

LIMITS = Limits((2.5, 2.5), (2.0, 2.0))
BODY: dict[str, Any] = {
    "waypoints": EQ29_WAYPOINTS.tolist(),
    "limits": {"torque": [2.5, 2.5], "velocity": [2.0, 2.0]},
    "sample_period": 0.01,
}
DRIVE_JSON = {"inertia": 0.01, "viscous": [0.1, 0.2], "coulomb": 0.05}
DRIVE = Drive(inertia=(0.01, 0.01), viscous=(0.1, 0.2), coulomb=(0.05, 0.05))


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=1))) as test_client:
        yield test_client


def refused(response: Any, field: str, index: int | None) -> dict[str, Any]:
    assert response.status_code == 422, response.text
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    problem: dict[str, Any] = response.json()
    assert problem["type"] == TYPE_PREFIX + "invalid-input", problem
    assert (problem["field"], problem["index"]) == (field, index), problem
    return problem


def test_a_drive_is_in_the_returned_torque(client: TestClient) -> None:
    response = client.post("/v1/plan", json={**BODY, "drive": DRIVE_JSON})
    assert response.status_code == 200, response.text
    got = response.json()
    library = plan(PlanInput(EQ29_WAYPOINTS, LIMITS, drive=DRIVE, sample_period=0.01))
    assert library.samples is not None
    assert got["duration"] == pytest.approx(library.duration, rel=1e-12)
    np.testing.assert_allclose(got["actuators"]["torque"], library.samples.torque, atol=1e-12)
    without = client.post("/v1/plan", json=BODY).json()
    assert got["duration"] > without["duration"] * 1.01
    assert got["verification"]["ok"] and max(got["verification"]["max_torque_ratio"]) <= 1 + 1e-6


@pytest.mark.parametrize(
    ("drive", "field", "index"),
    [
        ({"inertia": [0.01, -1]}, "drive.inertia", 1),
        ({"viscous": "0.1"}, "drive.viscous", None),
        ({"coulomb": [3, 0]}, "drive.coulomb", 0),
        ({"friction": 1}, "drive.friction", None),
    ],
)
def test_bad_drives_name_the_field(
    client: TestClient, drive: dict[str, Any], field: str, index: int | None
) -> None:
    refused(client.post("/v1/plan", json={**BODY, "drive": drive}), field, index)


def test_the_cli_takes_the_same_drive(tmp_path: Path, client: TestClient) -> None:
    request = tmp_path / "eq29.json"
    request.write_text(json.dumps(BODY))
    result = CliRunner().invoke(
        cli, ["plan", str(request), "--drive", json.dumps(DRIVE_JSON)], catch_exceptions=False
    )
    assert result.exit_code == 0, result.output
    served = client.post("/v1/plan", json={**BODY, "drive": DRIVE_JSON}).json()
    assert json.loads(result.stdout_bytes)["actuators"] == served["actuators"]


def test_rms_torque_is_always_reported_and_its_limit_holds(client: TestClient) -> None:
    free = client.post("/v1/plan", json={**BODY, "duty": {"dwell": 0.5}}).json()
    library = plan(PlanInput(EQ29_WAYPOINTS, LIMITS, duty=Duty(0.5), sample_period=0.01))
    np.testing.assert_allclose(free["stats"]["rms_torque"], library.stats["rms_torque"], rtol=1e-12)
    rms = [0.8 * v for v in free["stats"]["rms_torque"]]
    limits = {**BODY["limits"], "rms_torque": rms}
    limited = client.post("/v1/plan", json={**BODY, "limits": limits, "duty": {"dwell": 0.5}})
    assert limited.status_code == 200, limited.text
    got = limited.json()
    assert all(g <= r * (1 + 1e-6) for g, r in zip(got["stats"]["rms_torque"], rms, strict=True))
    assert got["duration"] > free["duration"] * 1.05 and got["stats"]["rms_slowdown"] > 1.05
    without_dwell = client.post("/v1/plan", json=BODY).json()["stats"]["rms_torque"]
    assert without_dwell != free["stats"]["rms_torque"]


def test_an_unreachable_rms_limit_is_a_422_naming_it(client: TestClient) -> None:
    limits = {**BODY["limits"], "rms_torque": [0.05, 0.05]}
    response = client.post(
        "/v1/plan", json={**BODY, "waypoints": EQ30_WAYPOINTS.tolist(), "limits": limits,
                          "duty": {"dwell": 10}}
    )  # fmt: skip
    assert response.status_code == 422, response.text
    problem = response.json()
    assert problem["type"] == TYPE_PREFIX + "infeasible"
    assert problem["field"] == "limits.rms_torque" and problem["index"] in (0, 1)
    assert "the smallest a uniform slow-down" in problem["detail"]
    refused(client.post("/v1/plan", json={**BODY, "duty": {"dwell": -1}}), "duty.dwell", None)
    bad = {**BODY["limits"], "rms_torque": [1.0, 0]}
    refused(client.post("/v1/plan", json={**BODY, "limits": bad}), "limits.rms_torque", 1)


def test_the_cli_takes_the_same_rms_options(tmp_path: Path, client: TestClient) -> None:
    request = tmp_path / "eq29.json"
    request.write_text(json.dumps(BODY))
    result = CliRunner().invoke(
        cli, ["plan", str(request), "--rms-torque", "1.2,1.2", "--dwell", "0.5"],
        catch_exceptions=False,
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    limits = {**BODY["limits"], "rms_torque": [1.2, 1.2]}
    served = client.post("/v1/plan", json={**BODY, "limits": limits, "duty": {"dwell": 0.5}})
    assert json.loads(result.stdout_bytes)["actuators"] == served.json()["actuators"]


RANGED = {"alpha1": 35, "alpha2": 40, "beta": 45, "mass": [8, 11], "cog_height": [0, 0.06]}


def test_a_payload_range_is_verified_over_its_box_and_names_its_worst(
    tmp_path: Path, client: TestClient
) -> None:
    body = {
        "waypoints": [[20, -10], [-10, 12]],
        "angle_unit": "deg",
        "limits": {"torque": [6, 6], "velocity": [171.9, 171.9]},
        "sample_period": 0.01,
        "mechanism": RANGED,
    }
    response = client.post("/v1/plan", json=body)
    assert response.status_code == 200, response.text
    got = response.json()
    named = got["verification"]["worst_payload"]
    assert len(named) == 2 and all(8 <= p["mass"] <= 11 for p in named)
    assert max(got["verification"]["max_torque_ratio"]) <= 1 + 1e-6
    single = {**RANGED, "mass": 11, "cog_height": 0.06}  # the upper corner, as numbers
    alone = client.post("/v1/plan", json={**body, "mechanism": single}).json()
    assert "worst_payload" not in alone["verification"]
    request = tmp_path / "ranged.json"
    request.write_text(json.dumps({**body, "mechanism": {**RANGED, "mass": 9}}))
    cli_body = CliRunner().invoke(
        cli, ["plan", str(request), "--mechanism", json.dumps(RANGED)], catch_exceptions=False
    )
    assert cli_body.exit_code == 0, cli_body.output
    assert json.loads(cli_body.stdout_bytes)["verification"] == got["verification"]
    ranged = {**RANGED, "mass": [11, 8]}
    refused(client.post("/v1/plan", json={**body, "mechanism": ranged}), "mechanism.mass", None)
    ranged = {**RANGED, "cog_height": [0, -1]}
    refused(client.post("/v1/plan", json={**body, "mechanism": ranged}), "mechanism.cog_height", 1)
    ik = client.post("/v1/ik", json={"orientations": [[0, 0]], "mechanism": {"mass": [1, 2]}})
    refused(ik, "mechanism.mass", None)  # a range is a plan's alone


def test_an_rms_limit_holds_over_a_payload_range(client: TestClient) -> None:
    body = {
        "waypoints": [[20, -10], [-10, 12]],
        "angle_unit": "deg",
        "limits": {"torque": [6, 6], "velocity": [171.9, 171.9]},
        "mechanism": RANGED,
        "duty": {"dwell": 0.3},
    }
    free = client.post("/v1/plan", json=body).json()
    rms = [0.9 * v for v in free["stats"]["rms_torque"]]
    assert [set(p) for p in free["stats"]["rms_worst_payload"]] == [
        {"mass", "radius", "cog_height"}
    ] * 2
    limited = client.post(
        "/v1/plan", json={**body, "limits": {**body["limits"], "rms_torque": rms}}
    )
    assert limited.status_code == 200, limited.text
    got = limited.json()["stats"]
    assert all(g <= r * (1 + 1e-6) for g, r in zip(got["rms_torque"], rms, strict=True))
    assert got["rms_slowdown"] > 1.0
    # the upper corner alone gives no more than the box
    corner = {**RANGED, "mass": 11, "cog_height": 0.06}
    alone = client.post("/v1/plan", json={**body, "mechanism": corner}).json()["stats"]
    assert "rms_worst_payload" not in alone
    assert all(
        a <= b * (1 + 1e-9)
        for a, b in zip(alone["rms_torque"], free["stats"]["rms_torque"], strict=True)
    )
