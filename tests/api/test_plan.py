"""POST /v1/plan in-process: the paper's paths, units, formats, every error, timeouts.

The app runs with its lifespan (a module-wide TestClient), so every plan goes through the
solver processes; results are compared with ``planner.planning.plan`` called here directly.
"""

from __future__ import annotations

import asyncio
import csv
import functools
import io
import json
import math
import re
import struct
from collections.abc import Iterator
from typing import Any, get_args

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient

from api.limits import MAX_SAMPLES, MAX_WAYPOINTS
from api.main import create_app
from api.plan.formats import preferred_output
from api.plan.render import CSV_COLUMNS, csv_header
from api.problems import PROBLEM_MEDIA_TYPE, TYPE_PREFIX
from api.schemas import JointTrajectory, ModelName, PlanResponse
from api.settings import Settings
from planner import MODEL_NAMES, InvalidInput, inverse_kinematics
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.path import PATH_KINDS, make_path
from planner.planning import METHODS, plan
from planner.problem import OBJECTIVES, PlanInput
from planner.trajectory import LIMIT_TOLERANCE, Limits, Trajectory

pytestmark = pytest.mark.slow(seconds=25)  # the longest files first (tests/conftest.py)

TORQUE = 2.5  # [N m] the torque limit of both actuators (the paper's eq. 29 case)
VELOCITY = 2.0  # [rad/s]
LIMITS = Limits((TORQUE, TORQUE), (VELOCITY, VELOCITY))
LIMITS_JSON = {"torque": [TORQUE, TORQUE], "velocity": [VELOCITY, VELOCITY]}
PATHS = {"eq29": EQ29_WAYPOINTS, "eq30": EQ30_WAYPOINTS}
PERIOD = 0.01  # [s] sample period of most tests: small responses
SAME_RTOL = 1e-9  # the service and the library compute the same plan
DEG_RTOL = 1e-9  # a plan in deg equals the one in rad (limits converted and back)
TAG = TYPE_PREFIX


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    """One app, with its lifespan and solver processes, for the whole module."""
    with TestClient(create_app(Settings())) as test_client:
        yield test_client


@functools.cache
def reference(name: str, method: str, objective: str = "time") -> Trajectory:
    """The library's own plan of a paper path under LIMITS."""
    return plan(PlanInput(PATHS[name], LIMITS, method=method, objective=objective))


def body(waypoints: Any = EQ29_WAYPOINTS, **extra: Any) -> dict[str, Any]:
    points = np.asarray(waypoints).tolist() if isinstance(waypoints, np.ndarray) else waypoints
    return {"waypoints": points, "limits": LIMITS_JSON, "sample_period": PERIOD, **extra}


def ok(client: TestClient, request: dict[str, Any]) -> dict[str, Any]:
    response = client.post("/v1/plan", json=request)
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/json"
    result: dict[str, Any] = response.json()
    return result


