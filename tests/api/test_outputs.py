"""The plan's outputs for ROS 2, Foxglove and spreadsheets, and one unit per response.

JointTrajectory and the MCAP bag are SI whatever the request's unit (REP 103; the Angle-Unit
header says rad); the JSON JointTrajectory is checked against the standard ROS 2 message
definition by building and serializing it with rosbags; the bag is read back with rosbags'
reader and compared with the JSON to 1e-12; the CSV parses back to the JSON's numbers; sample
times are k x period exactly; messages and statistics speak the request's unit; and the
examples of docs/ros2.md are run. One app (one pool) serves the whole module.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import warnings
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

from api.convert import RAD_PER_UNIT
from api.main import create_app
from api.messages import in_unit
from api.plan.formats import preferred_output
from api.plan.render import (
    CSV_COLUMNS,
    as_csv,
    as_joint_trajectory,
    as_json,
    csv_header,
    json_bytes,
    ros_times,
)
from api.plan.result import PlanResult
from api.plan.rosbag import (
    BASE_FRAME,
    JOINT_STATES_TOPIC,
    JOINT_TRAJECTORY_TOPIC,
    MCAP_MEDIA_TYPE,
    PLATFORM_FRAME,
    TF_TOPIC,
    typestore,
)
from api.routes.plan import ANGLE_UNIT_HEADER
from api.schemas import AngleUnit
from api.settings import Settings
from planner.model.rotations import AXIS_X, AXIS_Y, axis_rotation
from planner.sampling import sample_count, sample_times
from planner.trajectory import TrajectorySample, Verification
from tests.api.test_rosbag import read_bag, rotation_matrices, stamp_ns
from tests.conftest import REPO_ROOT
from tests.test_readme_examples import assert_same, parse_curl

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

DOC = REPO_ROOT / "docs" / "ros2.md"
SAME = 1e-12  # [rad, rad/s, ...] the JSON in deg and the SI outputs are the same doubles
PERIOD = 0.01  # [s]
WAYPOINTS_DEG = [[10.0, -10.0], [0.0, 5.0], [-10.0, 10.0]]
DEG_REQUEST: dict[str, Any] = {
    "waypoints": WAYPOINTS_DEG,
    "angle_unit": "deg",
    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    "sample_period": PERIOD,
}
INT_RANGES = {"int32": (-(2**31), 2**31 - 1), "uint32": (0, 2**32 - 1)}


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(warm_up=False))) as test_client:
        yield test_client


def post(client: TestClient, body: dict[str, Any], accept: str | None = None) -> Any:
    headers = {"Accept": accept} if accept else {}
    response = client.post("/v1/plan", json=body, headers=headers)
    assert response.status_code == 200, response.text
    return response


@pytest.fixture(scope="module")
def deg_json(client: TestClient) -> dict[str, Any]:
    response = post(client, DEG_REQUEST)
    assert response.headers[ANGLE_UNIT_HEADER] == "deg"
    body: dict[str, Any] = response.json()
    return body


@pytest.fixture(scope="module")
def deg_trajectory(client: TestClient) -> dict[str, Any]:
    response = post(client, {**DEG_REQUEST, "format": "joint_trajectory"})
    assert response.headers[ANGLE_UNIT_HEADER] == "rad"
    body: dict[str, Any] = response.json()
    return body


# -- JointTrajectory ---------------------------------------------------------------------------


def test_joint_trajectory_is_si_in_a_degree_request(
    deg_json: dict[str, Any], deg_trajectory: dict[str, Any]
) -> None:
    points = deg_trajectory["points"]
    actuators = deg_json["actuators"]
    assert deg_trajectory["joint_names"] == ["actuator1", "actuator2"]
    assert len(points) == len(deg_json["time"])
    for key, values in [
        ("positions", actuators["position"]),
        ("velocities", actuators["velocity"]),
        ("accelerations", actuators["acceleration"]),
    ]:
        si = np.array([p[key] for p in points])
        np.testing.assert_allclose(si, np.radians(values), rtol=0, atol=SAME)
        assert np.abs(si).max() < np.abs(values).max() / 50  # rad, not deg (57.3x)
    np.testing.assert_array_equal([p["effort"] for p in points], actuators["torque"])
    stamps = [p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"] for p in points]
    np.testing.assert_array_equal(stamps, ros_times(np.array(deg_json["time"])))


def message_from_json(store: Typestore, typename: str, value: Any, where: str = "") -> Any:
    """The rosbags message ``typename`` built from JSON ``value``, asserting that every field of
    the standard definition is there, nothing else is, and each value has the field's type."""
    fields = store.fielddefs[typename][1]
    assert isinstance(value, dict), f"{where}: {value!r} is not an object"
    assert set(value) == {name for name, _ in fields}, f"{where}: {sorted(value)}"
    built = {
        name: field_from_json(store, kind, value[name], f"{where}/{name}") for name, kind in fields
    }
    return store.types[typename](**built)


