"""``/v1/stream``: the WebSocket session of plan requests, in-process and on the real server.

Every answer is compared with what ``POST /v1/plan`` answers for the same request (the plan's
very bytes, the same problem), but a collocation plan the session started from its last
optimum (planner.warm_start): the same optimum, to 1e-4. Latest wins is checked without
timing: the app's ``SolverPool.run`` is held at its first call (``HeldPool``) until the test
has sent the frames that must find it busy. Every wait is bounded (WAIT).
"""

from __future__ import annotations

import asyncio
import itertools
import json
import queue
import re
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from fastapi import FastAPI
from starlette.testclient import WebSocketTestSession
from starlette.websockets import WebSocketDisconnect
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from api.limits import DEFAULT_MAX_TIME_LIMIT
from api.main import create_app
from api.plan.pool import SolverPool
from api.problems import TYPE_PREFIX
from api.routes.stream import GOING_AWAY, SUPERSEDED, TRY_AGAIN_LATER
from api.settings import Settings
from benchmarks.replan.task import plan_request
from planner.model.kinematics import inverse_kinematics
from tests.conftest import (
    REPO_ROOT,
    TestClient,
    clean_env,
    free_port,
    server_process,
    uvicorn_command,
)

WAIT = 120.0  # [s] longest wait for any one frame, solver start-up included
# 3-waypoint toppra plans, each a little different (a new solve, not the cache's)
_FRESH = itertools.count(1)
STREAM = "/v1/stream"
API_DOC = REPO_ROOT / "docs" / "api.md"
DOC_SECTION = "## Streaming: `/v1/stream`"


def plan_body(**extra: Any) -> dict[str, Any]:
    """A plan request that no other test asks for (its last waypoint moved a little)."""
    k = next(_FRESH)
    return {
        "waypoints": [[0.0, 0.0], [7.0, -5.0], [-4.0, 6.0 + 0.01 * k]],
        "angle_unit": "deg",
        "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
        "sample_period": 0.02,
        **extra,
    }


def receive_text(ws: WebSocketTestSession, timeout: float = WAIT) -> str:
    """The next text frame of ``ws``; fails the test after ``timeout`` [s] (a
    WebSocketDisconnect for a close)."""
    box: queue.Queue[str | BaseException] = queue.Queue()

    def read() -> None:
        try:
            box.put(ws.receive_text())
        except BaseException as exc:  # handed to the test's thread
            box.put(exc)

    threading.Thread(target=read, daemon=True).start()
    try:
        got = box.get(timeout=timeout)
    except queue.Empty:
        pytest.fail(f"no frame within {timeout} s")
    if isinstance(got, BaseException):
        raise got
    return got


def receive(ws: WebSocketTestSession) -> dict[str, Any]:
    frame: dict[str, Any] = json.loads(receive_text(ws))
    return frame


def ws_url(base_url: str) -> str:
    return "ws://" + base_url.removeprefix("http://") + STREAM


def doc_block(kind: str) -> str:
    """The first ``kind`` block of docs/api.md's streaming section."""
    section = API_DOC.read_text().split(DOC_SECTION, 1)[1]
    match = re.search(rf"^```{kind}\n(.*?)^```", section, re.S | re.M)
    assert match, f"no {kind} block in {DOC_SECTION}"
    return match[1]


def sample(text: str, name: str, labels: str = "") -> float:
    """One sample of the Prometheus text ``text``; 0 if absent."""
    match = re.search(rf"^{re.escape(name)}{re.escape(labels)} (\S+)$", text, re.M)
    return float(match[1]) if match else 0.0


class HeldPool:
    """A SolverPool's ``run`` that holds its first call until ``release`` is set."""

    def __init__(self, pool: SolverPool) -> None:
        self.real_run = pool.run
        self.started = threading.Event()  # the first call has begun (and is held)
        self.release = threading.Event()

    async def run(self, *args: Any, **kwargs: Any) -> Any:
        if not self.started.is_set():
            self.started.set()
            await asyncio.to_thread(self.release.wait, WAIT)  # the loop runs on meanwhile
        return await self.real_run(*args, **kwargs)


def hold(app: FastAPI, monkeypatch: pytest.MonkeyPatch) -> HeldPool:
    """Hold the first solve of ``app`` (see HeldPool)."""
    pool: SolverPool = app.state.plans.pool
    held = HeldPool(pool)
    monkeypatch.setattr(pool, "run", held.run)
    return held