def problem(response: Any, status: int, field: str | None, kind: str) -> dict[str, Any]:
    """The problem body, after checking status, media type, type, field."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    p: dict[str, Any] = response.json()
    assert p["type"] == TAG + kind, p
    assert p["field"] == field, p
    return p


# -- the contract ------------------------------------------------------------------------------


def test_methods_and_objectives_are_the_library_s(client: TestClient) -> None:
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    props = schemas["PlanRequest"]["properties"]
    # the methods are a component of their own, shared (api.schemas.MethodName)
    assert props["method"]["$ref"] == "#/components/schemas/MethodName"
    assert schemas["MethodName"]["enum"] == list(METHODS)
    every_objective = {o for objectives in OBJECTIVES.values() for o in objectives}
    assert set(props["objective"]["enum"]) == every_objective
    assert len(props["objective"]["enum"]) == len(every_objective)
    assert props["path"]["enum"] == list(PATH_KINDS)
    assert set(get_args(ModelName.__value__)) == set(MODEL_NAMES)
    assert (props["method"]["default"], props["objective"]["default"]) == ("toppra", "time")
    assert (props["model"]["default"], props["path"]["default"]) == ("rigid_body", "spline")
    assert props["sample_period"]["default"] == 0.001


@pytest.mark.parametrize("method", ["toppra", "socp"])
@pytest.mark.parametrize("name", ["eq29", "eq30"])
def test_paper_paths_match_the_library(client: TestClient, name: str, method: str) -> None:
    result = ok(client, body(PATHS[name], method=method))
    PlanResponse.model_validate(result)
    expected = reference(name, method)
    assert (result["method"], result["objective"], result["model"]) == (
        method,
        "time",
        "rigid_body",
    )
    assert result["duration"] == pytest.approx(expected.duration, rel=SAME_RTOL)
    np.testing.assert_allclose(result["waypoint_times"], expected.waypoint_times, rtol=SAME_RTOL)
    check = result["verification"]
    assert check["ok"] is True
    assert max(check["max_torque_ratio"] + check["max_velocity_ratio"]) <= 1 + LIMIT_TOLERANCE
    assert check["max_acceleration_ratio"] is None and check["max_jerk_ratio"] is None
    sample = expected.resample(PERIOD)
    np.testing.assert_allclose(result["time"], sample.time, rtol=SAME_RTOL, atol=1e-12)
    assert result["time"][-1] == pytest.approx(result["duration"], rel=1e-12)
    for got, want in [
        (result["actuators"]["position"], sample.theta),
        (result["actuators"]["velocity"], sample.theta_dot),
        (result["actuators"]["acceleration"], sample.theta_ddot),
        (result["actuators"]["torque"], sample.torque),
        (result["platform"]["orientation"], sample.phi),
        (result["platform"]["velocity"], sample.phi_dot),
        (result["platform"]["acceleration"], sample.phi_ddot),
    ]:
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-7)
    assert result["effort"] == pytest.approx(expected.effort(), rel=1e-7)
    stats = result["stats"]
    assert {"solve_time", "gridpoints", "iterations", "objective_value", "solver_status"} <= set(
        stats
    )
    assert stats["gridpoints"] == expected.stats["gridpoints"]


def test_deg_equals_rad(client: TestClient) -> None:
    rad = ok(client, body(EQ29_WAYPOINTS, limits={**LIMITS_JSON, "acceleration": [40.0, 40.0]}))
    deg_per_rad = math.degrees(1.0)
    deg = ok(
        client,
        body(
            np.degrees(EQ29_WAYPOINTS),
            angle_unit="deg",
            limits={
                "torque": [TORQUE, TORQUE],
                "velocity": [VELOCITY * deg_per_rad] * 2,
                "acceleration": [40.0 * deg_per_rad] * 2,
            },
        ),
    )
    assert deg["angle_unit"] == "deg"
    assert deg["duration"] == pytest.approx(rad["duration"], rel=DEG_RTOL)
    assert deg["effort"] == pytest.approx(rad["effort"], rel=1e-7)
    for group, names in [
        ("actuators", ("position", "velocity", "acceleration")),
        ("platform", ("orientation", "velocity", "acceleration")),
    ]:
        for name in names:
            np.testing.assert_allclose(
                np.radians(deg[group][name]), rad[group][name], rtol=1e-7, atol=1e-9
            )
    np.testing.assert_allclose(deg["actuators"]["torque"], rad["actuators"]["torque"], atol=1e-7)
    assert deg["verification"]["max_acceleration_ratio"] == pytest.approx(
        rad["verification"]["max_acceleration_ratio"], rel=1e-6
    )


def test_socp_objectives_and_linear_path(client: TestClient) -> None:
    waypoints = [[0.0, 0.0], [0.1, -0.1], [0.15, 0.05]]
    peak = ok(
        client,
        body(waypoints, method="socp", objective="peak_torque", duration=1.5, path="linear"),
    )
    assert peak["objective"] == "peak_torque"
    assert peak["duration"] == pytest.approx(1.5, rel=1e-9)
    assert peak["verification"]["ok"] is True
    weighted = ok(client, body(waypoints, method="socp", objective="time_effort", effort_weight=1))
    fastest = ok(client, body(waypoints, method="socp"))
    assert weighted["duration"] >= fastest["duration"]
    assert weighted["effort"] <= fastest["effort"]


def test_default_sample_period_and_gravity_off(client: TestClient) -> None:
    request = {"waypoints": EQ29_WAYPOINTS.tolist(), "limits": LIMITS_JSON, "gravity": False}
    result = ok(client, request)
    assert result["sample_period"] == 0.001
    assert len(result["time"]) == math.floor(result["duration"] / 0.001) + 2
    expected = plan(PlanInput(EQ29_WAYPOINTS, LIMITS, gravity=False))
    assert result["duration"] == pytest.approx(expected.duration, rel=SAME_RTOL)


# -- formats -----------------------------------------------------------------------------------


def test_joint_trajectory_format(client: TestClient) -> None:
    default = ok(client, body(EQ29_WAYPOINTS, angle_unit="rad"))
    message = ok(client, body(EQ29_WAYPOINTS, format="joint_trajectory"))
    JointTrajectory.model_validate(message)
    assert message["joint_names"] == ["actuator1", "actuator2"]
    assert message["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}
    points = message["points"]
    assert len(points) == len(default["time"])
    times = [p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in points]
    np.testing.assert_allclose(times, default["time"], atol=1e-9)
    assert all(0 <= p["time_from_start"]["nanosec"] < 1_000_000_000 for p in points)
    for key, values in [
        ("positions", default["actuators"]["position"]),
        ("velocities", default["actuators"]["velocity"]),
        ("accelerations", default["actuators"]["acceleration"]),
        ("effort", default["actuators"]["torque"]),
    ]:
        np.testing.assert_allclose([p[key] for p in points], values, rtol=1e-12)


@pytest.mark.parametrize("unit", ["rad", "deg"])
def test_csv(client: TestClient, unit: str) -> None:
    waypoints = EQ29_WAYPOINTS if unit == "rad" else np.degrees(EQ29_WAYPOINTS)
    scale = 1.0 if unit == "rad" else math.degrees(1.0)
    request = body(waypoints, angle_unit=unit, limits={**LIMITS_JSON, "velocity": [2 * scale] * 2})
    as_json = ok(client, request)
    response = client.post("/v1/plan", json=request, headers={"Accept": "text/csv"})
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "text/csv; charset=utf-8"
    rows = list(csv.reader(io.StringIO(response.text)))
    header = rows[0]
    assert ",".join(header) == csv_header(unit)  # type: ignore[arg-type]
    assert header[:3] == ["time [s]", f"theta1 [{unit}]", f"theta2 [{unit}]"]
    assert f"theta1_ddot [{unit}/s^2]" in header and "tau2 [N m]" in header
    assert f"phi_x_dot [{unit}/s]" in header and len(header) == len(CSV_COLUMNS)
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (len(as_json["time"]), len(CSV_COLUMNS))
    np.testing.assert_array_equal(data[:, 0], as_json["time"])
    np.testing.assert_array_equal(data[:, 1:3], as_json["actuators"]["position"])
    np.testing.assert_array_equal(data[:, 7:9], as_json["actuators"]["torque"])
    np.testing.assert_array_equal(data[:, 13:15], as_json["platform"]["acceleration"])


@pytest.mark.parametrize(
    ("accept", "csv_wanted"),
    [
        (None, False),
        ("", False),
        ("application/json", False),
        ("text/csv", True),
        ("text/csv;q=0.5, application/json", False),
        ("application/json;q=0.1, text/csv", True),
        ("text/*", True),
        ("*/*", False),
        ("text/csv;q=0", False),
        ("text/csv;q=junk", False),
        (",,;;q", False),
    ],
)
def test_accept_negotiation(accept: str | None, csv_wanted: bool) -> None:
    assert (preferred_output(accept, "default") == "csv") is csv_wanted


# -- errors ------------------------------------------------------------------------------------


def test_static_torque_above_the_limit(client: TestClient) -> None:
    request = body(EQ29_WAYPOINTS, limits={"torque": [0.3, 0.3], "velocity": [2, 2]})
    p = problem(client.post("/v1/plan", json=request), 422, "limits.torque", "infeasible")
    assert "static gravity torque" in p["detail"] and "0.3 N m" in p["detail"]
    assert p["index"] == 0


def test_duration_too_short(client: TestClient) -> None:
    request = body(EQ29_WAYPOINTS, method="socp", objective="peak_torque", duration=0.3)
    p = problem(client.post("/v1/plan", json=request), 422, "duration", "infeasible")
    assert "0.3 s" in p["detail"] and "shortest" in p["detail"]


def test_peak_torque_needs_a_duration(client: TestClient) -> None:
    request = body(EQ29_WAYPOINTS, method="socp", objective="peak_torque")
    problem(client.post("/v1/plan", json=request), 422, "duration", "invalid-input")


def test_unreachable_waypoint_names_its_index(client: TestClient) -> None:
    request = body([[0, 0], [10, 0], [60, 0]], angle_unit="deg")
    p = problem(client.post("/v1/plan", json=request), 422, "waypoints", "unreachable")
    assert p["index"] == 2 and "(60, 0) deg" in p["detail"]


def test_duplicate_waypoints(client: TestClient) -> None:
    request = body([[0, 0], [10, 0], [10, 0], [0, 5]], angle_unit="deg")
    p = problem(client.post("/v1/plan", json=request), 422, "waypoints", "invalid-input")
    assert p["index"] == 2 and "same pose" in p["detail"]


@pytest.mark.parametrize("count", [0, MAX_WAYPOINTS + 1])
def test_waypoint_count(client: TestClient, count: int) -> None:
    request = body([[0.001 * k, 0.0] for k in range(count)])
    p = problem(client.post("/v1/plan", json=request), 422, "waypoints", "invalid-input")
    assert p["errors"][0]["pointer"] == "/waypoints"


def test_one_waypoint_needs_a_start(client: TestClient) -> None:
    p = problem(client.post("/v1/plan", json=body([[0.0, 0.0]])), 422, "waypoints", "invalid-input")
    assert "at least 2 waypoints" in p["detail"] and "start" in p["detail"]


def test_nan_waypoint(client: TestClient) -> None:
    text = json.dumps(body([[0, 0], [0.1, 0]])).replace("0.1", "NaN")
    response = client.post(
        "/v1/plan", content=text.encode(), headers={"content-type": "application/json"}
    )
    p = problem(response, 422, "waypoints", "invalid-input")
    assert (p["index"], p["errors"][0]["pointer"]) == (1, "/waypoints/1/0")


@pytest.mark.parametrize("period", [0, -0.001, 5e-5, 1.5, "0.01", True])
def test_bad_sample_period(client: TestClient, period: Any) -> None:
    request = body(EQ29_WAYPOINTS, sample_period=period)
    problem(client.post("/v1/plan", json=request), 422, "sample_period", "invalid-input")


def test_too_many_samples_after_the_solve(client: TestClient) -> None:
    slow = {"torque": [TORQUE, TORQUE], "velocity": [0.05, 0.05]}  # a plan of about 14 s
    request = body(EQ29_WAYPOINTS, limits=slow, sample_period=1e-4)
    p = problem(client.post("/v1/plan", json=request), 422, "sample_period", "invalid-input")
    assert str(MAX_SAMPLES) in p["detail"]


def test_too_many_samples_of_a_requested_duration(client: TestClient) -> None:
    request = body(
        EQ29_WAYPOINTS, method="socp", objective="peak_torque", duration=20.0, sample_period=1e-4
    )
    p = problem(client.post("/v1/plan", json=request), 422, "sample_period", "invalid-input")
    assert "requested duration" in p["detail"] and "200001 samples" in p["detail"]


def test_objective_the_method_does_not_support(client: TestClient) -> None:
    request = body(EQ29_WAYPOINTS, method="toppra", objective="peak_torque", duration=1.0)
    p = problem(client.post("/v1/plan", json=request), 422, "objective", "invalid-input")
    assert "toppra" in p["detail"] and "time" in p["detail"]


@pytest.mark.parametrize(("member", "value"), [("method", "rrt"), ("objective", "speed")])
def test_unknown_method_or_objective(client: TestClient, member: str, value: str) -> None:
    request = body(EQ29_WAYPOINTS, **{member: value})
    problem(client.post("/v1/plan", json=request), 422, member, "invalid-input")


@pytest.mark.parametrize("method", ["toppra", "socp"])
def test_jerk_limits_with_a_path_timing_method(client: TestClient, method: str) -> None:
    request = body(EQ29_WAYPOINTS, method=method, limits={**LIMITS_JSON, "jerk": [100, 100]})
    p = problem(client.post("/v1/plan", json=request), 422, "limits.jerk", "invalid-input")
    assert method in p["detail"]


@pytest.mark.parametrize(
    ("limits", "field", "index"),
    [
        ({"torque": [0, 2.5], "velocity": [2, 2]}, "limits.torque", 0),
        ({"torque": [2.5, 2.5], "velocity": [2, -2]}, "limits.velocity", 1),
        ({"torque": [2.5, 1e5], "velocity": [2, 2]}, "limits.torque", 1),
        ({"torque": [2.5, 2.5]}, "limits.velocity", None),
        ({"torque": [2.5, 2.5], "velocity": [2, 2], "snap": [1, 1]}, "limits.snap", None),
    ],
)
def test_bad_limits(
    client: TestClient, limits: dict[str, Any], field: str, index: int | None
) -> None:
    p = problem(client.post("/v1/plan", json=body(limits=limits)), 422, field, "invalid-input")
    assert p["index"] == index


def test_velocity_limit_beyond_the_service_limit_in_deg(client: TestClient) -> None:
    limits = {"torque": [2.5, 2.5], "velocity": [100.0, 1e6]}  # 1e6 deg/s > 1000 rad/s
    request = body(np.degrees(EQ29_WAYPOINTS), angle_unit="deg", limits=limits)
    p = problem(client.post("/v1/plan", json=request), 422, "limits.velocity", "invalid-input")
    assert p["index"] == 1 and "deg/s" in p["detail"]


def test_mechanism_override_out_of_range(client: TestClient) -> None:
    request = body(EQ29_WAYPOINTS, mechanism={"beta": 1.6})  # rad: beyond pi/2
    problem(client.post("/v1/plan", json=request), 422, "mechanism.beta", "invalid-input")


def test_time_limit_above_the_setting(client: TestClient) -> None:
    request = body(EQ29_WAYPOINTS, time_limit=Settings().max_time_limit + 1)
    p = problem(client.post("/v1/plan", json=request), 422, "time_limit", "invalid-input")
    assert "60 s" in p["detail"]


def test_tiny_time_limit_is_422(client: TestClient) -> None:
    """The request's own time_limit: retrying cannot help, so no 503 and no Retry-After."""
    request = body(EQ30_WAYPOINTS, method="socp", time_limit=1e-3)
    response = client.post("/v1/plan", json=request)
    p = problem(response, 422, "time_limit", "time-limit")
    assert "retry-after" not in response.headers
    assert "'socp'" in p["detail"] and "time budget" in p["detail"]
    assert ok(client, body(EQ29_WAYPOINTS))["verification"]["ok"] is True  # still serving