def field_from_json(store: Typestore, kind: Any, value: Any, where: str) -> Any:
    node, detail = kind
    if node == Nodetype.NAME:
        return message_from_json(store, detail, value, where)
    if node == Nodetype.SEQUENCE:
        assert isinstance(value, list), f"{where}: {value!r} is not an array"
        (sub_node, sub_detail), _ = detail
        if sub_node == Nodetype.BASE and sub_detail[0] == "float64":
            for item in value:
                assert isinstance(item, float), f"{where}: {item!r} is not a JSON float"
            return np.array(value, dtype=np.float64)
        return [field_from_json(store, (sub_node, sub_detail), v, where) for v in value]
    assert node == Nodetype.BASE, f"{where}: unexpected field kind {kind}"
    base = detail[0]
    if base == "string":
        assert isinstance(value, str), where
    elif base in INT_RANGES:
        low, high = INT_RANGES[base]
        assert isinstance(value, int) and not isinstance(value, bool), where
        assert low <= value <= high, f"{where}: {value} outside {base}"
    else:
        pytest.fail(f"{where}: base type {base} not expected in these messages")
    return value


def test_joint_trajectory_json_is_the_ros_message(deg_trajectory: dict[str, Any]) -> None:
    store = typestore()
    name = "trajectory_msgs/msg/JointTrajectory"
    message = message_from_json(store, name, deg_trajectory)
    back = store.deserialize_cdr(store.serialize_cdr(message, name), name)
    assert back.joint_names == deg_trajectory["joint_names"]
    assert len(back.points) == len(deg_trajectory["points"])
    for point, shown in zip(back.points, deg_trajectory["points"], strict=True):
        for key in ("positions", "velocities", "accelerations", "effort"):
            np.testing.assert_array_equal(getattr(point, key), shown[key])
        assert point.time_from_start.sec == shown["time_from_start"]["sec"]
        assert point.time_from_start.nanosec == shown["time_from_start"]["nanosec"]


def test_the_message_check_can_fail() -> None:
    store = typestore()
    stamp = {"sec": 0, "nanosec": 0}
    with pytest.raises(AssertionError):  # a field missing
        message_from_json(store, "std_msgs/msg/Header", {"stamp": stamp})
    with pytest.raises(AssertionError):  # a float where an integer belongs
        message_from_json(store, "builtin_interfaces/msg/Time", {"sec": 0.5, "nanosec": 0})
    with pytest.raises(AssertionError):  # nanosec is unsigned
        message_from_json(store, "builtin_interfaces/msg/Duration", {"sec": 0, "nanosec": -1})


def test_joint_names_per_request(client: TestClient) -> None:
    names = ["spm/left_motor", "spm/right_motor"]
    body = post(client, {**DEG_REQUEST, "format": "joint_trajectory", "joint_names": names})
    assert body.json()["joint_names"] == names
    same = client.post("/v1/plan", json={**DEG_REQUEST, "joint_names": ["a", "a"]})
    assert same.status_code == 422
    problem = same.json()
    assert (problem["field"], problem["index"]) == ("joint_names", 1)
    assert "distinct" in problem["detail"]
    bad = client.post("/v1/plan", json={**DEG_REQUEST, "joint_names": ["ok", "not ok"]})
    assert bad.status_code == 422 and bad.json()["field"] == "joint_names"


