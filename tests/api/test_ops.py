"""What an operator sees of the real server (``live_server``): readiness, metrics, request ids,
status codes that say what to do, one solve per plan whatever the format, offline docs."""

from __future__ import annotations

import re
import time
import uuid
from html.parser import HTMLParser
from urllib.parse import urlsplit

import httpx
import pytest

from api.limits import RETRY_AFTER
from api.main import create_app
from api.media_type import JSON_MEDIA_TYPE
from api.problems import PROBLEM_MEDIA_TYPE, TYPE_PREFIX
from api.request_id import HEADER
from api.settings import Settings
from tests.conftest import TestClient

HTTP_TIMEOUT = 60.0  # [s]
STARTUP = 120.0  # [s] at most for an in-process app's solver processes to be warm
PLAN = {
    "waypoints": [[0.0, 0.0], [7.0, -5.0], [-4.0, 6.0]],
    "angle_unit": "deg",
    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    "sample_period": 0.02,
}
METRICS = (
    "spm_plan_duration_seconds",
    "spm_plan_queue_seconds",
    "spm_plans_in_flight",
    "spm_worker_restarts_total",
    "spm_plan_gridpoints",
    "spm_plan_cache_total",
    "spm_worker_resident_memory_bytes",
    "process_resident_memory_bytes",
    "process_cpu_seconds_total",
)


@pytest.fixture
def http(live_server: str) -> httpx.Client:  # the tests that take it are the server's
    return httpx.Client(base_url=live_server, timeout=HTTP_TIMEOUT)


def sample(text: str, name: str, labels: str = "") -> float:
    """One sample of the Prometheus text ``text``; 0 if absent."""
    pattern = rf"^{re.escape(name)}{re.escape(labels)} (\S+)$"
    match = re.search(pattern, text, re.M)
    return float(match[1]) if match else 0.0


def test_readyz_once_the_workers_are_warm(http: httpx.Client) -> None:
    ready = http.get("/readyz")
    assert ready.status_code == 200
    assert ready.json() == {"status": "ready", "workers": Settings().workers}
    assert http.get("/healthz").json() == {"status": "ok"}


def test_metrics_count_a_plan_by_method_objective_and_status(http: httpx.Client) -> None:
    labels = '{method="toppra",objective="time",status="200"}'
    before = http.get("/metrics").text
    request = {**PLAN, "sample_period": 0.021}
    assert http.post("/v1/plan", json=request).status_code == 200
    assert http.post("/v1/plan", json=request).headers["x-plan-cache"] == "hit"
    response = http.get("/metrics")
    assert response.headers["content-type"].startswith("text/plain; version=")
    after = response.text
    for name in METRICS:
        assert f"\n# TYPE {name}" in after or name in after, name
    count = "spm_plan_duration_seconds_count"
    assert sample(after, count, labels) == sample(before, count, labels) + 2
    assert sample(after, "spm_plan_cache_total", '{result="miss"}') >= 1
    assert sample(after, "spm_plan_cache_total", '{result="hit"}') >= 1
    assert sample(after, "spm_plan_gridpoints_count", '{method="toppra"}') >= 1
    assert sample(after, "spm_plans_in_flight") == 0
    workers = re.findall(r'^spm_worker_resident_memory_bytes\{worker="(\d)"\} (\S+)$', after, re.M)
    assert len(workers) == Settings().workers
    assert all(50e6 < float(rss) < 4e9 for _, rss in workers)  # a process with numpy and scipy


def test_request_ids(http: httpx.Client) -> None:
    mine = f"client-{uuid.uuid4()}"
    assert http.get("/healthz", headers={HEADER: mine}).headers[HEADER] == mine
    for bad in ("has spaces", "x" * 129, "semi;colon"):
        made = http.get("/healthz", headers={HEADER: bad}).headers[HEADER]
        assert re.fullmatch(r"[0-9a-f]{32}", made), made
    first, second = (http.get("/v1/mechanism").headers[HEADER] for _ in range(2))
    assert first != second
    problem = http.post("/v1/plan", json={**PLAN, "waypoints": [[0, 0], [80, 0]]})
    assert problem.status_code == 422 and problem.headers[HEADER]