def test_a_solve_past_its_margin_is_stopped() -> None:
    """The planner overruns a tiny budget on a slow problem; the service stops it and recovers."""
    settings = Settings(workers=1, solve_margin=0.3, warm_up=False)  # no warm-up to wait for
    slow = {"torque": [TORQUE, TORQUE], "velocity": [1e-3, 1e-3]}  # minutes of motion
    with TestClient(create_app(settings)) as small:
        request = body(EQ30_WAYPOINTS, limits=slow, time_limit=0.2, sample_period=1.0)
        response = small.post("/v1/plan", json=request)
        p = problem(response, 422, "time_limit", "time-limit")
        assert "retry-after" not in response.headers
        assert "stopped" in p["detail"] or "time budget" in p["detail"]
        assert ok(small, body(EQ29_WAYPOINTS))["verification"]["ok"] is True


# -- the methods still being registered --------------------------------------------------------


def require_method(name: str) -> None:
    if name not in METHODS:
        pytest.skip(f"method {name!r} is not registered in planner.planning.METHODS yet")


def test_ruckig_respects_jerk_limits(client: TestClient) -> None:
    require_method("ruckig")
    limits = {**LIMITS_JSON, "acceleration": [20.0, 20.0], "jerk": [400.0, 400.0]}
    result = ok(client, body(EQ29_WAYPOINTS, method="ruckig", limits=limits))
    expected = plan(
        PlanInput(
            EQ29_WAYPOINTS,
            Limits((TORQUE, TORQUE), (VELOCITY, VELOCITY), (20.0, 20.0), (400.0, 400.0)),
            method="ruckig",
        )
    )
    assert result["method"] == "ruckig"
    assert result["duration"] == pytest.approx(expected.duration, rel=SAME_RTOL)
    check = result["verification"]
    assert check["ok"] is True and check["max_jerk_ratio"] is not None
    assert max(check["max_jerk_ratio"] + check["max_acceleration_ratio"]) <= 1 + LIMIT_TOLERANCE
    acceleration = np.asarray(result["actuators"]["acceleration"])
    assert np.abs(acceleration).max() <= 20.0 * (1 + LIMIT_TOLERANCE)


