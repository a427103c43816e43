"""Access control (api.access): with ``SPM_API_TOKEN`` (or ``SPM_API_TOKEN_FILE``) every /v1 route
and the /v1/stream handshake need ``Authorization: Bearer <token>``, compared in constant time;
otherwise 401 problem+json with ``WWW-Authenticate: Bearer``. The probes, the playground and,
unless ``SPM_METRICS_PUBLIC=0``, /metrics stay open. In process, and against a real server
(uvicorn answers a refused WebSocket handshake with the 401 itself)."""

from __future__ import annotations

import base64
import hmac
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from starlette.testclient import WebSocketDenialResponse
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from api import access
from api.main import create_app
from api.problems import PROBLEM_MEDIA_TYPE, TYPE_PREFIX
from api.settings import Settings
from tests.conftest import REPO_ROOT, Server, TestClient, clean_env, free_port, server_process
from tests.conftest import uvicorn_command as command

TOKEN = "s3cret-token-of-the-tests"
AUTHORIZED = {"Authorization": f"Bearer {TOKEN}"}
OPEN_PATHS = ("/healthz", "/readyz", "/", "/static/playground.js", "/docs", "/openapi.json")
HTTP_TIMEOUT = 30.0  # [s]


def bearer_protocol(token: str) -> str:
    """The subprotocol a browser carries the token in: ``bearer.`` + unpadded base64url."""
    return access.BEARER_PROTOCOL + base64.urlsafe_b64encode(token.encode()).decode().rstrip("=")


# the subprotocols the playground offers (api/static/token.js)
OFFERED = [access.STREAM_PROTOCOL, bearer_protocol(TOKEN)]


@pytest.fixture(scope="module")
def guarded() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(api_token=TOKEN, warm_up=False))) as client:
        yield client


def assert_unauthorized(response: httpx.Response, error: bool = False) -> None:
    assert response.status_code == 401
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    challenge = response.headers["www-authenticate"]
    assert challenge.startswith("Bearer ") and 'realm="spm-planner"' in challenge
    assert ('error="invalid_token"' in challenge) is error
    problem = response.json()
    assert problem["type"] == TYPE_PREFIX + "unauthorized" and problem["status"] == 401
    assert TOKEN not in response.text


def test_the_api_needs_the_token(guarded: TestClient) -> None:
    assert_unauthorized(guarded.get("/v1/mechanism"))
    assert_unauthorized(guarded.post("/v1/ik", json={"orientations": [[0, 0]]}))
    wrong = {"Authorization": f"Bearer {TOKEN}x"}
    assert_unauthorized(guarded.get("/v1/mechanism", headers=wrong), error=True)
    assert_unauthorized(guarded.get("/v1/mechanism", headers={"Authorization": TOKEN}))
    basic = {"Authorization": f"Basic {TOKEN}"}
    assert_unauthorized(guarded.get("/v1/mechanism", headers=basic))
    assert guarded.get("/v1/mechanism", headers=AUTHORIZED).status_code == 200
    lower = {"Authorization": f"bearer {TOKEN}"}  # the scheme's case does not matter
    response = guarded.post("/v1/ik", json={"orientations": [[0, 0]]}, headers=lower)
    assert response.status_code == 200
    assert_unauthorized(guarded.get("/v1/no-such-route"))  # nothing said about what exists


def test_probes_playground_docs_and_metrics_stay_open(guarded: TestClient) -> None:
    for path in OPEN_PATHS:
        assert guarded.get(path).status_code == 200, path
    assert guarded.get("/metrics").status_code == 200


def test_the_stream_handshake_needs_the_token(guarded: TestClient) -> None:
    with pytest.raises(WebSocketDenialResponse) as denied:
        with guarded.websocket_connect("/v1/stream"):
            pass
    assert_unauthorized(denied.value)
    # a copy: the TestClient adds its handshake headers to the dict it is given
    with guarded.websocket_connect("/v1/stream", headers=dict(AUTHORIZED)) as ws:
        ws.close()


def test_the_stream_takes_the_token_as_a_subprotocol(guarded: TestClient) -> None:
    """What a browser can send: accepted with spm-planner named back, never the token's."""
    with guarded.websocket_connect("/v1/stream", subprotocols=OFFERED) as ws:
        assert ws.accepted_subprotocol == access.STREAM_PROTOCOL
        ws.close()
    odd = "tök+/=n with spaces"  # any token: base64url keeps it to a subprotocol's characters
    settings = Settings(api_token=odd, warm_up=False)
    with TestClient(create_app(settings)) as client:
        offered = [access.STREAM_PROTOCOL, bearer_protocol(odd)]
        with client.websocket_connect("/v1/stream", subprotocols=offered) as ws:
            ws.close()
    for wrong in (bearer_protocol(TOKEN + "x"), access.BEARER_PROTOCOL + "!not base64!"):
        with pytest.raises(WebSocketDenialResponse) as denied:
            with guarded.websocket_connect("/v1/stream", subprotocols=["spm-planner", wrong]):
                pass
        assert_unauthorized(denied.value, error=True)
    with pytest.raises(WebSocketDenialResponse) as denied:  # without: the detail says how
        with guarded.websocket_connect("/v1/stream", subprotocols=[access.STREAM_PROTOCOL]):
            pass
    assert "bearer." in denied.value.json()["detail"]


def test_http_requests_never_take_the_subprotocol(guarded: TestClient) -> None:
    offered = {"Sec-WebSocket-Protocol": ", ".join(OFFERED)}
    assert_unauthorized(guarded.get("/v1/mechanism", headers=offered))


