"""The rate limit (api.rate_limit): a token bucket per client address, 429 problem+json with
``Retry-After`` in whole seconds rounded up; X-Forwarded-For believed only as far as
``SPM_TRUSTED_PROXIES`` says (api.client)."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest
from starlette.testclient import WebSocketDenialResponse

from api.client import client_address
from api.main import create_app
from api.problems import PROBLEM_MEDIA_TYPE, TYPE_PREFIX
from api.rate_limit import TokenBuckets
from api.settings import Settings
from tests.conftest import TestClient

SLOW_RATE = 0.01  # [1/s] one request per 100 s: no token comes back during a test
BURST = 2
PEER = ("198.51.100.7", 50000)  # a documentation address (RFC 5737)


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def test_a_bucket_refills_at_the_rate_up_to_its_burst() -> None:
    clock = Clock()
    buckets = TokenBuckets(rate=1.0, burst=2.0, clock=clock)
    assert [buckets.take("a"), buckets.take("a")] == [0.0, 0.0]
    assert buckets.take("a") == pytest.approx(1.0)  # empty: a token in 1 s
    clock.now += 0.25
    assert buckets.take("a") == pytest.approx(0.75)  # nothing taken while refused
    assert buckets.take("b") == 0.0  # every client its own bucket
    clock.now += 0.75
    assert buckets.take("a") == 0.0
    clock.now += 100.0  # idle: full again, never more than the burst
    assert [buckets.take("a") for _ in range(3)][2] == pytest.approx(1.0)
    slow = TokenBuckets(rate=0.25, burst=1.0, clock=clock)
    assert (slow.take("a"), slow.take("a")) == (0.0, pytest.approx(4.0))


def test_the_buckets_forget_clients_past_their_bound() -> None:
    clock = Clock()
    buckets = TokenBuckets(rate=1.0, burst=2.0, clock=clock, max_clients=10)
    for i in range(100):  # each empties its bucket
        buckets.take(f"client {i}")
        buckets.take(f"client {i}")
        clock.now += 0.01
    assert len(buckets) <= 10
    assert buckets.take("client 99") > 0.0  # the most recent are kept: still empty
    with pytest.raises(ValueError, match="rate"):
        TokenBuckets(rate=0.0, burst=2.0)


@pytest.fixture
def limited() -> Iterator[TestClient]:
    settings = Settings(rate_limit=SLOW_RATE, rate_burst=BURST, warm_up=False)
    with TestClient(create_app(settings), client=PEER) as client:
        yield client


def assert_limited(response: httpx.Response, retry_after: int) -> None:
    assert response.status_code == 429
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    assert response.headers["retry-after"] == str(retry_after)
    problem = response.json()
    assert problem["type"] == TYPE_PREFIX + "rate-limited" and problem["status"] == 429
    assert PEER[0] in problem["detail"]
    assert problem["retry_after"] == retry_after  # what a stream frame's problem says too


def test_past_the_burst_a_client_gets_429_with_retry_after(limited: TestClient) -> None:
    for _ in range(BURST):
        assert limited.get("/v1/mechanism").status_code == 200
    assert_limited(limited.get("/v1/mechanism"), retry_after=100)  # 1 / SLOW_RATE, rounded up
    assert_limited(limited.post("/v1/ik", json={"orientations": [[0, 0]]}), retry_after=100)
    for path in ("/healthz", "/readyz", "/metrics", "/", "/docs"):  # not counted
        assert limited.get(path).status_code == 200, path
    with pytest.raises(WebSocketDenialResponse) as denied:
        with limited.websocket_connect("/v1/stream"):
            pass
    assert_limited(denied.value, retry_after=100)
    other = TestClient(limited.app, client=("203.0.113.9", 1))  # its own bucket
    assert other.get("/v1/mechanism").status_code == 200


def test_x_forwarded_for_is_not_believed_by_default(limited: TestClient) -> None:
    for i in range(BURST):
        forged = {"X-Forwarded-For": f"192.0.2.{i}"}
        assert limited.get("/v1/mechanism", headers=forged).status_code == 200
    assert_limited(limited.get("/v1/mechanism", headers={"X-Forwarded-For": "192.0.2.99"}), 100)


def test_a_trusted_proxy_names_the_client() -> None:
    settings = Settings(rate_limit=SLOW_RATE, rate_burst=1, trusted_proxies=1, warm_up=False)
    with TestClient(create_app(settings), client=PEER) as proxy:
        alice = {"X-Forwarded-For": "192.0.2.1"}
        assert proxy.get("/v1/mechanism", headers=alice).status_code == 200
        assert proxy.get("/v1/mechanism", headers=alice).status_code == 429
        # a client's own X-Forwarded-For comes first, the proxy appends what it saw: bob
        forged = {"X-Forwarded-For": "192.0.2.1, 192.0.2.2"}
        assert proxy.get("/v1/mechanism", headers=forged).status_code == 200
        assert proxy.get("/v1/mechanism").status_code == 200  # none: the proxy itself


def test_client_addresses() -> None:
    scope = {"client": ("10.0.0.1", 1), "headers": [(b"x-forwarded-for", b"1.1.1.1, 2.2.2.2")]}
    assert client_address(scope) == "10.0.0.1"
    assert client_address(scope, 1) == "2.2.2.2"
    assert client_address(scope, 2) == "1.1.1.1"
    assert client_address(scope, 5) == "1.1.1.1"  # fewer hops than proxies: the farthest
    assert client_address({"headers": []}) == "unknown"


def test_a_wrong_token_costs_a_request_too() -> None:
    settings = Settings(api_token="t", rate_limit=SLOW_RATE, rate_burst=BURST, warm_up=False)
    with TestClient(create_app(settings), client=PEER) as client:
        wrong = {"Authorization": "Bearer guess"}
        assert [client.get("/v1/mechanism", headers=wrong).status_code for _ in range(3)] == [
            401,
            401,
            429,
        ]


def test_rate_settings() -> None:
    settings = Settings.from_env({"SPM_RATE_LIMIT": "5"})
    assert (settings.rate_limit, settings.burst) == (5.0, 10.0)  # 2 s of the rate
    assert Settings.from_env({"SPM_RATE_LIMIT": "0.1"}).burst == 1.0  # at least one request
    assert Settings.from_env({"SPM_RATE_LIMIT": "5", "SPM_RATE_BURST": "3"}).burst == 3.0
    assert Settings.from_env({"SPM_TRUSTED_PROXIES": "2"}).trusted_proxies == 2
    for name, raw in (("SPM_RATE_LIMIT", "-1"), ("SPM_RATE_LIMIT", "inf"), ("SPM_RATE_BURST", "x")):
        with pytest.raises(ValueError, match=name.removeprefix("SPM_").lower() + "|" + name):
            Settings.from_env({name: raw})
    with pytest.raises(ValueError, match="rate_burst"):
        Settings(rate_limit=1.0, rate_burst=0.5)
    assert Settings().rate_limit == 0.0  # off by default