def test_ruckig_on_the_circle(client: TestClient) -> None:
    require_method("ruckig")
    limits = {**LIMITS_JSON, "acceleration": [20.0, 20.0], "jerk": [400.0, 400.0]}
    result = ok(client, body(EQ30_WAYPOINTS, method="ruckig", limits=limits))
    assert result["verification"]["ok"] is True


def test_collocation_effort_and_time(client: TestClient) -> None:
    require_method("collocation")
    move = np.radians([[0.0, 0.0], [10.0, -10.0]])  # LIMITS_JSON is in rad/s
    effort = ok(client, body(move, method="collocation", objective="effort", duration=1.0))
    assert effort["duration"] == pytest.approx(1.0, rel=1e-6)
    assert effort["verification"]["ok"] is True
    fastest = ok(client, body(EQ29_WAYPOINTS, method="collocation", objective="time"))
    assert fastest["verification"]["ok"] is True
    assert fastest["duration"] <= reference("eq29", "toppra").duration * (1 + 1e-6)


def test_collocation_duration_too_short(client: TestClient) -> None:
    require_method("collocation")
    request = body(EQ29_WAYPOINTS, method="collocation", objective="effort", duration=0.05)
    p = problem(client.post("/v1/plan", json=request), 422, "duration", "infeasible")
    assert "0.05 s" in p["detail"]