# -- the MCAP bag ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("accept", "json_format", "output"),
    [
        (MCAP_MEDIA_TYPE, "default", "mcap"),
        (f"application/json;q=0.5, {MCAP_MEDIA_TYPE}", "default", "mcap"),
        (f"{MCAP_MEDIA_TYPE};q=0.2, application/json", "default", "json"),
        ("application/*", "default", "json"),
        ("*/*", "joint_trajectory", "joint_trajectory"),
        (MCAP_MEDIA_TYPE, "joint_trajectory", "mcap"),
        (None, "joint_trajectory", "joint_trajectory"),
    ],
)
def test_mcap_negotiation(accept: str | None, json_format: str, output: str) -> None:
    assert preferred_output(accept, json_format) == output


def test_bag_reads_back_to_the_json(
    client: TestClient,
    deg_json: dict[str, Any],
    deg_trajectory: dict[str, Any],
    tmp_path: Path,
) -> None:
    names = ["left", "right"]
    response = post(client, {**DEG_REQUEST, "joint_names": names}, accept=MCAP_MEDIA_TYPE)
    assert response.headers["content-type"] == MCAP_MEDIA_TYPE
    assert response.headers[ANGLE_UNIT_HEADER] == "rad"
    assert response.headers["content-disposition"] == 'attachment; filename="plan.mcap"'
    bag = read_bag(response.content, tmp_path)
    assert set(bag) == {JOINT_TRAJECTORY_TOPIC, JOINT_STATES_TOPIC, TF_TOPIC}
    times = ros_times(np.array(deg_json["time"]))
    actuators, platform = deg_json["actuators"], deg_json["platform"]

    ((log_time, trajectory),) = bag[JOINT_TRAJECTORY_TOPIC]
    assert log_time == 0 and trajectory.joint_names == names
    for point, shown in zip(trajectory.points, deg_trajectory["points"], strict=True):
        for key in ("positions", "velocities", "accelerations", "effort"):
            np.testing.assert_array_equal(getattr(point, key), shown[key])
        assert (
            stamp_ns(point.time_from_start)
            == shown["time_from_start"]["sec"] * 10**9 + (shown["time_from_start"]["nanosec"])
        )

    states = [m for _, m in bag[JOINT_STATES_TOPIC]]
    np.testing.assert_array_equal([t for t, _ in bag[JOINT_STATES_TOPIC]], times)
    np.testing.assert_array_equal([stamp_ns(m.header.stamp) for m in states], times)
    assert all(m.name == names for m in states)
    for key, values in [("position", actuators["position"]), ("velocity", actuators["velocity"])]:
        got = np.array([getattr(m, key) for m in states])
        np.testing.assert_allclose(got, np.radians(values), rtol=0, atol=SAME)
    np.testing.assert_allclose([m.effort for m in states], actuators["torque"], rtol=0, atol=SAME)

    poses = [m.transforms[0] for _, m in bag[TF_TOPIC]]
    assert all(len(m.transforms) == 1 for _, m in bag[TF_TOPIC])
    assert {(p.header.frame_id, p.child_frame_id) for p in poses} == {(BASE_FRAME, PLATFORM_FRAME)}
    np.testing.assert_array_equal([stamp_ns(p.header.stamp) for p in poses], times)
    r = [p.transform.rotation for p in poses]
    q = np.array([[v.x, v.y, v.z, v.w] for v in r])
    phi = np.radians(platform["orientation"])
    half = phi / 2  # q = q_y(phi_y) q_x(phi_x), written out
    expected_q = np.stack(
        [
            np.cos(half[:, 0]) * np.sin(half[:, 1]),
            np.sin(half[:, 0]) * np.cos(half[:, 1]),
            -np.sin(half[:, 0]) * np.sin(half[:, 1]),
            np.cos(half[:, 0]) * np.cos(half[:, 1]),
        ],
        axis=1,
    )
    np.testing.assert_allclose(q, expected_q, rtol=0, atol=SAME)
    expected_r = axis_rotation(AXIS_Y, phi[:, 0]) @ axis_rotation(AXIS_X, phi[:, 1])
    np.testing.assert_allclose(rotation_matrices(q), expected_r, rtol=0, atol=SAME)


