"""The service over real HTTP: a uvicorn subprocess on a loopback port (``live_server``)."""

from __future__ import annotations

import json
import socket
from urllib.parse import urlsplit

import httpx
import numpy as np
import pytest

from api.problems import PROBLEM_MEDIA_TYPE
from api.settings import Settings

pytestmark = pytest.mark.server

HOME_THETA_DEG = 56.2219139  # [deg] theta1 = theta2 at the home pose, Table 1
HTTP_TIMEOUT = 30.0  # [s] per request to the local server


@pytest.fixture
def http(live_server: str) -> httpx.Client:
    return httpx.Client(base_url=live_server, timeout=HTTP_TIMEOUT)


def test_healthz_and_mechanism(http: httpx.Client) -> None:
    assert http.get("/healthz").json() == {"status": "ok"}
    info = http.get("/v1/mechanism").json()
    assert info["parameters"]["beta"]["default_deg"] == pytest.approx(36.87, rel=1e-12)
    assert info["limits"]["max_body_bytes"] == Settings().max_body_bytes


def test_ik_then_fk(http: httpx.Client) -> None:
    phi = [[0.0, 0.0], [10.0, 5.0], [-8.0, 12.0]]
    ik = http.post("/v1/ik", json={"orientations": phi, "angle_unit": "deg"})
    assert ik.status_code == 200
    theta = ik.json()["actuators"]
    np.testing.assert_allclose(theta[0], [HOME_THETA_DEG] * 2, rtol=1e-7)
    fk = http.post("/v1/fk", json={"actuators": theta, "angle_unit": "deg"})
    np.testing.assert_allclose(fk.json()["orientations"], phi, atol=1e-8)


def test_dynamics(http: httpx.Client) -> None:
    body = {"phi": [[0.1, 0.0]], "phi_dot": [[0.0, 0.0]], "phi_ddot": [[0.0, 0.0]]}
    torque = http.post("/v1/dynamics", json=body).json()["torque"]
    assert torque[0][1] == pytest.approx(0.0, abs=1e-12)  # phi_x = 0: actuator 2 holds nothing
    assert abs(torque[0][0]) > 0.01


def test_unreachable_pose_is_a_problem(http: httpx.Client) -> None:
    response = http.post("/v1/ik", json={"orientations": [[0, 0], [40, 0]], "angle_unit": "deg"})
    assert response.status_code == 422
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    problem = response.json()
    assert (problem["field"], problem["index"]) == ("orientations", 1)


def test_nan_token_over_the_wire(http: httpx.Client) -> None:
    response = http.post(
        "/v1/ik",
        content=b'{"orientations": [[NaN, 0]]}',
        headers={"content-type": "application/json"},
    )
    assert response.status_code == 422
    assert response.json()["errors"][0]["pointer"] == "/orientations/0/0"


def test_body_over_the_limit_is_413(http: httpx.Client) -> None:
    """The whole body is sent; the server answers 413 and drops the rest."""
    limit = Settings().max_body_bytes
    body = json.dumps({"orientations": [[0.0, 0.0]]}).encode() + b" " * limit
    response = http.post("/v1/ik", content=body, headers={"content-type": "application/json"})
    assert response.status_code == 413
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    assert response.json()["max_body_bytes"] == limit
    assert http.get("/healthz").status_code == 200


def test_declared_length_over_the_limit_is_refused_before_the_body(live_server: str) -> None:
    """Only the headers are sent: the 413 must come without waiting for a body."""
    url = urlsplit(live_server)
    assert url.hostname is not None and url.port is not None
    request = (
        "POST /v1/ik HTTP/1.1\r\n"
        f"Host: {url.netloc}\r\n"
        "Content-Type: application/json\r\n"
        f"Content-Length: {10 * Settings().max_body_bytes}\r\n"
        "\r\n"
    )
    with socket.create_connection((url.hostname, url.port), timeout=HTTP_TIMEOUT) as sock:
        sock.sendall(request.encode())
        status_line = sock.makefile("rb").readline()
    assert status_line.startswith(b"HTTP/1.1 413"), status_line
