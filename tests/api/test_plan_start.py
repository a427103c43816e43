"""``POST /v1/plan`` from a moving start: the motion begins at the measured actuator state
(first sample = start to 1e-9 rad and 1e-6 rad/s, in rad and in deg), the start state of a
plan the service returned is planned on from, and a start the path cannot take is a 422 naming
``start.velocity`` with the largest speed it can take.

The starts are states of plans made with SOURCE of the limits: a time-optimal plan rides the
boundary of what its own path allows, and the new path through the targets ahead is not that
path, so a state on the old boundary can be just too fast for the new one (benchmarks.fuzz's
docstring has the measured rates); with room, the path methods take it."""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from api.main import create_app
from api.settings import Settings
from tests.conftest import TestClient

LIMITS = {"torque": [2.5, 2.5], "velocity": [2.0, 2.0]}
SOURCE = 0.9  # of the limits, for the plans the starts are taken from
ROOM = {name: [SOURCE * v for v in values] for name, values in LIMITS.items()}
WAYPOINTS = [[0.15, -0.12], [0.0, 0.05], [-0.15, 0.1]]  # [rad]
POSITION_TOL = 1e-9  # [rad] the first sample against the start
RATE_TOL = 1e-6  # [rad/s]


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(warm_up=False))) as test_client:
        yield test_client


def planned(client: TestClient, request: dict[str, Any]) -> dict[str, Any]:
    response = client.post("/v1/plan", json=request)
    assert response.status_code == 200, response.text
    body: dict[str, Any] = response.json()
    return body


def state_at(body: dict[str, Any], k: int) -> dict[str, list[float]]:
    a = body["actuators"]
    return {name: a[name][k] for name in ("position", "velocity", "acceleration")}


@pytest.mark.parametrize("method", ["toppra", "socp"])
@pytest.mark.parametrize("share", [0.3, 0.6])
def test_a_replan_starts_at_the_measured_state(
    client: TestClient, method: str, share: float
) -> None:
    first = planned(client, {"waypoints": WAYPOINTS, "limits": ROOM, "sample_period": 0.01})
    k = int(share * (len(first["time"]) - 1))
    start = state_at(first, k)
    ahead = [
        w for w, t in zip(WAYPOINTS, first["waypoint_times"], strict=True) if t > first["time"][k]
    ]
    again = planned(
        client,
        {"waypoints": ahead, "start": start, "limits": LIMITS, "method": method,
         "sample_period": 0.01},
    )  # fmt: skip
    a = again["actuators"]
    assert np.abs(np.subtract(a["position"][0], start["position"])).max() <= POSITION_TOL
    assert np.abs(np.subtract(a["velocity"][0], start["velocity"])).max() <= RATE_TOL
    assert again["verification"]["ok"]
    # the targets are reached, the first at a waypoint time after the start's
    np.testing.assert_allclose(again["platform"]["orientation"][-1], ahead[-1], atol=1e-9)
    assert again["waypoint_times"][0] == 0.0 and len(again["waypoint_times"]) == len(ahead) + 1


def test_the_start_is_in_the_request_unit(client: TestClient) -> None:
    first = planned(client, {"waypoints": WAYPOINTS, "limits": ROOM, "sample_period": 0.01})
    start = state_at(first, 20)
    in_deg = {name: np.degrees(v).tolist() for name, v in start.items()}
    limits = {"torque": LIMITS["torque"], "velocity": np.degrees(LIMITS["velocity"]).tolist()}
    body = planned(
        client,
        {"waypoints": np.degrees(WAYPOINTS[2:]).tolist(), "start": in_deg, "limits": limits,
         "angle_unit": "deg", "sample_period": 0.01},
    )  # fmt: skip
    a = body["actuators"]
    assert np.abs(np.subtract(a["position"][0], in_deg["position"])).max() <= 1e-7
    assert np.abs(np.subtract(a["velocity"][0], in_deg["velocity"])).max() <= np.degrees(RATE_TOL)


