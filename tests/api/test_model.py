"""In-process tests of the model routes: real numbers, deg vs rad, overrides, working modes."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, get_args

import numpy as np
import pytest
from fastapi.testclient import TestClient

from api.limits import MAX_MASS
from api.main import create_app
from api.routes.model import _UNITS
from api.schemas import MechanismOverrides, ModelName
from api.settings import Settings
from planner import (
    MODEL_NAMES,
    Mechanism,
    WorkingMode,
    actuator_torque,
    differential_kinematics,
    inverse_kinematics,
    reachable,
)
from planner.model.mechanism import PARAMETERS

HOME_THETA_DEG = 56.2219139  # theta1 = theta2 at phi = 0 with Table 1 (positive mode) [deg]
HOME_RTOL = 1e-7  # HOME_THETA_DEG is printed to 9 significant digits
ROUND_TRIP_ATOL = 1e-10  # [rad] FK(IK(phi)) - phi, through JSON
SAME_RTOL = 1e-12  # the service and the library compute the same floats, up to unit scaling
FD_STEP = 1e-6  # [rad] central-difference step for the Jacobian check
FD_ATOL = 1e-7  # [-] central differences with FD_STEP are this accurate here
GRID_DEG = np.linspace(-25.0, 25.0, 11)  # [deg] square of candidate poses, kept where reachable


def reachable_grid() -> np.ndarray:
    """Reachable poses (N, 2) [rad] of the GRID_DEG square."""
    grid = np.radians(np.array([(y, x) for y in GRID_DEG for x in GRID_DEG]))
    return grid[reachable(grid)]


def post(client: TestClient, path: str, body: dict[str, Any]) -> dict[str, Any]:
    response = client.post(path, json=body)
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/json"
    result: dict[str, Any] = response.json()
    return result


def test_healthz(client: TestClient) -> None:
    response = client.get("/healthz")
    assert response.status_code == 200
    assert response.json() == {"status": "ok"}


def test_mechanism_reports_table1_units_models_and_limits(client: TestClient) -> None:
    info = client.get("/v1/mechanism").json()
    defaults = Mechanism().as_dict()
    assert {k: v["default"] for k, v in info["parameters"].items()} == defaults
    degrees = {k: v["default_deg"] for k, v in info["parameters"].items()}
    assert degrees["alpha1"] == pytest.approx(25.0, rel=1e-12)
    assert degrees["alpha2"] == pytest.approx(30.0, rel=1e-12)
    assert degrees["beta"] == pytest.approx(36.87, rel=1e-12)
    assert degrees["mass"] is None
    assert info["parameters"]["mass"]["unit"] == "kg"
    assert info["parameters"]["gravity"]["unit"] == "m/s^2"
    assert info["units"]["phi_ddot"] == "rad/s^2"
    assert info["units_deg"]["phi_ddot"] == "deg/s^2"
    assert info["units"]["torque"] == "N m"
    assert info["models"] == list(MODEL_NAMES)
    assert info["default_model"] == "rigid_body"
    assert info["working_modes"] == {
        "positive": {"leg1": 1, "leg2": 1},
        "negative": {"leg1": -1, "leg2": -1},
    }
    assert info["limits"]["max_list_length"] == 10_000
    assert info["limits"]["max_body_bytes"] == Settings().max_body_bytes
    assert info["limits"]["max_abs_angle_deg"] == pytest.approx(360.0)


def test_mechanism_reports_the_configured_body_limit() -> None:
    with TestClient(create_app(Settings(max_body_bytes=12345))) as small:
        assert small.get("/v1/mechanism").json()["limits"]["max_body_bytes"] == 12345


def test_mechanism_reports_the_library_parameter_specs(client: TestClient) -> None:
    reported = client.get("/v1/mechanism").json()["parameters"]
    assert list(reported) == list(PARAMETERS)
    for name, spec in PARAMETERS.items():
        info = reported[name]
        assert (info["unit"], info["description"]) == (spec.unit, spec.description), name
        assert (info["minimum"], info["exclusive_minimum"]) == (spec.lower, spec.lower_exclusive)
        assert info["maximum"] <= spec.upper, name
    assert (reported["alpha1"]["maximum"], reported["alpha1"]["exclusive_maximum"]) == (
        PARAMETERS["alpha1"].upper,
        True,
    )
    # The library leaves the mass unbounded; the service caps it, inclusively.
    assert (reported["mass"]["maximum"], reported["mass"]["exclusive_maximum"]) == (MAX_MASS, False)


def test_schemas_name_what_the_library_has() -> None:
    names = [f.name for f in dataclasses.fields(Mechanism)]
    assert list(MechanismOverrides.model_fields) == names
    assert list(PARAMETERS) == names
    assert {f"mechanism.{n}" for n in names} <= set(_UNITS)
    assert set(get_args(ModelName.__value__)) == set(MODEL_NAMES)


def test_ik_home_pose_in_deg(client: TestClient) -> None:
    result = post(client, "/v1/ik", {"orientations": [[0.0, 0.0]], "angle_unit": "deg"})
    assert result["angle_unit"] == "deg"
    np.testing.assert_allclose(result["actuators"], [[HOME_THETA_DEG] * 2], rtol=HOME_RTOL)


def test_ik_defaults_to_rad(client: TestClient) -> None:
    result = post(client, "/v1/ik", {"orientations": [[0, 0]]})
    assert result["angle_unit"] == "rad"
    np.testing.assert_allclose(
        result["actuators"], [[math.radians(HOME_THETA_DEG)] * 2], rtol=HOME_RTOL
    )


def test_fk_of_home_actuators_is_home(client: TestClient) -> None:
    theta = inverse_kinematics(np.zeros((1, 2)))
    result = post(client, "/v1/fk", {"actuators": theta.tolist()})
    np.testing.assert_allclose(result["orientations"], [[0.0, 0.0]], atol=ROUND_TRIP_ATOL)


@pytest.mark.parametrize("unit", ["rad", "deg"])
def test_ik_fk_round_trip_over_the_workspace(client: TestClient, unit: str) -> None:
    phi = reachable_grid()
    assert len(phi) > 50
    scale = 1.0 if unit == "rad" else math.degrees(1.0)
    theta = post(client, "/v1/ik", {"orientations": (phi * scale).tolist(), "angle_unit": unit})
    back = post(client, "/v1/fk", {"actuators": theta["actuators"], "angle_unit": unit})
    np.testing.assert_allclose(np.array(back["orientations"]) / scale, phi, atol=ROUND_TRIP_ATOL)


def test_ik_matches_library_and_deg_matches_rad(client: TestClient) -> None:
    phi = reachable_grid()
    rad = post(client, "/v1/ik", {"orientations": phi.tolist()})["actuators"]
    deg = post(client, "/v1/ik", {"orientations": np.degrees(phi).tolist(), "angle_unit": "deg"})
    np.testing.assert_allclose(rad, inverse_kinematics(phi), rtol=SAME_RTOL)
    np.testing.assert_allclose(np.radians(deg["actuators"]), rad, rtol=1e-12, atol=1e-15)


def test_negative_working_mode(client: TestClient) -> None:
    body = {"orientations": [[0, 0], [10, 5]], "angle_unit": "deg", "working_mode": "negative"}
    theta = post(client, "/v1/ik", body)["actuators"]
    np.testing.assert_allclose(theta[0], [-HOME_THETA_DEG] * 2, rtol=HOME_RTOL)
    expected = inverse_kinematics(np.radians([[0, 0], [10, 5]]), mode=WorkingMode(-1, -1))
    np.testing.assert_allclose(np.radians(theta), expected, rtol=SAME_RTOL)
    positive = post(client, "/v1/ik", {**body, "working_mode": "positive"})["actuators"]
    assert not np.allclose(theta[1], positive[1])
    back = post(client, "/v1/fk", {"actuators": theta, "angle_unit": "deg"})["orientations"]
    np.testing.assert_allclose(back, [[0, 0], [10, 5]], atol=1e-8)


def test_mechanism_overrides_in_the_request_unit(client: TestClient) -> None:
    mech = Mechanism(alpha1=math.radians(28.0), beta=math.radians(40.0))
    phi = np.radians([[5.0, -3.0], [0.0, 0.0]])
    expected = inverse_kinematics(phi, mech)
    assert not np.allclose(expected, inverse_kinematics(phi))
    in_deg = post(
        client,
        "/v1/ik",
        {
            "orientations": np.degrees(phi).tolist(),
            "angle_unit": "deg",
            "mechanism": {"alpha1": 28.0, "beta": 40.0},
        },
    )
    in_rad = post(
        client,
        "/v1/ik",
        {"orientations": phi.tolist(), "mechanism": {"alpha1": mech.alpha1, "beta": mech.beta}},
    )
    np.testing.assert_allclose(np.radians(in_deg["actuators"]), expected, rtol=1e-12)
    np.testing.assert_allclose(in_rad["actuators"], expected, rtol=SAME_RTOL)


def test_jacobian_at_home_and_against_finite_differences_of_ik(client: TestClient) -> None:
    phi = np.concatenate([np.zeros((1, 2)), reachable_grid()[::7]])
    result = post(client, "/v1/jacobian", {"orientations": phi.tolist()})
    jac = np.array(result["jacobian"])
    assert jac.shape == (len(phi), 2, 2)
    # At home the legs decouple: d theta1 / d phi_x = d theta2 / d phi_y = 0.
    assert jac[0, 0, 1] == pytest.approx(0.0, abs=1e-12)
    assert jac[0, 1, 0] == pytest.approx(0.0, abs=1e-12)
    assert result["condition_number"][0] == pytest.approx(1.0, rel=1e-12)
    # Column j is d theta / d phi_j: central differences of the service's own IK.
    for j in range(2):
        step = np.zeros(2)
        step[j] = FD_STEP
        plus = post(client, "/v1/ik", {"orientations": (phi + step).tolist()})["actuators"]
        minus = post(client, "/v1/ik", {"orientations": (phi - step).tolist()})["actuators"]
        fd = (np.array(plus) - np.array(minus)) / (2 * FD_STEP)
        np.testing.assert_allclose(jac[:, :, j], fd, atol=FD_ATOL)
    np.testing.assert_allclose(jac, differential_kinematics(phi).jacobian, rtol=SAME_RTOL)
    np.testing.assert_allclose(result["condition_number"], np.linalg.cond(jac), rtol=1e-12)


def test_jacobian_is_the_same_in_deg(client: TestClient) -> None:
    phi = reachable_grid()[::5]
    rad = post(client, "/v1/jacobian", {"orientations": phi.tolist()})
    deg = post(
        client, "/v1/jacobian", {"orientations": np.degrees(phi).tolist(), "angle_unit": "deg"}
    )
    np.testing.assert_allclose(deg["jacobian"], rad["jacobian"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(deg["condition_number"], rad["condition_number"], rtol=1e-12)


def motion(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n reachable poses [rad] with seeded rates [rad/s] and accelerations [rad/s^2]."""
    rng = np.random.default_rng(seed)
    phi = reachable_grid()
    phi = phi[rng.choice(len(phi), size=n, replace=False)]
    return phi, rng.uniform(-2.0, 2.0, (n, 2)), rng.uniform(-10.0, 10.0, (n, 2))