def test_the_bag_operation_is_the_same_bag(client: TestClient, tmp_path: Path) -> None:
    by_accept = post(client, DEG_REQUEST, accept=MCAP_MEDIA_TYPE)
    by_operation = client.post("/v1/plan.mcap", json=DEG_REQUEST)
    assert by_operation.headers["content-type"] == MCAP_MEDIA_TYPE
    (tmp_path / "b").mkdir()
    a, b = read_bag(by_accept.content, tmp_path), read_bag(by_operation.content, tmp_path / "b")
    assert {k: len(v) for k, v in a.items()} == {k: len(v) for k, v in b.items()}
    assert [m.position.tolist() for _, m in a[JOINT_STATES_TOPIC]] == [
        m.position.tolist() for _, m in b[JOINT_STATES_TOPIC]
    ]


def test_format_mcap_is_refused_with_where_the_bag_is(client: TestClient) -> None:
    """The JSON operation's format names JSON bodies only; the old bag value says where to go."""
    response = client.post("/v1/plan", json={**DEG_REQUEST, "format": "mcap"})
    assert response.status_code == 422
    problem = response.json()
    assert problem["field"] == "format" and "POST /v1/plan.mcap" in problem["detail"]


# -- CSV and sample times ----------------------------------------------------------------------


def exact_time(k: int, period: float) -> float:
    """k x period as the double nearest the exact decimal product."""
    return float(Fraction(repr(period)) * k)


def test_csv_parses_back_to_the_json(client: TestClient, deg_json: dict[str, Any]) -> None:
    response = post(client, DEG_REQUEST, accept="text/csv")
    assert response.headers[ANGLE_UNIT_HEADER] == "deg"
    rows = list(csv.reader(io.StringIO(response.text)))
    assert ",".join(rows[0]) == csv_header("deg")
    text = rows[1:]
    data = np.array(text, dtype=float)
    assert data.shape == (len(deg_json["time"]), len(CSV_COLUMNS))
    np.testing.assert_array_equal(data[:, 0], deg_json["time"])
    np.testing.assert_array_equal(data[:, 1:3], deg_json["actuators"]["position"])
    np.testing.assert_array_equal(data[:, 3:5], deg_json["actuators"]["velocity"])
    np.testing.assert_array_equal(data[:, 5:7], deg_json["actuators"]["acceleration"])
    np.testing.assert_array_equal(data[:, 7:9], deg_json["actuators"]["torque"])
    np.testing.assert_array_equal(data[:, 9:11], deg_json["platform"]["orientation"])
    np.testing.assert_array_equal(data[:, 11:13], deg_json["platform"]["velocity"])
    np.testing.assert_array_equal(data[:, 13:15], deg_json["platform"]["acceleration"])
    # times print shortest-exact: k x 0.01 as its decimal, never 0.07 + binary noise
    n = len(text)
    shown = [row[0] for row in text]
    assert shown[:-1] == [repr(exact_time(k, PERIOD)) for k in range(n - 1)]
    assert shown[-1] == repr(deg_json["duration"])
    noisy = [k for k in range(n - 1) if repr(k * PERIOD) != repr(exact_time(k, PERIOD))]
    assert noisy, "this plan has no sample where float multiplication leaves noise"
    assert all(len(shown[k]) <= 4 for k in range(n - 1))  # 0.0, 0.01, ..., 0.57