def test_a_start_too_fast_for_the_path_names_start_velocity(client: TestClient) -> None:
    first = planned(client, {"waypoints": WAYPOINTS, "limits": LIMITS, "sample_period": 0.01})
    start = state_at(first, len(first["time"]) // 2)
    start["velocity"] = (3.0 * np.asarray(start["velocity"])).tolist()
    response = client.post(
        "/v1/plan", json={"waypoints": WAYPOINTS[2:], "start": start, "limits": LIMITS}
    )
    assert response.status_code == 422
    problem = response.json()
    assert problem["field"] == "start.velocity"
    most = float(re.search(r"can take at most ([0-9.e+-]+) rad/s", problem["detail"]).group(1))
    speed = float(re.search(r"start pose at ([0-9.e+-]+) rad/s", problem["detail"]).group(1))
    assert 0.0 < most < speed
    # at the speed named, the same direction is planned (the largest speed is a real bound)
    slower = (np.asarray(start["velocity"]) * (0.999 * most / speed)).tolist()
    planned(client, {"waypoints": WAYPOINTS[2:], "start": {**start, "velocity": slower},
                     "limits": LIMITS})  # fmt: skip


@pytest.mark.parametrize(
    ("start", "field"),
    [
        ({"velocity": [0.0, 0.0]}, "/start/position"),
        ({"position": [0.0]}, "/start/position/1"),
        ({"position": [0.0, 0.0], "speed": 1}, "/start/speed"),
    ],
)
def test_a_malformed_start_is_refused_by_name(
    client: TestClient, start: dict[str, Any], field: str
) -> None:
    response = client.post(
        "/v1/plan", json={"waypoints": WAYPOINTS, "start": start, "limits": LIMITS}
    )
    assert response.status_code == 422
    assert field in [e["pointer"] for e in response.json()["errors"]]


def test_start_and_start_speed_are_one_too_many(client: TestClient) -> None:
    first = planned(client, {"waypoints": WAYPOINTS, "limits": LIMITS, "sample_period": 0.01})
    request = {"waypoints": WAYPOINTS[1:], "start": state_at(first, 5), "start_speed": 0.1,
               "limits": LIMITS}  # fmt: skip
    response = client.post("/v1/plan", json=request)
    assert response.status_code == 422 and response.json()["field"] == "start_speed"


def test_a_start_of_another_assembly_is_refused(client: TestClient) -> None:
    response = client.post(
        "/v1/plan",
        json={"waypoints": WAYPOINTS, "start": {"position": [2.0, -2.0]}, "limits": LIMITS},
    )
    assert response.status_code == 422
    assert response.json()["field"] == "start.position"


def test_a_start_acceleration_over_the_torque_limit_is_planned_braking_it(
    client: TestClient,
) -> None:
    """ruckig from a state of its own plan whose acceleration of actuator 1 is scaled until
    it needs 1.2 times the torque limit: a 200 leaving the start exactly, whose
    stats.braking says why and for how long the torque is excused."""
    from planner import Limits, PlanInput, plan
    from tests.helpers.starts import torque_over_start

    limits = {"torque": [2.5, 2.5], "velocity": [2.0, 2.0], "acceleration": [20.0, 20.0],
              "jerk": [200.0, 200.0]}  # fmt: skip
    source = plan(PlanInput(np.array(WAYPOINTS), Limits(**limits), method="ruckig"))
    t, start = torque_over_start(source, 0, 1.0, 1.2, 2.5)
    ahead = [w for w, wt in zip(WAYPOINTS, source.waypoint_times, strict=True) if wt > t]
    measured = {"position": list(start.position), "velocity": list(start.velocity),
                "acceleration": list(start.acceleration)}  # fmt: skip
    body = planned(
        client,
        {"waypoints": ahead, "start": measured, "limits": limits, "method": "ruckig",
         "sample_period": 0.002},
    )  # fmt: skip
    a = body["actuators"]
    assert np.abs(np.subtract(a["position"][0], start.position)).max() <= POSITION_TOL
    assert np.abs(np.subtract(a["velocity"][0], start.velocity)).max() <= RATE_TOL
    assert np.abs(np.subtract(a["acceleration"][0], start.acceleration)).max() <= RATE_TOL
    braking = body["stats"]["braking"]
    assert "of actuator 1 needs 3 N m, above its 2.5 N m torque limit" in braking["reason"]
    window = braking["torque_durations"][0]
    assert window > 0.0 and braking["torque_durations"][1] == 0.0
    assert body["verification"]["ok"]
    after = np.asarray(body["time"]) >= window
    assert np.all(np.abs(np.asarray(a["torque"])[after]) <= 2.5 * (1 + 1e-6))
    assert abs(a["torque"][0][0]) == pytest.approx(3.0, rel=1e-6)


# A start of benchmarks.fuzz --starts (seed 2031), a state of a plan played slow to meet its
# torques, which leave little room above gravity: its head scale is far below HEAD_MIN_SCALE,
# reached by following the failing heads' bounds (one of them 0.007 at scale 0.04). A head
# search that took a step instead of a long bound-guided one there refused it.
SLOW_PACE_START = {
    "waypoints": [[2.774, 9.317]], "angle_unit": "deg", "method": "ruckig", "model": "paper",
    "path": "linear", "sample_period": 0.001,
    "limits": {"torque": [0.5199377165554436, 0.5394770341680366],
               "velocity": [182.3084285977593, 182.3084285977593],
               "acceleration": [4263.3431950191625, 4263.3431950191625],
               "jerk": [28884.16914259246, 28884.16914259246]},
    "start": {"position": [60.479699733224564, 38.007824284284915],
              "velocity": [7.190156174532812, -0.8137526569554442],
              "acceleration": [-75.78589564741523, -6.212020862233431e-17]},
}  # fmt: skip


def test_a_start_at_a_slow_plans_pace_is_planned_far_below_the_head_scales_floor(
    client: TestClient,
) -> None:
    body = planned(client, SLOW_PACE_START)
    assert body["verification"]["ok"] and body["fallback"] is None
    assert body["stats"]["head_scale"] < 0.01 and body["stats"]["start_strategy"] == "chain"
    first = state_at(body, 0)
    for name in ("position", "velocity", "acceleration"):
        tol = POSITION_TOL if name == "position" else RATE_TOL
        np.testing.assert_allclose(
            np.radians(first[name]), np.radians(SLOW_PACE_START["start"][name]), atol=tol
        )
