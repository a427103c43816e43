"""POST /v1/sense and GET /v1/mechanism/mjcf: units, errors, the documented example, and a
moment applied in MuJoCo recovered through the service."""

from __future__ import annotations

import json
import math
import re
import shlex

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient

from planner import differential_kinematics
from planner.model.kinematics import actuator_rates
from planner.mujoco.mjcf import mjcf
from tests.conftest import REPO_ROOT

DOC = REPO_ROOT / "docs" / "simulation.md"
DOC_RTOL = 1e-6  # the doc shows 10 significant digits
DOC_ATOL = 1e-9
MOMENT_TOL = 1e-3  # [N m] how close the moment recovered in simulation must come
BLOCK = re.compile(r"```(\w*)\n(.*?)```", re.DOTALL)


def _state(deg: list[list[float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    phi = np.radians(deg)
    state = differential_kinematics(phi)
    theta_dot, theta_ddot = actuator_rates(state, np.full_like(phi, 0.3), np.full_like(phi, -2.0))
    return state.theta, theta_dot, theta_ddot


def test_sense_in_degrees_equals_sense_in_radians(client: TestClient) -> None:
    theta, theta_dot, theta_ddot = _state([[5.0, -3.0], [-8.0, 10.0]])
    torques = [[1.0, -2.0], [0.5, 0.25]]
    rad = client.post(
        "/v1/sense",
        json={
            "actuators": theta.tolist(), "rates": theta_dot.tolist(),
            "accelerations": theta_ddot.tolist(), "torques": torques,
        },
    )  # fmt: skip
    deg = client.post(
        "/v1/sense",
        json={
            "angle_unit": "deg", "actuators": np.degrees(theta).tolist(),
            "rates": np.degrees(theta_dot).tolist(),
            "accelerations": np.degrees(theta_ddot).tolist(), "torques": torques,
        },
    )  # fmt: skip
    assert rad.status_code == deg.status_code == 200
    r, d = rad.json(), deg.json()
    assert np.radians(d["orientations"]) == pytest.approx(np.radians([[5.0, -3.0], [-8.0, 10.0]]))
    assert np.radians(d["orientations"]) == pytest.approx(np.array(r["orientations"]), abs=1e-12)
    assert np.array(r["euler_rates"]) == pytest.approx(np.full((2, 2), 0.3), abs=1e-10)
    for key in ("angular_velocity_body", "angular_velocity_base", "euler_accelerations"):
        assert np.radians(d[key]) == pytest.approx(np.array(r[key]), abs=1e-9)
    for key in ("external_moment_platform", "external_moment_base", "model_torque"):
        assert np.array(d[key]) == pytest.approx(np.array(r[key]), abs=1e-9)


def test_sense_without_torques_has_no_moment(client: TestClient) -> None:
    theta, theta_dot, _ = _state([[0.0, 0.0]])
    body = client.post("/v1/sense", json={"actuators": theta.tolist(), "rates": theta_dot.tolist()})
    assert body.status_code == 200
    out = body.json()
    assert out["external_moment_base"] is None and out["euler_accelerations"] is None
    assert out["condition_number"][0] == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize(
    ("extra", "field", "index"),
    [
        ({"torques": [[0.0, 0.0]]}, "accelerations", None),
        ({"rates": [[0.0, 0.0], [0.0, 0.0]]}, "rates", 1),
        ({"actuators": [[0.98, 0.98], [-2.0, -2.0]], "rates": [[0, 0], [0, 0]]}, "actuators", 1),
        ({"accelerations": [[0.0, 2e5]]}, "accelerations", 0),
        ({"accelerations": [[0.0, 0.0]], "torques": [[0.0, 2e4]]}, "torques", 0),
        ({"working_mode": "negative"}, "actuators", 0),
    ],
)
def test_bad_input_is_a_problem_naming_field_and_index(
    client: TestClient, extra: dict[str, object], field: str, index: int | None
) -> None:
    body = {"actuators": [[0.98, 0.98]], "rates": [[0.0, 0.0]], **extra}
    response = client.post("/v1/sense", json=body)
    assert response.status_code == 422
    assert response.headers["content-type"].startswith("application/problem+json")
    problem = response.json()
    assert problem["field"] == field and problem["index"] == index


def test_mjcf_export_is_the_library_text_and_mujoco_loads_it(client: TestClient) -> None:
    response = client.get(
        "/v1/mechanism/mjcf", params={"angle_unit": "deg", "alpha1": 30.0, "mass": 5.0}
    )
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("application/xml")
    from planner import Mechanism

    mech = Mechanism(alpha1=math.radians(30.0), mass=5.0)
    assert response.text == mjcf(mech)
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(response.text)
    assert model.body("platform").mass[0] == pytest.approx(5.0)
    bad = client.get("/v1/mechanism/mjcf", params={"link_mass": -1})
    assert bad.status_code == 422 and bad.json()["field"] == "link_mass"


def test_mjcf_export_carries_the_plans_drive_and_torque_limit(client: TestClient) -> None:
    from planner import Limits, PlanInput
    from planner.model.drive import Drive
    from planner.mujoco.actuators import plan_options

    drive = Drive(inertia=(0.01, 0.02), viscous=0.5, coulomb=(0.2, 0.1))
    inp = PlanInput(
        math.radians(1.0) * np.array([[5.0, -5.0], [-5.0, 5.0]]),
        Limits((5.0, 6.0), (2.0, 2.0)),
        drive=drive,
    )
    params = {"inertia": [0.01, 0.02], "viscous": 0.5, "coulomb": [0.2, 0.1], "torque": [5, 6]}
    response = client.get("/v1/mechanism/mjcf", params=params)
    assert response.status_code == 200
    assert response.text == mjcf(options=plan_options(inp))
    for params, field, index in (
        ({"coulomb": [0.1, 0.2, 0.3]}, "coulomb", None),
        ({"torque": [5.0, 0.0]}, "torque", 1),
        ({"inertia": -1.0}, "inertia", 0),
    ):
        bad = client.get("/v1/mechanism/mjcf", params=params)
        assert bad.status_code == 422
        assert (bad.json()["field"], bad.json()["index"]) == (field, index)


def _doc_examples() -> list[tuple[str, object]]:
    blocks = BLOCK.findall(DOC.read_text())
    found = []
    for k, (lang, text) in enumerate(blocks[:-1]):
        if lang == "sh" and text.lstrip().startswith("curl ") and " -d " in text:
            assert blocks[k + 1][0] == "json", f"the example {text!r} has no json block after it"
            found.append((text, json.loads(blocks[k + 1][1])))
    return found


def _close(got: object, want: object) -> bool:
    if isinstance(want, dict):
        return (
            isinstance(got, dict)
            and set(got) == set(want)
            and all(_close(got[k], want[k]) for k in want)
        )
    if isinstance(want, list):
        return (
            isinstance(got, list)
            and len(got) == len(want)
            and all(_close(g, w) for g, w in zip(got, want, strict=True))
        )
    if isinstance(want, float | int) and not isinstance(want, bool):
        return isinstance(got, float | int) and math.isclose(
            got, want, rel_tol=DOC_RTOL, abs_tol=DOC_ATOL
        )
    return got == want


def test_the_documented_sense_example_answers_as_shown(live_server: str) -> None:
    examples = _doc_examples()
    assert examples, "docs/simulation.md shows no POST example"
    for command, expected in examples:
        words = shlex.split(command.replace("\\\n", " "))
        url = next(w for w in words if w.startswith("http://"))
        data = words[words.index("-d") + 1]
        path = url.split("8000", 1)[1]
        response = httpx.post(
            live_server + path, content=data, headers={"Content-Type": "application/json"}
        )
        assert response.status_code == 200, response.text
        assert _close(response.json(), expected), (command, response.json())


def test_a_moment_applied_in_mujoco_is_recovered_by_the_service(client: TestClient) -> None:
    pytest.importorskip("mujoco")
    from planner.model.sensing import joint_axes
    from planner.mujoco.replay import motion_reference, track
    from planner.mujoco.simulation import Simulation
    from planner.paper_motions import eq30

    sim = Simulation()
    moment = np.array([0.8, -1.5, 0.6])  # [N m] constant, in base coordinates
    run = track(sim, motion_reference(eq30, 0.5, sim.options.timestep), moment=moment)
    rows = slice(0, len(run.time) - 1, 5)  # the last row repeats the torque before it
    response = client.post(
        "/v1/sense",
        json={
            "actuators": run.theta[rows].tolist(), "rates": run.theta_dot[rows].tolist(),
            "accelerations": run.theta_ddot[rows].tolist(), "torques": run.torque[rows].tolist(),
        },
    )  # fmt: skip
    assert response.status_code == 200
    out = response.json()
    e = joint_axes(np.array(out["orientations"]))
    seen = np.einsum("nij,nkj,k->ni", e, e, moment)
    error = np.abs(np.array(out["external_moment_base"]) - seen).max()
    assert error < MOMENT_TOL / 10
    assert np.linalg.norm(seen, axis=1).min() > 1.0  # a real moment, not a trivial zero