def test_json_sample_times(deg_json: dict[str, Any]) -> None:
    time, duration = deg_json["time"], deg_json["duration"]
    assert len(time) == sample_count(duration, PERIOD)
    assert time[:-1] == [exact_time(k, PERIOD) for k in range(len(time) - 1)]
    assert time[-1] == duration and time[-2] < duration


@pytest.mark.parametrize("period", [0.1, 0.01, 0.001, 1e-4, 0.05, 0.3, 1 / 3, 0.0123456789012345])
@pytest.mark.parametrize("duration", [0.6, 0.5723590231472793, 2.0000000000001, 7.3])
def test_sample_times_are_k_times_the_period(period: float, duration: float) -> None:
    times = sample_times(duration, period)
    assert len(times) == sample_count(duration, period)
    assert times.tolist()[:-1] == [exact_time(k, period) for k in range(len(times) - 1)]
    assert times[-1] == duration and (np.diff(times) > 0).all()
    assert duration - times[-2] <= period * (1 + 1e-9)


# -- exact numbers: the JSON and the CSV parse back to the very doubles ------------------------


def awkward_doubles(count: int, seed: int) -> np.ndarray:
    """(count,) seeded finite doubles of every kind: any bit pattern (all binades, subnormals),
    the extremes, -0.0, and |x| < 1e-4, where orjson's text differs from repr's (0.00001 for
    1e-05) though both parse to the same double."""
    rng = np.random.default_rng(seed)
    bits = rng.integers(0, 2**64, count, dtype=np.uint64, endpoint=False).view(np.float64)
    special = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308]
    special += [1e-05, -3e-07, 0.1, 1 / 3, 1e16, 9007199254740993.0, 123456.789e-10]
    small = rng.standard_normal(count) * 10.0 ** rng.integers(-12, -3, count)
    values = np.concatenate([special, bits[np.isfinite(bits)], small, rng.random(count)])
    return values[:count]


def same_doubles(parsed: Any, expected: np.ndarray) -> None:
    """Bit for bit (so -0.0 is not 0.0)."""
    got = np.asarray(parsed, dtype=np.float64)
    assert got.shape == expected.shape
    np.testing.assert_array_equal(got.view(np.uint64), expected.view(np.uint64))


def awkward_result(n: int, seed: int, scale: float = 1.0) -> PlanResult:
    """A PlanResult whose every sample array holds awkward doubles (times too), times ``scale``
    (the deg conversion of a full-range angle would overflow)."""
    fields = [awkward_doubles(n * 2, seed + k).reshape(n, 2) * scale for k in range(7)]
    time = awkward_doubles(n, seed + 7)
    sample = TrajectorySample(time, *fields)
    verification = Verification(True, (0.5, 1.0), (0.25, 1e-05), None, None, 0.001, 2 * n, n)
    return PlanResult(
        "toppra", "time", "rigid_body", float(time[-1]), time[[0, -1]], 0.001, sample,
        verification, {"gridpoints": 3, "grid_step": 1e-05}, 3e-07,
    )  # fmt: skip


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_json_bytes_round_trips_every_double(seed: int) -> None:
    values = awkward_doubles(20_000, seed)
    body = {"values": values.tolist(), "pairs": values.reshape(-1, 2).tolist()}
    parsed = json.loads(json_bytes(body))
    same_doubles(parsed["values"], values)
    same_doubles(parsed["pairs"], values.reshape(-1, 2))
    # the same document as the standard library's, which printed every float by repr
    assert parsed == json.loads(json.dumps(body, allow_nan=False, separators=(",", ":")))


