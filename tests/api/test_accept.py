"""api.accept: an Accept header that a route cannot serve is a 406 problem on every route; a
missing Accept, ``*/*`` and a range that covers a served type are served as before."""

from __future__ import annotations

import warnings
from collections.abc import Iterator

import pytest
from fastapi.routing import APIRoute

from api.accept import served
from api.main import create_app
from api.routes import model, plan, workspace
from api.settings import Settings

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

IK = {"orientations": [[0.0, 0.0]]}
WORKSPACE = {"phi_y": [-0.1, 0.1], "phi_x": [-0.1, 0.1], "step": 0.05}
BAD_PLAN = {"waypoints": [[0.0, 0.0]], "limits": {"torque": [1, 1], "velocity": [-1, 1]}}


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(warm_up=False))) as test_client:
        yield test_client


@pytest.mark.parametrize(
    ("method", "path", "body", "accept"),
    [
        ("GET", "/healthz", None, "image/png"),
        ("GET", "/readyz", None, "text/csv"),
        ("GET", "/v1/mechanism", None, "text/html"),
        ("POST", "/v1/ik", IK, "image/png"),
        ("POST", "/v1/workspace", WORKSPACE, "text/csv"),
        ("POST", "/v1/workspace.png", WORKSPACE, "application/json"),
        ("POST", "/v1/plan", BAD_PLAN, "text/html"),
        ("POST", "/v1/plan.csv", BAD_PLAN, "application/json"),
        ("POST", "/v1/plan.png", BAD_PLAN, "text/csv"),
        ("GET", "/v1/mechanism/mjcf", None, "application/json"),
    ],
)
def test_an_accept_the_route_cannot_serve_is_406(
    client: TestClient, method: str, path: str, body: object, accept: str
) -> None:
    response = client.request(method, path, json=body, headers={"Accept": accept})
    assert response.status_code == 406, response.text
    assert response.headers["content-type"] == "application/problem+json"
    problem = response.json()
    assert problem["status"] == 406 and path in problem["detail"] and accept in problem["detail"]


@pytest.mark.parametrize("accept", [None, "", "*/*", "application/*", "application/json;q=0.1"])
def test_json_routes_serve_a_missing_or_covering_accept(
    client: TestClient, accept: str | None
) -> None:
    headers = {} if accept is None else {"Accept": accept}
    assert client.get("/healthz", headers=headers).status_code == 200
    assert client.post("/v1/ik", json=IK, headers=headers).status_code == 200


def test_each_route_serves_its_own_types(client: TestClient) -> None:
    csv = client.post("/v1/plan.csv", json=BAD_PLAN, headers={"Accept": "text/csv"})
    assert csv.status_code == 422  # past the Accept check, refused by the schema
    png = client.post("/v1/plan.png", json=BAD_PLAN, headers={"Accept": "application/octet-stream"})
    assert png.status_code == 422
    xml = client.get("/v1/mechanism/mjcf", headers={"Accept": "text/xml"})
    assert xml.status_code == 200 and xml.text.startswith("<")
    assert client.get("/", headers={"Accept": "text/html"}).status_code == 200


def test_what_each_route_serves() -> None:
    routers = (model.router, plan.router, workspace.router)
    routes = {r.path: r for router in routers for r in router.routes if isinstance(r, APIRoute)}
    assert served(routes["/v1/plan"]) == (
        "application/json",
        "text/csv",
        "image/png",
        "application/x-mcap",
    )
    assert served(routes["/v1/plan.csv"]) == ("text/csv",)
    assert served(routes["/v1/plan.mcap"]) == ("application/x-mcap", "application/octet-stream")
    assert served(routes["/v1/workspace"]) == ("application/json", "image/png")
    assert served(routes["/v1/ik"]) == ("application/json",)
