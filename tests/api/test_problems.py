"""Errors of the service: RFC 9457 problem+json with status, field and index; never a 500.

The ``client`` fixture re-raises any error that reaches the catch-all handler, so every test
here that gets a response has also shown that the input did not cause a server error.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from api.main import create_app
from api.problems import MAX_REPORTED_ERRORS, PROBLEM_MEDIA_TYPE
from api.settings import Settings

TAG = "tag:spm-planner,2026:problems/"
IK_HOME = {"orientations": [[0.0, 0.0]]}
DYNAMICS_HOME = {"phi": [[0.0, 0.0]], "phi_dot": [[0.0, 0.0]], "phi_ddot": [[0.0, 0.0]]}
VALID = {
    "/v1/ik": IK_HOME,
    "/v1/fk": {"actuators": [[1.0, 1.0]]},
    "/v1/jacobian": IK_HOME,
    "/v1/dynamics": DYNAMICS_HOME,
}
POSE_FIELD = {"/v1/ik": "orientations", "/v1/fk": "actuators", "/v1/jacobian": "orientations"}


def problem(response: Any, status: int, field: str | None = None) -> dict[str, Any]:
    """The problem body of ``response``, after checking its status, media type and members."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    body: dict[str, Any] = response.json()
    assert body["status"] == status
    assert {"type", "title", "detail"} <= set(body)
    assert isinstance(body["title"], str) and isinstance(body["detail"], str)
    if field is not None:
        assert body["field"] == field, body
    return body


def post_raw(client: TestClient, path: str, text: str) -> Any:
    return client.post(path, content=text.encode(), headers={"content-type": "application/json"})


def test_unreachable_pose_names_field_and_index(client: TestClient) -> None:
    body = {"orientations": [[0, 0], [10, 5], [40, 0]], "angle_unit": "deg"}
    p = problem(client.post("/v1/ik", json=body), 422, "orientations")
    assert p["type"] == TAG + "unreachable"
    assert p["index"] == 2
    assert "(40, 0) deg" in p["detail"]


@pytest.mark.parametrize("path", ["/v1/jacobian", "/v1/dynamics"])
def test_unreachable_pose_on_other_routes(client: TestClient, path: str) -> None:
    field = POSE_FIELD.get(path, "phi")
    body = {**VALID[path], field: [[0, 0], [0, 0], [0.7, 0]]}
    if path == "/v1/dynamics":
        body["phi_dot"] = body["phi_ddot"] = [[0, 0]] * 3
    p = problem(client.post(path, json=body), 422, field)
    assert (p["type"], p["index"]) == (TAG + "unreachable", 2)


def test_unreachable_actuators(client: TestClient) -> None:
    body = {"actuators": [[56, 56], [170, -170]], "angle_unit": "deg"}
    p = problem(client.post("/v1/fk", json=body), 422, "actuators")
    assert (p["type"], p["index"]) == (TAG + "unreachable", 1)


def test_mechanism_with_an_unreachable_home_pose(client: TestClient) -> None:
    body = {
        **IK_HOME,
        "angle_unit": "deg",
        "mechanism": {"alpha1": 10.0, "alpha2": 80.0, "beta": 10.0},
    }
    p = problem(client.post("/v1/ik", json=body), 422, "mechanism")
    assert p["index"] is None
    assert "home pose" in p["detail"]


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"alpha1": 100.0}, "mechanism.alpha1"),  # deg: outside (0, 90)
        ({"beta": 0.0}, "mechanism.beta"),
        ({"mass": 0.0}, "mechanism.mass"),
        ({"mass": -1.0}, "mechanism.mass"),
        ({"radius": 1e9}, "mechanism.radius"),
        ({"gravity": -9.8}, "mechanism.gravity"),
        ({"cog_height": "0.1"}, "mechanism.cog_height"),
        ({"alpha1": 1e308}, "mechanism.alpha1"),
        ({"spin": 1.0}, "mechanism.spin"),
    ],
)
def test_invalid_mechanism_parameters(
    client: TestClient, overrides: dict[str, Any], field: str
) -> None:
    body = {**IK_HOME, "angle_unit": "deg", "mechanism": overrides}
    problem(client.post("/v1/ik", json=body), 422, field)


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e400", "-1e999"])
@pytest.mark.parametrize("path", list(VALID))
def test_nan_and_infinity_are_refused(client: TestClient, path: str, token: str) -> None:
    """Python's json reads these tokens (and overflowing literals) as NaN or +-inf."""
    field = POSE_FIELD.get(path, "phi_dot")
    body: dict[str, Any] = dict(VALID[path])
    if path == "/v1/dynamics":
        body["phi"] = body["phi_ddot"] = [[0.0, 0.0]] * 3
    body[field] = [[0.0, 0.0], [0.0, 0.0], [0.0, "TOKEN"]]
    text = json.dumps(body).replace('"TOKEN"', token)
    p = problem(post_raw(client, path, text), 422, field)
    assert p["index"] == 2
    assert p["errors"][0]["pointer"] == f"/{field}/2/1"
    assert p["errors"][0]["type"] == "finite_number"