@pytest.mark.parametrize(("unit", "scale"), [("rad", 1.0), ("deg", 1e-300)])
def test_json_body_round_trips_every_double(unit: AngleUnit, scale: float) -> None:
    result = awkward_result(500, 11, scale)
    body = json.loads(json_bytes(as_json(result, unit)))
    s = result.sample
    per_unit = RAD_PER_UNIT[unit]
    same_doubles(body["time"], s.time)
    same_doubles(body["actuators"]["position"], s.theta / per_unit)
    same_doubles(body["actuators"]["velocity"], s.theta_dot / per_unit)
    same_doubles(body["actuators"]["acceleration"], s.theta_ddot / per_unit)
    same_doubles(body["actuators"]["torque"], s.torque)
    same_doubles(body["platform"]["orientation"], s.phi / per_unit)
    same_doubles(body["platform"]["velocity"], s.phi_dot / per_unit)
    same_doubles(body["platform"]["acceleration"], s.phi_ddot / per_unit)
    assert body["verification"]["max_velocity_ratio"] == [0.25, 1e-05]
    assert body["effort"] == 3e-07 and body["duration"] == s.time[-1]
    assert body["stats"]["grid_step"] == 1e-05 / per_unit


@pytest.mark.parametrize(("unit", "scale"), [("rad", 1.0), ("deg", 1e-300)])
def test_csv_round_trips_every_double(unit: AngleUnit, scale: float) -> None:
    result = awkward_result(500, 21, scale)
    rows = list(csv.reader(io.StringIO(as_csv(result, unit))))
    assert ",".join(rows[0]) == csv_header(unit) and len(rows) == 501
    table = [[float(x) for x in row] for row in rows[1:]]
    for k, (_, field, index, si) in enumerate(CSV_COLUMNS):
        values = getattr(result.sample, field)
        column = values if index is None else values[:, index]
        expected = column / RAD_PER_UNIT[unit] if "rad" in si else column
        same_doubles([row[k] for row in table], expected)


def test_non_finite_numbers() -> None:
    """JSON has no NaN: refused as json.dumps(allow_nan=False) refused it (orjson would write
    null); the CSV writes nan and inf as before."""
    result = awkward_result(20, 31, 1e-300)
    result.sample.time[:] = np.arange(20) * 0.001
    result.sample.torque[3, 1] = math.nan
    with pytest.raises(ValueError, match="not JSON compliant"):
        as_json(result, "rad")
    with pytest.raises(ValueError, match="not JSON compliant"):
        as_joint_trajectory(result)
    result.sample.torque[3, 1] = 0.0
    result.sample.theta[0, 0] = 1.7e308  # finite in rad, inf in deg
    as_json(result, "rad")
    with np.errstate(over="ignore"), pytest.raises(ValueError, match="not JSON compliant"):
        as_json(result, "deg")
    result.sample.time[0] = math.inf
    with pytest.raises(ValueError, match="not JSON compliant"):
        as_json(result, "rad")
    result.sample.torque[3, 1] = math.nan
    lines = as_csv(result, "rad").splitlines()
    assert lines[1].split(",")[0] == "inf" and lines[4].split(",")[8] == "nan"


def test_service_json_and_csv_are_the_renderers(client: TestClient) -> None:
    """Over HTTP, the JSON and the CSV of one plan carry the same doubles (a deg plan at 1 kHz,
    whose samples include |x| < 1e-4, the case where the two texts of a float differ)."""
    request = {**DEG_REQUEST, "sample_period": 0.001}
    body = post(client, request).json()
    data = np.loadtxt(io.StringIO(post(client, request, accept="text/csv").text), delimiter=",",
                      skiprows=1)  # fmt: skip
    same_doubles(data[:, 0], np.asarray(body["time"]))
    same_doubles(data[:, 7:9], np.asarray(body["actuators"]["torque"]))
    same_doubles(data[:, 11:13], np.asarray(body["platform"]["velocity"]))
    assert (np.abs(data[1:, 1:]) < 1e-4).any()