@pytest.mark.parametrize("model", MODEL_NAMES)
@pytest.mark.parametrize("gravity", [True, False])
def test_dynamics_matches_library(client: TestClient, model: str, gravity: bool) -> None:
    phi, phi_dot, phi_ddot = motion(20, seed=7)
    body = {
        "model": model,
        "gravity": gravity,
        "phi": phi.tolist(),
        "phi_dot": phi_dot.tolist(),
        "phi_ddot": phi_ddot.tolist(),
    }
    torque = post(client, "/v1/dynamics", body)["torque"]
    expected = actuator_torque(phi, phi_dot, phi_ddot, model=model, gravity=gravity)
    assert np.abs(expected).max() > 0.1  # a real motion, not a trivial zero
    np.testing.assert_allclose(torque, expected, rtol=SAME_RTOL, atol=1e-13)


def test_dynamics_in_deg_matches_rad(client: TestClient) -> None:
    phi, phi_dot, phi_ddot = motion(15, seed=11)
    mech = {"mass": 12.0, "radius": 0.25, "cog_height": 0.04, "gravity": 9.81}
    rad = post(
        client,
        "/v1/dynamics",
        {
            "phi": phi.tolist(),
            "phi_dot": phi_dot.tolist(),
            "phi_ddot": phi_ddot.tolist(),
            "mechanism": mech,
        },
    )
    deg = post(
        client,
        "/v1/dynamics",
        {
            "phi": np.degrees(phi).tolist(),
            "phi_dot": np.degrees(phi_dot).tolist(),
            "phi_ddot": np.degrees(phi_ddot).tolist(),
            "mechanism": mech,
            "angle_unit": "deg",
        },
    )
    expected = actuator_torque(phi, phi_dot, phi_ddot, mech=Mechanism(**mech))
    np.testing.assert_allclose(rad["torque"], expected, rtol=SAME_RTOL, atol=1e-13)
    np.testing.assert_allclose(deg["torque"], expected, rtol=1e-10, atol=1e-12)


