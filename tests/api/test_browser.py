"""Browser rules (api.browser): the playground under a Content-Security-Policy of its own origin
and no inline script, ``nosniff`` on every answer, CORS closed unless ``SPM_CORS_ORIGINS`` names
the origins it opens to (their preflights answered before the token is asked for)."""

from __future__ import annotations

import re

import pytest

from api.browser import PLAYGROUND_CSP
from api.main import create_app
from api.settings import Settings
from tests.conftest import TestClient

ALLOWED = "https://robots.example.org"
OTHER = "https://elsewhere.example.com"
PLAYGROUND = ("/", "/static/playground.js", "/static/playground.css", "/playground/examples/eq29")


def directives(policy: str) -> dict[str, list[str]]:
    return {d.split()[0]: d.split()[1:] for d in policy.split(";") if d.strip()}


def test_the_playground_is_served_under_its_policy(client: TestClient) -> None:
    for path in PLAYGROUND:
        response = client.get(path)
        assert response.status_code == 200, path
        assert response.headers["content-security-policy"] == PLAYGROUND_CSP
        assert response.headers["x-content-type-options"] == "nosniff"
    policy = directives(PLAYGROUND_CSP)
    assert policy["script-src"] == ["'self'"]  # no inline script, no other origin
    assert policy["default-src"] == ["'self'"] and policy["connect-src"] == ["'self'"]
    assert policy["frame-ancestors"] == ["'none'"] and policy["base-uri"] == ["'none'"]
    assert policy["object-src"] == ["'none'"]
    assert not re.search(r"https?:|\*", PLAYGROUND_CSP)  # no other host, no wildcard
    assert "'unsafe-inline'" not in policy["style-src"] + policy["script-src"]
    assert "'unsafe-eval'" not in PLAYGROUND_CSP


def test_nosniff_everywhere_and_no_policy_on_the_api_docs(client: TestClient) -> None:
    for path in ("/healthz", "/v1/mechanism", "/docs", "/openapi.json", "/v1/no-such-route"):
        response = client.get(path)
        assert response.headers["x-content-type-options"] == "nosniff", path
    assert "content-security-policy" not in client.get("/docs").headers  # Swagger UI is inline
    assert "content-security-policy" not in client.get("/v1/mechanism").headers


def test_cors_is_closed_by_default(client: TestClient) -> None:
    response = client.get("/v1/mechanism", headers={"Origin": OTHER})
    assert response.status_code == 200 and "access-control-allow-origin" not in response.headers
    preflight = client.options(
        "/v1/plan", headers={"Origin": OTHER, "Access-Control-Request-Method": "POST"}
    )
    assert "access-control-allow-origin" not in preflight.headers


@pytest.mark.parametrize("token", [None, "t0ken"], ids=["open", "with a token"])
def test_cors_opens_to_the_origins_named(token: str | None) -> None:
    origins = f"{ALLOWED}, http://localhost:5173"
    settings = Settings(cors_origins=origins, api_token=token, warm_up=False)
    with TestClient(create_app(settings)) as c:
        preflight = c.options(
            "/v1/plan",
            headers={
                "Origin": ALLOWED,
                "Access-Control-Request-Method": "POST",
                "Access-Control-Request-Headers": "authorization, content-type",
            },
        )
        assert preflight.status_code == 200  # before any token is asked for
        assert preflight.headers["access-control-allow-origin"] == ALLOWED
        allowed = preflight.headers["access-control-allow-headers"].lower()
        assert "authorization" in allowed and "content-type" in allowed
        assert "POST" in preflight.headers["access-control-allow-methods"]
        answer = c.get("/v1/mechanism", headers={"Origin": ALLOWED})
        assert answer.status_code == (200 if token is None else 401)
        assert answer.headers["access-control-allow-origin"] == ALLOWED  # a 401 readable too
        assert "x-request-id" in answer.headers["access-control-expose-headers"].lower()
        refused = c.get("/v1/mechanism", headers={"Origin": OTHER})
        assert "access-control-allow-origin" not in refused.headers
        bad = c.options(
            "/v1/plan", headers={"Origin": OTHER, "Access-Control-Request-Method": "POST"}
        )
        assert bad.status_code == 400 and "access-control-allow-origin" not in bad.headers


def test_cors_settings() -> None:
    settings = Settings.from_env({"SPM_CORS_ORIGINS": f" {ALLOWED}/ ,, http://a.test:8080 "})
    assert settings.cors_origin_list == [ALLOWED, "http://a.test:8080"]
    assert Settings().cors_origin_list == []
    with pytest.raises(ValueError, match="cors_origins"):
        Settings(cors_origins="robots.example.org")
