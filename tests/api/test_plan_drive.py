"""POST /v1/plan with a drive and duty-cycle options, and the CLI's same options."""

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
from planner.model.drive import Drive
from planner.paper_motions import EQ29_WAYPOINTS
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