# -- one unit per response ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("message", "unit", "expected"),
    [
        ("o[0] = (57.2958, 0) deg is unreachable", "rad", "o[0] = (1, 0) rad is unreachable"),
        ("o[0] = (57.2958, 0) deg is unreachable", "deg", "o[0] = (57.2958, 0) deg is unreachable"),
        (
            "w[2] = [1.0, -0.5] rad/s^2 above 2 rad/s^2",
            "deg",
            "w[2] = [57.2958, -28.6479] deg/s^2 above 114.592 deg/s^2",
        ),
        (
            "alpha1=25, alpha2=30, beta=36.87 deg: home",
            "rad",
            "alpha1=0.436332, alpha2=0.523599, beta=0.643503 rad: home",
        ),
        ("start path speed 0.5 rad/s", "deg", "start path speed 28.6479 deg/s"),
        (
            "closure 1 (T1 . P1 = cos(alpha2)) got 1.0001; 3.2 N m in 0.3 s",
            "deg",
            "closure 1 (T1 . P1 = cos(alpha2)) got 1.0001; 3.2 N m in 0.3 s",
        ),
        ("radius 3 m, 5 degrees", "rad", "radius 3 m, 5 degrees"),
    ],
)
def test_in_unit(message: str, unit: str, expected: str) -> None:
    assert in_unit(message, unit) == expected  # type: ignore[arg-type]


def problem_detail(client: TestClient, path: str, body: dict[str, Any]) -> str:
    response = client.post(path, json=body)
    assert response.status_code == 422, response.text
    detail: str = response.json()["detail"]
    return detail


def test_ik_messages_in_the_request_unit(client: TestClient) -> None:
    rad = problem_detail(client, "/v1/ik", {"orientations": [[0.0, 0.0], [1.0, 0.0]]})
    assert "orientations[1] = (1, 0) rad is unreachable" in rad and "deg" not in rad
    deg = problem_detail(client, "/v1/ik", {"orientations": [[57.3, 0]], "angle_unit": "deg"})
    assert "orientations[0] = (57.3, 0) deg is unreachable" in deg and "rad" not in deg


def test_mechanism_message_in_the_request_unit(client: TestClient) -> None:
    body = {"orientations": [[0.0, 0.0]], "mechanism": {"alpha1": 1.6}}
    rad = problem_detail(client, "/v1/ik", body)
    assert "(0, 1.5708) rad" in rad and "got 1.6 rad" in rad and "deg" not in rad


def test_plan_messages_in_the_request_unit(client: TestClient) -> None:
    rad_request = {
        "waypoints": [[0.0, 0.0], [0.2, 0.0], [1.2, 0.0]],
        "limits": {"torque": [2.5, 2.5], "velocity": [2, 2]},
    }
    rad = problem_detail(client, "/v1/plan", rad_request)
    assert "waypoints[2] = (1.2, 0) rad" in rad and "deg" not in rad
    deg = problem_detail(client, "/v1/plan", {**DEG_REQUEST, "waypoints": [[0, 0], [60, 0]]})
    assert "(60, 0) deg" in deg and "rad" not in deg


def test_stats_in_the_request_unit(client: TestClient, deg_json: dict[str, Any]) -> None:
    limits = {
        "torque": [2.5, 2.5],
        "velocity": [2.0, 2.0],
        "acceleration": [30.0, 30.0],
        "jerk": [400.0, 400.0],
    }
    rad_request = {
        "waypoints": np.radians(WAYPOINTS_DEG).tolist(),
        "method": "ruckig",
        "limits": limits,
        "sample_period": 0.05,
    }
    deg_request = {
        **rad_request,
        "waypoints": WAYPOINTS_DEG,
        "angle_unit": "deg",
        "limits": {k: [math.degrees(v) for v in limits[k]] for k in limits if k != "torque"}
        | {"torque": limits["torque"]},
    }
    rad = post(client, rad_request).json()["stats"]["kinematic_limits"]
    deg = post(client, deg_request).json()["stats"]["kinematic_limits"]
    for key in ("velocity", "acceleration", "jerk"):
        assert max(rad[key]) <= limits[key][0] * (1 + 1e-12)  # rad-based in a rad request
        np.testing.assert_allclose(deg[key], np.degrees(rad[key]), rtol=1e-9)
    velocity = [math.radians(v) for v in DEG_REQUEST["limits"]["velocity"]]
    rad_toppra = {
        **DEG_REQUEST,
        "angle_unit": "rad",
        "waypoints": np.radians(WAYPOINTS_DEG).tolist(),
        "limits": {"torque": [2.5, 2.5], "velocity": velocity},
    }
    step = post(client, rad_toppra).json()["stats"]["grid_step"]  # path step [rad]
    assert deg_json["stats"]["grid_step"] == pytest.approx(math.degrees(step), rel=1e-9)