@pytest.fixture(scope="module")
def app() -> FastAPI:
    return create_app(Settings(workers=1, warm_up=False))


@pytest.fixture(scope="module")
def client(app: FastAPI) -> Iterator[TestClient]:
    """One app, with its lifespan and one solver process, for the whole module."""
    with TestClient(app) as test_client:
        yield test_client


# -- the frames ------------------------------------------------------------------------------


@pytest.mark.parametrize("frame_format", ["default", "joint_trajectory"])
def test_a_plan_frame_holds_the_body_post_answers(client: TestClient, frame_format: str) -> None:
    body = plan_body(format=frame_format)
    with client.websocket_connect(STREAM) as ws:
        ws.send_json({**body, "id": "first"})
        text = receive_text(ws)
    post = client.post("/v1/plan", json=body)
    assert post.status_code == 200, post.text
    assert text == '{"id":"first","status":200,"plan":' + post.text + "}"  # the same bytes
    frame = json.loads(text)
    assert frame["plan"] == post.json()
    if frame_format == "default":
        assert frame["plan"]["verification"]["ok"] is True


@pytest.mark.parametrize("frame_id", ["a string", 7, -2.5, 10**30])
def test_the_id_is_echoed(client: TestClient, frame_id: str | float) -> None:
    with client.websocket_connect(STREAM) as ws:
        ws.send_json({**plan_body(sample_period=0.05), "id": frame_id})
        frame = receive(ws)
        ws.send_json(plan_body(sample_period=0.05))  # no id: null
        unnamed = receive(ws)
    assert (frame["id"], frame["status"]) == (frame_id, 200)
    assert (unnamed["id"], unnamed["status"]) == (None, 200)


@pytest.mark.parametrize("frame_id", [None, True, [1], {"a": 1}])
def test_an_id_that_is_not_a_string_or_number_is_a_422(
    client: TestClient, frame_id: object
) -> None:
    with client.websocket_connect(STREAM) as ws:
        ws.send_json({**plan_body(), "id": frame_id})
        frame = receive(ws)
    assert (frame["id"], frame["status"]) == (None, 422)
    assert (frame["problem"]["field"], frame["problem"]["errors"][0]["pointer"]) == ("id", "/id")


def test_an_unreachable_waypoint_is_the_post_s_422(client: TestClient) -> None:
    body = plan_body()
    body["waypoints"][1] = [80.0, 0.0]
    with client.websocket_connect(STREAM) as ws:
        ws.send_json({**body, "id": 11})
        frame = receive(ws)
    post = client.post("/v1/plan", json=body)
    assert (frame["id"], frame["status"], post.status_code) == (11, 422, 422)
    assert frame["problem"] == post.json()
    problem = frame["problem"]
    assert (problem["type"], problem["field"], problem["index"]) == (
        TYPE_PREFIX + "unreachable",
        "waypoints",
        1,
    )
    assert "(80, 0) deg" in problem["detail"]  # in the request's unit


# [s] the plans' budget: the loop's 5 s is not enough for a first plan that builds its NLP in
# CasADi's virtual machine (the suite's servers build none at their start) on a loaded machine:
# 6.7 s measured under 3 test processes on 2 cores, answered by a fallback (2026-12-22)
COLLOCATION_TIME_LIMIT = DEFAULT_MAX_TIME_LIMIT  # the service's largest by default


def collocation_body(target: list[float]) -> dict[str, Any]:
    """A re-plan of benchmarks.replan's collocation loop: rest at home, one target [rad]
    (with COLLOCATION_TIME_LIMIT)."""
    home = inverse_kinematics(np.zeros((1, 2)))[0]
    body = plan_request("collocation", home, np.zeros(2), np.zeros(2), np.array([target]))
    return {**body, "time_limit": COLLOCATION_TIME_LIMIT}