def test_the_playground_has_a_token_field_and_no_inline_script(guarded: TestClient) -> None:
    """The page (open) asks for the token; token.js sends it on fetch and offers it to the
    stream as OFFERED (tests/api/test_playground_browser.py plans with it in Chromium)."""
    page = guarded.get("/")
    assert 'id="api-token"' in page.text and 'type="password"' in page.text
    assert (
        "<script>" not in page.text
        and "script-src 'self'" in page.headers["content-security-policy"]
    )
    script = guarded.get("/static/token.js")
    assert script.status_code == 200
    for used in ("sessionStorage", "Authorization: `Bearer", access.STREAM_PROTOCOL, "bearer."):
        assert used in script.text, used


def test_metrics_can_be_closed_too() -> None:
    settings = Settings(api_token=TOKEN, metrics_public=False, warm_up=False)
    with TestClient(create_app(settings)) as client:
        assert_unauthorized(client.get("/metrics"))
        assert client.get("/metrics", headers=AUTHORIZED).status_code == 200
        assert client.get("/healthz").status_code == 200
    with pytest.raises(ValueError, match="metrics_public"):
        Settings(metrics_public=False)  # closed to whom? it needs a token


def test_the_token_is_compared_in_constant_time(
    guarded: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    compared: list[tuple[bytes, bytes]] = []
    original = hmac.compare_digest

    def compare_digest(a: bytes, b: bytes) -> bool:
        compared.append((a, b))
        return original(a, b)

    monkeypatch.setattr(access.hmac, "compare_digest", compare_digest)
    guarded.get("/v1/mechanism", headers={"Authorization": "Bearer guess"})
    with pytest.raises(WebSocketDenialResponse):
        with guarded.websocket_connect("/v1/stream", subprotocols=[bearer_protocol("guess2")]):
            pass
    assert compared == [(b"guess", TOKEN.encode()), (b"guess2", TOKEN.encode())]


def test_no_token_no_access_control(client: TestClient) -> None:
    assert client.get("/v1/mechanism").status_code == 200
    assert "securitySchemes" not in client.get("/openapi.json").json()["components"]


def test_the_schema_says_the_api_needs_the_token(guarded: TestClient) -> None:
    schema = guarded.get("/openapi.json").json()
    assert schema["components"]["securitySchemes"]["bearer"] == {"type": "http", "scheme": "bearer"}
    plan = schema["paths"]["/v1/plan"]["post"]
    assert plan["security"] == [{"bearer": []}] and "401" in plan["responses"]
    assert "security" not in schema["paths"]["/healthz"]["get"]


def test_the_token_from_a_file_or_the_environment(tmp_path: Path) -> None:
    secret = tmp_path / "token"
    secret.write_text(f"{TOKEN}\n")  # a mounted secret ends with a newline
    settings = Settings.from_env({"SPM_API_TOKEN_FILE": str(secret), "SPM_METRICS_PUBLIC": "0"})
    assert settings.token() == TOKEN and settings.metrics_public is False
    with TestClient(create_app(settings)) as client:
        assert_unauthorized(client.get("/v1/mechanism"))
        assert client.get("/v1/mechanism", headers=AUTHORIZED).status_code == 200
    assert Settings.from_env({"SPM_API_TOKEN": TOKEN}).token() == TOKEN
    assert TOKEN not in repr(Settings(api_token=TOKEN))
    assert Settings.from_env({"SPM_API_TOKEN": ""}).token() is None  # empty: unset
    with pytest.raises(ValueError, match="both"):
        Settings(api_token=TOKEN, api_token_file=str(secret))
    (tmp_path / "empty").write_text("\n")
    with pytest.raises(ValueError, match="empty"):
        create_app(Settings(api_token_file=str(tmp_path / "empty")))
    with pytest.raises(ValueError, match="SPM_API_TOKEN_FILE"):
        create_app(Settings(api_token_file=str(tmp_path / "missing")))


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A real server with a token (no warm-up: no plan is made here)."""
    port = free_port()
    log = tmp_path_factory.mktemp("access") / "uvicorn.log"
    env = {**clean_env(), "SPM_API_TOKEN": TOKEN, "SPM_WARM_UP": "0", "SPM_WORKERS": "1"}
    with server_process(command(port), port, REPO_ROOT, env, log) as running:
        yield running


@pytest.mark.server
def test_a_real_server_refuses_without_the_token(server: Server) -> None:
    with httpx.Client(base_url=server.url, timeout=HTTP_TIMEOUT) as http:
        assert_unauthorized(http.get("/v1/mechanism"))
        assert http.get("/v1/mechanism", headers=AUTHORIZED).status_code == 200
        for path in OPEN_PATHS:
            assert http.get(path).status_code == 200, path
    url = server.url.replace("http://", "ws://") + "/v1/stream"
    with pytest.raises(InvalidStatus) as refused:
        connect(url, open_timeout=HTTP_TIMEOUT).close()
    assert refused.value.response.status_code == 401
    assert refused.value.response.headers["WWW-Authenticate"].startswith("Bearer")
    with connect(url, additional_headers=AUTHORIZED, open_timeout=HTTP_TIMEOUT) as ws:
        ws.close()
    with connect(url, subprotocols=OFFERED, open_timeout=HTTP_TIMEOUT) as ws:  # a browser's way
        assert ws.subprotocol == access.STREAM_PROTOCOL
        ws.close()