def test_a_body_not_declared_as_json_is_415(http: httpx.Client) -> None:
    text = b'{"orientations": [[0, 0]]}'
    for headers in (
        {"content-type": "text/plain"},
        {"content-type": "application/x-www-form-urlencoded"},
    ):
        response = http.post("/v1/ik", content=text, headers=headers)
        assert response.status_code == 415
        assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
        assert response.headers["accept-post"] == JSON_MEDIA_TYPE
        problem = response.json()
        assert problem["type"] == TYPE_PREFIX + "unsupported-media-type"
        assert "Content-Type: application/json" in problem["detail"]
    with_charset = {"content-type": "application/json; charset=utf-8"}
    assert http.post("/v1/ik", content=text, headers=with_charset).status_code == 200


@pytest.mark.parametrize("method", ["collocation", "socp"])
def test_a_plan_past_its_own_time_limit_is_not_a_503(http: httpx.Client, method: str) -> None:
    """Either the best verified plan so far, with stats saying so, or 422 naming time_limit in
    the method's terms; never a 503 (retrying the same request cannot help)."""
    request = {**PLAN, "method": method, "time_limit": 0.001}
    response = http.post("/v1/plan", json=request)
    assert "retry-after" not in response.headers
    if response.status_code == 200:
        stats = response.json()["stats"]
        assert response.json()["verification"]["ok"] is True
        assert "time budget" in stats["fallback_reason"], stats
        return
    assert response.status_code == 422, response.text
    problem = response.json()
    assert (problem["type"], problem["field"]) == (TYPE_PREFIX + "time-limit", "time_limit")
    assert f"'{method}'" in problem["detail"] and "0.001 s" in problem["detail"]


def test_one_solve_per_plan_whatever_the_format(http: httpx.Client) -> None:
    request = {**PLAN, "sample_period": 0.005}
    answers = []
    for accept in ("application/json", "text/csv", "image/png", "application/json"):
        started = time.perf_counter()
        response = http.post("/v1/plan", json=request, headers={"accept": accept})
        answers.append((response, time.perf_counter() - started))
        assert response.status_code == 200, response.text
    cache = [r.headers["x-plan-cache"] for r, _ in answers]
    assert cache == ["miss", "hit", "hit", "hit"]
    assert answers[1][0].headers["content-type"].startswith("text/csv")
    assert answers[2][0].content.startswith(b"\x89PNG")
    assert answers[3][0].content == answers[0][0].content  # the same bytes, rendered once
    duration = answers[0][0].json()["duration"]
    rows = answers[1][0].text.splitlines()[1:]
    assert float(rows[-1].split(",")[0]) == pytest.approx(duration, rel=1e-12)


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.links += [v for k, v in attrs if k in {"src", "href", "spec-url"} and v]


@pytest.mark.parametrize("page", ["/docs", "/redoc"])
def test_docs_are_served_offline(http: httpx.Client, page: str) -> None:
    html = http.get(page)
    assert html.status_code == 200
    assert not re.search(r"(https?:)?//[a-z]", html.text), "the page references another host"
    parser = _Links()
    parser.feed(html.text)
    assert parser.links, html.text
    for link in parser.links:
        assert not urlsplit(link).netloc, link
        asset = http.get(link)
        assert asset.status_code == 200, link
        assert len(asset.content) > 100, link
    if page == "/docs":
        assert '"validatorUrl": null' in html.text  # no call to the online validator
    schema = http.get("/openapi.json").text
    assert not re.search(r"https?://", schema)


def test_readyz_is_503_starting_until_the_workers_are_warm() -> None:
    """In-process: right after start-up the solver processes are still spawning."""
    with TestClient(create_app(Settings(workers=1))) as client:
        first = client.get("/readyz")
        assert client.get("/healthz").status_code == 200  # alive while starting
        deadline = time.monotonic() + STARTUP
        while client.get("/readyz").status_code != 200 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert client.get("/readyz").json() == {"status": "ready", "workers": 1}
    assert first.status_code == 503
    assert first.headers["content-type"] == PROBLEM_MEDIA_TYPE
    assert first.headers["retry-after"] == str(RETRY_AFTER)
    assert (first.json()["type"], first.json()["workers"]) == (TYPE_PREFIX + "starting", 1)


def test_a_500_carries_the_request_id_in_its_header_and_body() -> None:
    app = create_app(Settings(warm_up=False))

    @app.get("/boom")
    def boom() -> None:
        raise RuntimeError("a bug")

    with TestClient(app, raise_server_exceptions=False) as client:
        response = client.get("/boom", headers={HEADER: "req-500"})
    assert response.status_code == 500
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    assert response.headers[HEADER] == "req-500"
    assert response.json()["request_id"] == "req-500"
    assert "a bug" not in response.text  # says nothing about the bug; the log has it