def test_a_session_starts_each_collocation_plan_from_its_last_optimum(
    client: TestClient,
) -> None:
    """planner.warm_start: the session's second plan starts from its first's optimum (a POST
    of the same body, from the guide: the same optimum, found in fewer iterations)."""
    first, second = collocation_body([0.10, -0.05]), collocation_body([0.12, -0.03])
    with client.websocket_connect(STREAM) as ws:
        ws.send_json({**first, "id": 1})
        one = receive(ws)
        ws.send_json({**second, "id": 2})
        two = receive(ws)
    post = client.post("/v1/plan", json=second)
    assert (one["status"], two["status"], post.status_code) == (200, 200, 200)
    stats, cold = two["plan"]["stats"], post.json()["stats"]
    plans = (one["plan"], two["plan"], post.json())
    assert [p.get("fallback") for p in plans] == [None] * 3, [p["stats"] for p in plans]
    assert one["plan"]["stats"]["initial_point"] == cold["initial_point"] == "guide"
    assert stats["initial_point"] == "warm_start"
    assert two["plan"]["verification"]["ok"] is True
    assert two["plan"]["duration"] == pytest.approx(post.json()["duration"], rel=1e-4)
    assert stats["total_iterations"] < cold["total_iterations"]


@pytest.mark.parametrize(
    ("text", "status"),
    [
        ("{not json", 422),
        ("[1, 2]", 422),
        ('{"waypoints": 1}', 422),
        (
            '{"waypoints": [[0, 0], [0, NaN]], "limits": {"torque": [1, 1], "velocity": [1, 1]}}',
            422,
        ),
        (json.dumps({"waypoints": [[0, 0], [0.1, 0]], "limits": {}, "extra": 1}), 422),
        ("[" * 100_000, 400),  # nested too deeply for JSON's reader
    ],
    ids=["not-json", "array", "waypoints", "nan", "extra", "deep"],
)
def test_a_malformed_frame_gets_the_post_s_problem_and_the_session_goes_on(
    client: TestClient, text: str, status: int
) -> None:
    post = client.post("/v1/plan", content=text, headers={"Content-Type": "application/json"})
    with client.websocket_connect(STREAM) as ws:
        ws.send_text(text)
        refused = receive(ws)
        ws.send_json({**plan_body(), "id": "next"})
        served = receive(ws)
    assert post.status_code == status
    assert (refused["id"], refused["status"]) == (None, status)
    assert refused["problem"] == post.json()
    assert (served["id"], served["status"]) == ("next", 200)


def test_an_empty_frame_is_not_json(client: TestClient) -> None:
    """(POST answers an empty body 422 ``missing``; a frame is never absent.)"""
    with client.websocket_connect(STREAM) as ws:
        ws.send_text("")
        refused = receive(ws)
    assert (refused["id"], refused["status"]) == (None, 422)
    assert refused["problem"]["errors"][0]["type"] == "json_invalid"


def test_a_binary_frame_is_a_400_and_the_session_goes_on(client: TestClient) -> None:
    with client.websocket_connect(STREAM) as ws:
        ws.send_bytes(json.dumps(plan_body()).encode())
        refused = receive(ws)
        ws.send_json({**plan_body(), "id": 2})
        served = receive(ws)
    assert (refused["id"], refused["status"], refused["problem"]["status"]) == (None, 400, 400)
    assert "text frame" in refused["problem"]["detail"]
    assert (served["id"], served["status"]) == (2, 200)


def test_mcap_is_not_a_format(client: TestClient) -> None:
    with client.websocket_connect(STREAM) as ws:
        ws.send_json({**plan_body(format="mcap"), "id": "bag"})
        frame = receive(ws)
    assert (frame["id"], frame["status"]) == ("bag", 422)
    assert (frame["problem"]["type"], frame["problem"]["field"]) == (
        TYPE_PREFIX + "invalid-input",
        "format",
    )


class Clock:
    """A monotonic clock that moves only when told: the rate limit's buckets' ``clock``."""

    def __init__(self) -> None:
        self.now = 1000.0  # [s]

    def __call__(self) -> float:
        return self.now


def assert_rate_limited(frame: dict[str, Any], frame_id: object, retry_after: int) -> None:
    assert (frame["id"], frame["status"]) == (frame_id, 429)
    problem = frame["problem"]
    assert (problem["type"], problem["status"]) == (TYPE_PREFIX + "rate-limited", 429)
    assert problem["retry_after"] == retry_after