# -- concurrency -------------------------------------------------------------------------------

TIMING = re.compile(r"(^|_)time$")  # stats that measure wall-clock time differ run to run
CONCURRENT_REQUESTS = [
    body(EQ29_WAYPOINTS),
    body(EQ29_WAYPOINTS, method="socp"),
    body(
        np.degrees(EQ29_WAYPOINTS),
        angle_unit="deg",
        limits={"torque": [2, 2], "velocity": [90, 90]},
    ),
    body(
        [[0.0, 0.0], [0.1, -0.1], [0.15, 0.05]],
        method="socp",
        objective="time_effort",
        effort_weight=0.5,
    ),
    body([[0.0, 0.0], [0.1, -0.1], [0.15, 0.05]], path="linear", model="paper"),
    body(EQ29_WAYPOINTS, limits={"torque": [0.3, 0.3], "velocity": [2, 2]}),  # a 422
]


def without_timings(value: Any) -> Any:
    """A response without the stats that are wall-clock times."""
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if not TIMING.search(k)}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def answers(responses: list[httpx.Response]) -> list[tuple[int, Any]]:
    return [(r.status_code, without_timings(r.json())) for r in responses]


def test_concurrent_requests_get_the_serial_answers() -> None:
    """In-process, on one event loop: all requests at once, then one by one."""
    app = create_app(Settings(workers=2, warm_up=False))  # the answers do not depend on it

    async def run() -> tuple[list[httpx.Response], list[httpx.Response]]:
        async with app.router.lifespan_context(app):
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://test") as http:
                together = await asyncio.gather(
                    *(http.post("/v1/plan", json=r) for r in CONCURRENT_REQUESTS)
                )
                serial = [await http.post("/v1/plan", json=r) for r in CONCURRENT_REQUESTS]
        return list(together), serial

    together, serial = asyncio.run(run())
    assert [s for s, _ in answers(serial)] == [200] * 5 + [422]
    assert answers(together) == answers(serial)