# -- docs/ros2.md ------------------------------------------------------------------------------

BLOCK = re.compile(r"```(\w*)\n(.*?)```", re.DOTALL)
TOPIC_LINE = re.compile(r"Topic: (\S+) \| Type: (\S+) \| Count: (\d+)")
DOC_RTOL = 1e-6  # the document shows 10 significant digits
DOC_ATOL = 1e-9  # a shown 0.0 may be 1e-15 on another machine


def doc_examples() -> list[tuple[str, str, str]]:
    """(curl command, language of the block after it, that block) of every curl example."""
    blocks = BLOCK.findall(DOC.read_text())
    return [
        (text.strip(), blocks[k + 1][0], blocks[k + 1][1])
        for k, (lang, text) in enumerate(blocks)
        if lang == "sh" and text.lstrip().startswith("curl ") and k + 1 < len(blocks)
    ]


def run_curl(client: TestClient, command: str) -> Any:
    method, url, headers, data = parse_curl(command)
    path = re.sub(r"^http://[^/]+", "", url)
    response = client.request(method, path, headers=headers, content=data)
    assert response.status_code == 200, response.text
    return response


def test_doc_has_the_three_examples() -> None:
    langs = [lang for _, lang, _ in doc_examples()]
    assert langs.count("json") >= 1 and "text" in langs and "csv" in langs


@pytest.mark.parametrize("index", range(3))
def test_doc_example(client: TestClient, index: int, tmp_path: Path) -> None:
    command, lang, shown = doc_examples()[index]
    response = run_curl(client, command)
    if lang == "json":  # a JointTrajectory, SI
        assert response.headers[ANGLE_UNIT_HEADER] == "rad"
        assert_same(response.json(), json.loads(shown))
    elif lang == "text":  # ros2 bag info of the bag
        bag = read_bag(response.content, tmp_path)
        listed = {t: (ty, int(c)) for t, ty, c in TOPIC_LINE.findall(shown)}
        found = {
            topic: (type(messages[0][1]).__msgtype__, len(messages))
            for topic, messages in bag.items()
        }
        assert listed == found
    else:  # CSV: the same header, the same numbers
        got = list(csv.reader(io.StringIO(response.text)))
        expected = list(csv.reader(io.StringIO(shown)))
        assert got[0] == expected[0] and len(got) == len(expected)
        np.testing.assert_allclose(
            np.array(got[1:], dtype=float),
            np.array(expected[1:], dtype=float),
            rtol=DOC_RTOL,
            atol=DOC_ATOL,
        )
        # the grid's times exactly as shown (the last, the duration, is a solver's number)
        assert [row[0] for row in got[:-1]] == [row[0] for row in expected[:-1]]


def test_openapi_documents_the_outputs(client: TestClient) -> None:
    schema = client.get("/openapi.json").json()
    ok = schema["paths"]["/v1/plan"]["post"]["responses"]["200"]
    assert list(ok["content"]) == ["application/json"] and ANGLE_UNIT_HEADER in ok["headers"]
    bag = schema["paths"]["/v1/plan.mcap"]["post"]["responses"]["200"]
    assert MCAP_MEDIA_TYPE in bag["content"] and ANGLE_UNIT_HEADER in bag["headers"]
    request = schema["components"]["schemas"]["PlanRequest"]["properties"]
    assert "mcap" not in request["format"]["enum"]
    assert "REP 103" in request["format"]["description"]
    assert request["joint_names"]["default"] == ["actuator1", "actuator2"]
    point = schema["components"]["schemas"]["JointTrajectoryPoint"]["properties"]
    assert point["positions"]["description"].startswith("[rad]")