def test_nan_in_a_mechanism_parameter(client: TestClient) -> None:
    text = '{"orientations": [[0, 0]], "mechanism": {"mass": NaN}}'
    problem(post_raw(client, "/v1/ik", text), 422, "mechanism.mass")


@pytest.mark.parametrize("unit", ["rad", "deg"])
@pytest.mark.parametrize("field", ["phi", "phi_dot", "phi_ddot"])
def test_huge_numbers_are_refused_in_either_unit(client: TestClient, unit: str, field: str) -> None:
    """1e308 is finite JSON, but it would overflow the dynamics: the limits refuse it."""
    body: dict[str, Any] = {**DYNAMICS_HOME, "angle_unit": unit}
    body[field] = [[0.0, 0.0], [0.0, 1e308]]
    for other in {"phi", "phi_dot", "phi_ddot"} - {field}:
        body[other] = [[0.0, 0.0]] * 2
    p = problem(client.post("/v1/dynamics", json=body), 422, field)
    assert p["index"] == 1
    assert "limit" in p["detail"]


@pytest.mark.parametrize("path", ["/v1/ik", "/v1/fk", "/v1/jacobian"])
def test_huge_angles_are_refused(client: TestClient, path: str) -> None:
    field = POSE_FIELD[path]
    body = {field: [[1e308, 0.0]], "angle_unit": "deg"}
    assert problem(client.post(path, json=body), 422, field)["index"] == 0


def test_angle_just_inside_the_limit_is_accepted(client: TestClient) -> None:
    response = client.post("/v1/fk", json={"actuators": [[360.0, 360.0]], "angle_unit": "deg"})
    assert response.status_code == 200
    response = client.post("/v1/fk", json={"actuators": [[360.001, 0.0]], "angle_unit": "deg"})
    problem(response, 422, "actuators")


@pytest.mark.parametrize(
    ("value", "index"),
    [
        ([[1.0, 2.0, 3.0]], 0),
        ([[1.0]], 0),
        ([[0.0, 0.0], []], 1),
        ([1.0, 2.0], 0),
        ([[[0.0, 0.0]]], 0),
        ([[0.0, "1"]], 0),
        ([[0.0, True]], 0),
        ([[0.0, None]], 0),
        ([[0.0, {"x": 1}]], 0),
        ([], None),
        ({"0": [0, 0]}, None),
        ("0,0", None),
        (None, None),
    ],
)
def test_wrong_shapes_and_types(client: TestClient, value: Any, index: int | None) -> None:
    p = problem(client.post("/v1/ik", json={"orientations": value}), 422, "orientations")
    assert p["index"] == index
    assert p["errors"], p
    assert all(e["pointer"].startswith("/orientations") for e in p["errors"])


def test_list_over_the_maximum_length(client: TestClient) -> None:
    p = problem(client.post("/v1/ik", json={"orientations": [[0, 0]] * 10_001}), 422)
    assert p["field"] == "orientations"
    assert p["errors"][0]["type"] == "too_long"


def test_many_violations_are_counted_and_the_first_listed(client: TestClient) -> None:
    text = json.dumps({"orientations": [[0.0, "TOKEN"]] * 500}).replace('"TOKEN"', "NaN")
    p = problem(post_raw(client, "/v1/ik", text), 422, "orientations")
    assert len(p["errors"]) == MAX_REPORTED_ERRORS
    assert "(and 499 more; the first 100 are listed)" in p["detail"]
    assert [e["pointer"] for e in p["errors"][:2]] == ["/orientations/0/1", "/orientations/1/1"]


def test_unequal_lengths_in_dynamics(client: TestClient) -> None:
    body = {**DYNAMICS_HOME, "phi_ddot": [[0.0, 0.0]] * 2}
    p = problem(client.post("/v1/dynamics", json=body), 422, "phi_ddot")
    assert p["index"] == 1
    body = {**DYNAMICS_HOME, "phi": [[0.0, 0.0]] * 2, "phi_ddot": [[0.0, 0.0]] * 2}
    problem(client.post("/v1/dynamics", json=body), 422, "phi_dot")


@pytest.mark.parametrize(
    ("member", "value"),
    [
        ("model", "newton_euler"),
        ("model", None),
        ("gravity", "yes"),
        ("gravity", 1),
        ("angle_unit", "grad"),
        ("working_mode", "mixed"),
        ("working_mode", [1, -1]),
        ("spin", 0.0),
    ],
)
def test_invalid_options(client: TestClient, member: str, value: Any) -> None:
    body = {**DYNAMICS_HOME, member: value}
    problem(client.post("/v1/dynamics", json=body), 422, member)


def test_fk_takes_no_working_mode(client: TestClient) -> None:
    body = {"actuators": [[1.0, 1.0]], "working_mode": "negative"}
    p = problem(client.post("/v1/fk", json=body), 422, "working_mode")
    assert p["errors"][0]["type"] == "extra_forbidden"


@pytest.mark.parametrize(
    "text",
    ['{"orientations": [[0, 0]', "{'orientations': []}", "orientations", "\x00", "{} {}"],
)
def test_invalid_json(client: TestClient, text: str) -> None:
    p = problem(post_raw(client, "/v1/ik", text), 422)
    assert p["field"] is None
    assert p["errors"][0]["type"] == "json_invalid"
    assert "not valid JSON" in p["detail"]