# -- pictures ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("accept", "output"),
    [
        ("image/png", "png"),
        ("text/csv", "csv"),
        ("application/json, image/png;q=0.5", "json"),
        ("image/png, text/csv;q=0.9", "png"),
        ("image/*", "png"),
        (None, "json"),
    ],
)
def test_the_accept_header_chooses_the_output(accept: str | None, output: str) -> None:
    assert preferred_output(accept, "default") == output


def test_a_plan_as_a_picture(client: TestClient) -> None:
    response = client.post(
        "/v1/plan", json=body(EQ29_WAYPOINTS, sample_period=0.01), headers={"Accept": "image/png"}
    )
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "image/png"
    assert response.content[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", response.content[16:24])
    assert (width, height) == (1200, 900)
    bad = client.post("/v1/plan", json=body([[0.0, 0.0]]), headers={"Accept": "image/png"})
    assert bad.status_code == 422  # errors stay problem+json
    assert bad.headers["content-type"] == "application/problem+json"


# -- every method on the paper's circle and on seeded random waypoint lists --------------------

KINEMATIC_JSON = {**LIMITS_JSON, "acceleration": [20.0, 20.0], "jerk": [200.0, 200.0]}


def test_collocation_on_the_circle(client: TestClient) -> None:
    result = ok(
        client, body(EQ30_WAYPOINTS, method="collocation", objective="time", time_limit=60.0)
    )
    assert result["verification"]["ok"] is True
    assert result["duration"] <= reference("eq30", "toppra").duration * (1 + 1e-6)
    assert len(result["waypoint_times"]) == len(EQ30_WAYPOINTS)


def seeded_waypoints(seed: int) -> np.ndarray:
    """3 to 5 reachable waypoints in a 12 deg box (gravity alone stays below the limit there)."""
    rng = np.random.default_rng(seed)
    while True:
        points = np.radians(rng.uniform(-12.0, 12.0, (int(rng.integers(3, 6)), 2)))
        try:
            make_path(points)
            return points
        except InvalidInput:
            continue


@pytest.mark.parametrize("seed", [11, 12])
@pytest.mark.parametrize("method", ["toppra", "socp", "collocation", "ruckig"])
def test_every_method_on_random_waypoints(client: TestClient, method: str, seed: int) -> None:
    waypoints = seeded_waypoints(seed)
    limits = KINEMATIC_JSON if method == "ruckig" else LIMITS_JSON
    result = ok(client, body(waypoints, method=method, limits=limits, time_limit=60.0))
    assert result["verification"]["ok"] is True
    position = np.asarray(result["actuators"]["position"])
    np.testing.assert_allclose(position[0], inverse_kinematics(waypoints[:1])[0], atol=1e-9)
    np.testing.assert_allclose(position[-1], inverse_kinematics(waypoints[-1:])[0], atol=1e-9)
