"""The service over real HTTP: a uvicorn subprocess on a loopback port (``live_server``),
with its default settings (two solver processes)."""

from __future__ import annotations

import json
import re
import socket
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any
from urllib.parse import urlsplit

import httpx
import numpy as np
import pytest

from api.problems import PROBLEM_MEDIA_TYPE
from api.settings import Settings
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.planning import plan
from planner.problem import PlanInput
from planner.trajectory import Limits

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


# -- POST /v1/plan over HTTP -------------------------------------------------------------------

PLAN_LIMITS = {"torque": [2.5, 2.5], "velocity": [2.0, 2.0]}
HEALTH_LATENCY = 1.0  # [s] /healthz answers within this while the workers are busy
PLAN_REQUESTS = [
    {"waypoints": EQ29_WAYPOINTS.tolist(), "limits": PLAN_LIMITS, "sample_period": 0.01},
    {
        "waypoints": EQ29_WAYPOINTS.tolist(),
        "limits": PLAN_LIMITS,
        "method": "socp",
        "sample_period": 0.01,
    },
    {
        "waypoints": [[0.0, 0.0], [5.0, -5.0], [8.0, 3.0]],
        "angle_unit": "deg",
        "limits": {"torque": [2.0, 2.0], "velocity": [90.0, 90.0]},
        "path": "linear",
        "format": "joint_trajectory",
        "sample_period": 0.02,
    },
    {"waypoints": [[0.0, 0.0], [0.0, 0.0]], "limits": PLAN_LIMITS},  # a 422: duplicates
]
TIMING = re.compile(r"(^|_)time$")  # stats that measure wall-clock time differ run to run


def without_timings(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if not TIMING.search(k)}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def test_plan_equals_the_library(http: httpx.Client) -> None:
    response = http.post("/v1/plan", json=PLAN_REQUESTS[0])
    assert response.status_code == 200, response.text
    result = response.json()
    expected = plan(PlanInput(EQ29_WAYPOINTS, Limits((2.5, 2.5), (2.0, 2.0))))
    assert result["duration"] == pytest.approx(expected.duration, rel=1e-9)
    assert result["verification"]["ok"] is True


def test_plan_as_csv(http: httpx.Client) -> None:
    response = http.post("/v1/plan", json=PLAN_REQUESTS[0], headers={"Accept": "text/csv"})
    assert response.status_code == 200
    assert response.text.startswith("time [s],theta1 [rad],theta2 [rad],")


def test_infeasible_plan_is_a_problem(http: httpx.Client) -> None:
    request = {**PLAN_REQUESTS[0], "limits": {"torque": [0.3, 0.3], "velocity": [2.0, 2.0]}}
    response = http.post("/v1/plan", json=request)
    assert response.status_code == 422
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    assert (response.json()["field"], response.json()["index"]) == ("limits.torque", 0)


def test_concurrent_plans_get_the_serial_answers(http: httpx.Client) -> None:
    serial = [http.post("/v1/plan", json=r) for r in PLAN_REQUESTS]
    with ThreadPoolExecutor(max_workers=2 * len(PLAN_REQUESTS)) as threads:
        together = list(threads.map(lambda r: http.post("/v1/plan", json=r), PLAN_REQUESTS * 2))
    expected = [(r.status_code, without_timings(r.json())) for r in serial]
    assert [status for status, _ in expected] == [200, 200, 200, 422]
    assert [(r.status_code, without_timings(r.json())) for r in together] == expected * 2


def test_the_event_loop_answers_while_the_workers_solve(live_server: str) -> None:
    """Both workers busy on the 73-waypoint circle: /healthz still answers at once."""
    heavy = {
        "waypoints": EQ30_WAYPOINTS.tolist(),
        "limits": PLAN_LIMITS,
        "method": "socp",
        "sample_period": 0.1,
    }
    with httpx.Client(base_url=live_server, timeout=HTTP_TIMEOUT) as client:
        with ThreadPoolExecutor(max_workers=2) as threads:
            # Two different plans: the same one twice would be solved once (api.plan.cache).
            requests = [{**heavy, "sample_period": 0.1 + 0.01 * i} for i in range(2)]
            plans = [threads.submit(client.post, "/v1/plan", json=r) for r in requests]
            time.sleep(0.05)
            latencies = []
            while not all(p.done() for p in plans):
                started = time.monotonic()
                assert client.get("/healthz").status_code == 200
                latencies.append(time.monotonic() - started)
                time.sleep(0.05)
            assert all(p.result().status_code == 200 for p in plans)
    assert latencies, "the plans finished before /healthz was polled"
    assert max(latencies) < HEALTH_LATENCY, latencies