@pytest.mark.parametrize(
    ("content", "content_type"),
    [
        (b"", "application/json"),
        (b"[]", "application/json"),
        (b"42", "application/json"),
        (b'"text"', "application/json"),
    ],
)
def test_bodies_that_are_not_objects(client: TestClient, content: bytes, content_type: str) -> None:
    response = client.post("/v1/ik", content=content, headers={"content-type": content_type})
    problem(response, 422)


@pytest.mark.parametrize(
    "content", [b"[" * 100_000 + b"]" * 100_000, b"\xff\xfe\x00", b'{"a": "\xc3"}']
)
def test_unparsable_bodies_are_bad_requests(client: TestClient, content: bytes) -> None:
    """Python's json parser fails on these with RecursionError or UnicodeDecodeError."""
    response = client.post("/v1/ik", content=content, headers={"content-type": "application/json"})
    assert "could not be parsed" in problem(response, 400)["detail"]


def test_unknown_route_and_method(client: TestClient) -> None:
    p = problem(client.get("/v1/no-such-route"), 404)
    assert p["type"] == "about:blank"
    assert p["title"] == "Not Found"
    response = client.get("/v1/ik")
    p = problem(response, 405)
    assert response.headers["allow"] == "POST"
    assert "allowed: POST" in p["detail"]
    problem(client.post("/v1/mechanism", json={}), 405)


def small_client(limit: int) -> TestClient:
    return TestClient(create_app(Settings(max_body_bytes=limit, warm_up=False)))


def test_body_over_the_declared_limit(client: TestClient) -> None:
    limit = Settings().max_body_bytes
    text = json.dumps(IK_HOME) + " " * limit
    p = problem(post_raw(client, "/v1/ik", text), 413)
    assert p["type"] == TAG + "body-too-large"
    assert p["max_body_bytes"] == limit


def test_streamed_body_over_the_limit_without_content_length() -> None:
    limit = 1000
    chunks = [b'{"orientations": [', *([b"[0, 0], "] * 200), b"[0, 0]]}"]
    with small_client(limit) as client:
        response = client.post(
            "/v1/ik", content=iter(chunks), headers={"content-type": "application/json"}
        )
        assert "content-length" not in response.request.headers
        assert problem(response, 413)["max_body_bytes"] == limit


def test_body_at_the_limit_is_accepted() -> None:
    text = json.dumps(IK_HOME)
    with small_client(len(text) + 10) as client:
        assert post_raw(client, "/v1/ik", text + " " * 10).status_code == 200
        problem(post_raw(client, "/v1/ik", text + " " * 11), 413)


def random_json(rng: np.random.Generator, depth: int = 0) -> Any:
    """A seeded random JSON value, biased to almost-right request members."""
    kind = int(rng.integers(0, 9 if depth < 3 else 5))
    numbers: list[Any] = [0, -1, 1e308, -1e-308, 3.5, 10**30, 40.0, True, None, "1.0", ""]
    if kind == 0:
        return numbers[int(rng.integers(0, len(numbers)))]
    if kind == 1:
        return float(rng.normal(0.0, 30.0))
    if kind == 2:
        return ["rad", "deg", "paper", "negative", "x"][int(rng.integers(0, 5))]
    if kind == 3:
        return [float(x) for x in rng.normal(0.0, 30.0, int(rng.integers(0, 4)))]
    if kind == 4:
        return [[float(x) for x in rng.normal(0.0, 30.0, 2)] for _ in range(rng.integers(0, 3))]
    if kind in (5, 6):
        return [random_json(rng, depth + 1) for _ in range(rng.integers(0, 3))]
    names = [
        "orientations", "actuators", "phi", "phi_dot", "phi_ddot", "angle_unit", "model",
        "gravity", "working_mode", "mechanism", "alpha1", "mass", "beta",
    ]  # fmt: skip
    return {
        names[int(rng.integers(0, len(names)))]: random_json(rng, depth + 1)
        for _ in range(rng.integers(0, 6))
    }


def test_seeded_garbage_never_reaches_the_catch_all(client: TestClient) -> None:
    rng = np.random.default_rng(20261212)
    statuses: set[int] = set()
    for _ in range(400):
        path = list(VALID)[int(rng.integers(0, len(VALID)))]
        body = random_json(rng)
        if isinstance(body, dict) and rng.random() < 0.5:
            body = {**VALID[path], **body}
        response = client.post(path, json=body)
        statuses.add(response.status_code)
        if response.status_code != 200:
            problem(response, response.status_code)
    assert statuses <= {200, 422}
    assert 422 in statuses


def test_a_real_bug_is_a_problem_500_without_details() -> None:
    app = create_app(Settings())

    @app.get("/boom")
    def boom() -> None:
        raise RuntimeError("secret internals")

    with TestClient(app, raise_server_exceptions=False) as client:
        p = problem(client.get("/boom"), 500)
    assert p["type"] == "about:blank"
    assert "secret" not in json.dumps(p)