def test_each_frame_takes_a_token_of_the_rate_limit() -> None:
    """A frame past the limit is a 429 with retry_after, the session goes on, and once the
    bucket has refilled a frame is planned again."""
    app = create_app(Settings(workers=1, warm_up=False, rate_limit=1.0, rate_burst=2))
    clock = Clock()
    app.state.rate_limit.clock = clock
    with TestClient(app) as client, client.websocket_connect(STREAM) as ws:  # the handshake: 1
        ws.send_json({**plan_body(), "id": 1})
        first = receive(ws)
        ws.send_json({**plan_body(), "id": 2})
        limited = receive(ws)
        ws.send_bytes(b"not even text")  # refused by the limit first: no id to read
        binary = receive(ws)
        clock.now += 1.0  # one token back
        ws.send_json({**plan_body(), "id": 3})
        again = receive(ws)
        over_http = client.get("/v1/mechanism")  # the same bucket
    assert (first["id"], first["status"]) == (1, 200)
    assert_rate_limited(limited, 2, retry_after=1)
    assert_rate_limited(binary, None, retry_after=1)
    assert (again["id"], again["status"]) == (3, 200)
    assert over_http.status_code == 429 and over_http.json()["retry_after"] == 1


def test_a_frame_over_the_body_limit_is_a_413() -> None:
    limit = 2048  # [B]
    with TestClient(create_app(Settings(max_body_bytes=limit, warm_up=False))) as client:
        with client.websocket_connect(STREAM) as ws:
            ws.send_text(json.dumps({**plan_body(), "id": "x" * limit}))
            frame = receive(ws)
            ws.send_text("é" * (limit // 2 + 1))  # fewer characters than the limit, more bytes
            multibyte = receive(ws)
    for answer in (frame, multibyte):
        assert (answer["id"], answer["status"]) == (None, 413)
        assert answer["problem"]["type"] == TYPE_PREFIX + "body-too-large"
        assert answer["problem"]["max_body_bytes"] == limit


# -- latest wins ------------------------------------------------------------------------------


def test_latest_wins(app: FastAPI, client: TestClient, monkeypatch: pytest.MonkeyPatch) -> None:
    """1 is being solved (held) when 2 and 3 arrive: 3 replaces 2, which is never solved."""
    held = hold(app, monkeypatch)
    bodies = {k: plan_body() for k in (1, 2, 3)}
    before = client.get("/metrics").text
    with client.websocket_connect(STREAM) as ws:
        ws.send_json({**bodies[1], "id": 1})
        assert held.started.wait(WAIT), "the first plan never reached the solver"
        ws.send_json({**bodies[2], "id": 2})
        ws.send_json({**bodies[3], "id": 3})
        superseded = receive(ws)  # sent when 3 arrived, while 1 is held
        held.release.set()
        first, third = receive(ws), receive(ws)
    assert superseded == {"id": 2, "status": SUPERSEDED}
    assert (first["id"], first["status"]) == (1, 200)
    assert (third["id"], third["status"]) == (3, 200)
    assert first["plan"] == client.post("/v1/plan", json=bodies[1]).json()
    assert third["plan"] == client.post("/v1/plan", json=bodies[3]).json()
    after = client.get("/metrics").text
    label = f'{{status="{SUPERSEDED}"}}'
    assert sample(after, "spm_stream_updates_total", label) == (
        sample(before, "spm_stream_updates_total", label) + 1
    )
    assert sample(after, "spm_stream_updates_total", '{status="200"}') == (
        sample(before, "spm_stream_updates_total", '{status="200"}') + 2
    )
    # 2 was never solved: asking for it now is a miss of the cache, not a hit
    assert client.post("/v1/plan", json=bodies[2]).headers["x-plan-cache"] == "miss"


# -- drain -------------------------------------------------------------------------------------


def test_draining_refuses_new_frames_and_sessions_then_closes_1001(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    app = create_app(Settings(workers=1, warm_up=False))
    with TestClient(app) as client:
        drain = app.state.plans.drain
        held = hold(app, monkeypatch)
        with client.websocket_connect(STREAM) as ws:
            ws.send_json({**plan_body(), "id": "in progress"})
            assert held.started.wait(WAIT), "the first plan never reached the solver"
            client.portal.call(drain.begin)
            ws.send_json({**plan_body(), "id": "late"})
            late = receive(ws)
            with client.websocket_connect(STREAM) as refused:
                with pytest.raises(WebSocketDisconnect) as refusal:
                    receive_text(refused)
            closing = client.portal.start_task_soon(drain.close_sessions, WAIT)
            held.release.set()
            finished = receive(ws)  # the frame in progress is answered, then the close
            with pytest.raises(WebSocketDisconnect) as close:
                receive_text(ws)
            assert closing.result(timeout=WAIT) is True
    assert (late["id"], late["status"]) == ("late", 503)
    assert late["problem"]["type"] == TYPE_PREFIX + "draining"
    assert refusal.value.code == TRY_AGAIN_LATER
    assert (finished["id"], finished["status"]) == ("in progress", 200)
    assert close.value.code == GOING_AWAY


# -- the real server ---------------------------------------------------------------------------


@pytest.mark.server
def test_a_session_on_the_real_server(live_server: str) -> None:
    http = httpx.Client(base_url=live_server, timeout=WAIT)
    before = http.get("/metrics").text
    body = plan_body()
    with connect(ws_url(live_server), open_timeout=WAIT, close_timeout=WAIT) as ws:
        ws.send(json.dumps({**body, "id": "live"}))
        text = ws.recv(timeout=WAIT)
        ws.send("{not json")
        refused = json.loads(ws.recv(timeout=WAIT))
    post = http.post("/v1/plan", json=body)
    assert text == '{"id":"live","status":200,"plan":' + post.text + "}"
    assert (refused["status"], refused["problem"]["type"]) == (422, TYPE_PREFIX + "invalid-input")
    after = http.get("/metrics").text
    for name, labels, more in [
        ("spm_stream_sessions_total", "", 1),
        ("spm_stream_updates_total", '{status="200"}', 1),
        ("spm_stream_updates_total", '{status="422"}', 1),
        ("spm_stream_update_seconds_count", "", 2),
    ]:
        assert sample(after, name, labels) == sample(before, name, labels) + more, name
    deadline = time.monotonic() + WAIT  # the server sees the close a moment after the client

    def still_open() -> float:
        return sample(http.get("/metrics").text, "spm_stream_sessions_open")

    while still_open() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert still_open() == 0


@pytest.mark.server
def test_the_documented_client_prints_what_the_docs_show(
    live_server: str, capsys: pytest.CaptureFixture[str]
) -> None:
    namespace: dict[str, Any] = {"__name__": "replan"}  # a module, not the script: no call
    exec(compile(doc_block("python"), str(API_DOC), "exec"), namespace)
    namespace["replan"](ws_url(live_server))
    assert capsys.readouterr().out.splitlines() == doc_block("text").splitlines()


@pytest.mark.server
def test_the_rate_limit_on_a_real_session(tmp_path: Path) -> None:
    """A server with SPM_RATE_LIMIT: the handshake and two frames take the burst of 3, the third
    frame is a 429 with retry_after and leaves the waiting plan in its slot."""
    port = free_port()
    env = {**clean_env(), "SPM_WORKERS": "1", "SPM_WARM_UP": "0"}
    env |= {"SPM_RATE_LIMIT": "0.01", "SPM_RATE_BURST": "3"}  # no token back during the test
    log = tmp_path / "uvicorn.log"
    with server_process(uvicorn_command(port), port, REPO_ROOT, env, log) as server:
        with connect(ws_url(server.url), open_timeout=WAIT, close_timeout=WAIT) as ws:
            for frame_id in ("a", "b", "c"):
                ws.send(json.dumps({**plan_body(), "id": frame_id}))
            frames = [json.loads(ws.recv(timeout=WAIT)) for _ in range(3)]
    by_id = {frame["id"]: frame for frame in frames}
    assert (by_id["a"]["status"], by_id["b"]["status"]) == (200, 200)
    assert_rate_limited(by_id["c"], "c", retry_after=100)  # 1 / 0.01 s


@pytest.mark.server
def test_sigterm_closes_an_open_session_with_1001(tmp_path: Path) -> None:
    port = free_port()
    env = {**clean_env(), "SPM_WORKERS": "1", "SPM_WARM_UP": "0"}
    log = tmp_path / "uvicorn.log"
    with server_process(uvicorn_command(port), port, REPO_ROOT, env, log) as server:
        with connect(ws_url(server.url), open_timeout=WAIT, close_timeout=WAIT) as ws:
            ws.send(json.dumps({**plan_body(), "id": "before"}))
            answered = json.loads(ws.recv(timeout=WAIT))
            server.process.send_signal(signal.SIGTERM)
            with pytest.raises(ConnectionClosed) as closed:
                ws.recv(timeout=WAIT)
        server.process.wait(timeout=WAIT)
    assert (answered["id"], answered["status"]) == ("before", 200)
    assert closed.value.rcvd is not None
    assert closed.value.rcvd.code == GOING_AWAY
