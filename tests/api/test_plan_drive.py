"""POST /v1/plan with a drive, duty-cycle options, payload ranges and a torque-speed envelope,
and the CLI's same options."""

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
from api.problems import TYPE_PREFIX
from api.settings import Settings
from planner.duty import Duty
from planner.model.drive import Drive
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.planning import plan
from planner.problem import PlanInput
from planner.torque_speed import torque_speed
from planner.trajectory import Limits
from tests.helpers.problems import refused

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
    with TestClient(create_app(Settings(workers=1, warm_up=False))) as test_client:
        yield test_client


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


# -- the torque-speed envelope (limits.torque_speed)

# in deg: flat to 57.3 deg/s (1 rad/s), then falling to 1 N m at 171.9 deg/s (3 rad/s)
CURVE_DEG = [[0.0, 6.0], [57.29577951308232, 5.0], [171.88733853924697, 1.0]]
ENVELOPE_BODY: dict[str, Any] = {
    "waypoints": [[0.0, 0.0], [20.0, -10.0], [30.0, 5.0]],
    "angle_unit": "deg",
    "limits": {"torque": [6.0, 6.0], "velocity": [200.0, 200.0], "torque_speed": CURVE_DEG},
    "sample_period": 0.01,
}


def envelope_body(curve: Any) -> dict[str, Any]:
    return {**ENVELOPE_BODY, "limits": {**ENVELOPE_BODY["limits"], "torque_speed": curve}}


def test_a_plan_keeps_the_envelope_and_names_its_ratio(client: TestClient) -> None:
    response = client.post("/v1/plan", json=ENVELOPE_BODY)
    assert response.status_code == 200, response.text
    got = response.json()
    ratio = got["verification"]["max_envelope_ratio"]
    assert 0.999 < max(ratio) <= 1.0 + 1e-6
    # the returned samples, in deg/s, within the curve given in deg/s
    speed = np.abs(np.array(got["actuators"]["velocity"]))
    torque = np.abs(np.array(got["actuators"]["torque"]))
    curve = np.array(CURVE_DEG)
    allowed = np.interp(speed, curve[:, 0], curve[:, 1], right=0.0)
    assert np.all(torque <= allowed * (1.0 + 1e-6) + 1e-12)
    # the envelope's last speed is the velocity limit (below limits.velocity's 200 deg/s)
    assert speed.max() <= curve[-1, 0] * (1.0 + 1e-6)
    without = client.post(
        "/v1/plan", json={**ENVELOPE_BODY, "limits": {"torque": [6, 6], "velocity": [200, 200]}}
    )
    assert "max_envelope_ratio" not in without.json()["verification"]
    assert got["duration"] > without.json()["duration"] * 1.01


def test_a_pair_of_curves_is_one_per_actuator(client: TestClient) -> None:
    loose = [[0.0, 6.0], [171.88733853924697, 6.0]]  # actuator 2: only the speed limit
    got = client.post("/v1/plan", json=envelope_body([CURVE_DEG, loose])).json()
    both = client.post("/v1/plan", json=ENVELOPE_BODY).json()
    assert got["duration"] < both["duration"]
    assert max(got["verification"]["max_envelope_ratio"]) <= 1.0 + 1e-6


@pytest.mark.parametrize(
    ("curve", "index"),
    [
        ([[10.0, 6.0], [100.0, 3.0]], 0),  # the first speed is not 0
        ([[0.0, 6.0], [100.0, 4.0], [90.0, 3.0]], 2),  # unsorted
        ([[0.0, 6.0], [100.0, 6.5]], 1),  # rising torque
        ([[0.0, 6.0]], 1),  # fewer than 2 points
        ([[0.0, 6.0], [50.0, 3.0], [150.0, 2.0]], 1),  # not concave at point 1
        ([[0.0, 6.0], [50.0, "3"]], 1),  # not a number
        ([[0.0, 6.0], [50.0]], 1),  # not a pair
        ([[0.0, 6.0], [1e9, 3.0]], 1),  # beyond the service's rate limit
        ([CURVE_DEG, [[0.0, 6.0], [50.0, 3.0], [150.0, 2.0]]], 1),  # actuator 2's
        ([], None),
    ],
)
def test_a_bad_curve_is_a_422_naming_the_point(
    client: TestClient, curve: Any, index: int | None
) -> None:
    refused(client.post("/v1/plan", json=envelope_body(curve)), "limits.torque_speed", index)


def test_nan_is_a_422_naming_the_point(client: TestClient) -> None:
    text = json.dumps(envelope_body([[0.0, 6.0], [50.0, 3.0]])).replace("3.0]", "NaN]")
    response = client.post(
        "/v1/plan", content=text.encode(), headers={"content-type": "application/json"}
    )
    assert response.status_code == 422, response.text
    problem = response.json()
    assert problem["field"] == "limits.torque_speed" and problem["index"] in (1, None), problem


def test_the_openapi_description_names_the_field(client: TestClient) -> None:
    schema = client.get("/openapi.json").json()["components"]["schemas"]["PlanLimits"]
    field = schema["properties"]["torque_speed"]
    assert "concave" in field["description"]
    assert torque_speed(CURVE_DEG, np.pi / 180.0).top_speed[0] == pytest.approx(3.0)


def test_the_cli_takes_a_torque_speed_envelope(client: TestClient, tmp_path: Path) -> None:
    request = tmp_path / "request.json"
    plain = {**ENVELOPE_BODY, "limits": {"torque": [6.0, 6.0], "velocity": [200.0, 200.0]}}
    request.write_text(json.dumps(plain))
    result = CliRunner().invoke(
        cli, ["plan", str(request), "--torque-speed", json.dumps(CURVE_DEG)], catch_exceptions=False
    )
    assert result.exit_code == 0, result.output
    served = client.post("/v1/plan", json=ENVELOPE_BODY).json()
    assert json.loads(result.stdout_bytes)["verification"] == served["verification"]
    bad = CliRunner().invoke(cli, ["plan", str(request), "--torque-speed", "[[0, 6], "])
    assert bad.exit_code != 0 and "--torque-speed" in bad.output