def test_dynamics_negative_working_mode_matches_library(client: TestClient) -> None:
    phi, phi_dot, phi_ddot = motion(10, seed=3)
    body = {
        "phi": phi.tolist(),
        "phi_dot": phi_dot.tolist(),
        "phi_ddot": phi_ddot.tolist(),
        "working_mode": "negative",
    }
    torque = post(client, "/v1/dynamics", body)["torque"]
    mode = WorkingMode(-1, -1)
    np.testing.assert_allclose(
        torque, actuator_torque(phi, phi_dot, phi_ddot, mode=mode), rtol=SAME_RTOL, atol=1e-13
    )


def test_dynamics_models_agree_in_the_phi_x_zero_plane(client: TestClient) -> None:
    """docs/model.md's errata: the paper's model is exact for motions with phi_x = 0."""
    body = {
        "angle_unit": "deg",
        "phi": [[10.0, 0.0], [-12.0, 0.0]],
        "phi_dot": [[30.0, 0.0], [-50.0, 0.0]],
        "phi_ddot": [[100.0, 0.0], [200.0, 0.0]],
    }
    paper = post(client, "/v1/dynamics", {**body, "model": "paper"})["torque"]
    rigid = post(client, "/v1/dynamics", {**body, "model": "rigid_body"})["torque"]
    np.testing.assert_allclose(paper, rigid, rtol=1e-10, atol=1e-12)
    assert abs(paper[1][0]) > 1.0  # 1.365 N m on actuator 1


def test_static_platform_without_gravity_needs_no_torque(client: TestClient) -> None:
    body = {"phi": [[0.1, -0.05]], "phi_dot": [[0, 0]], "phi_ddot": [[0, 0]], "gravity": False}
    assert post(client, "/v1/dynamics", body)["torque"] == [[0.0, 0.0]]


def test_list_of_the_maximum_length_is_accepted(client: TestClient) -> None:
    result = post(client, "/v1/ik", {"orientations": [[0, 0]] * 10_000})
    assert len(result["actuators"]) == 10_000
