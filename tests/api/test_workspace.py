"""POST /v1/workspace, the on_unreachable option of /v1/ik and /v1/jacobian, and the playground's
static routes (everything from this service, nothing from another host)."""

from __future__ import annotations

import math
import re
import tomllib
import warnings
from collections.abc import Iterator
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from api.main import create_app
from api.routes.playground import ASSETS, EXAMPLES
from api.routes.workspace import MAX_WORKSPACE_CELLS
from api.schemas import PlanRequest
from api.settings import Settings
from planner import Mechanism, WorkingMode
from planner.model.workspace import REASONS, workspace_grid

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

DEG = math.pi / 180.0
REPO_ROOT = Path(__file__).resolve().parents[2]
OWN = {"alpha1": 30, "alpha2": 35, "beta": 40}  # [deg] a mechanism other than Table 1
# Anything that would make a browser fetch from another host: a scheme-relative or absolute URL.
FOREIGN = re.compile(r"(?:https?:|wss?:|ftp:)?//[A-Za-z0-9.-]+\.[A-Za-z]{2,}|url\(\s*['\"]?https?:")


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=1, warm_up=False))) as test_client:
        yield test_client


def grid_request(**extra: Any) -> dict[str, Any]:
    return {"angle_unit": "deg", "phi_y": [-20, 20], "phi_x": [-20, 20], "step": 0.25, **extra}


def test_workspace_of_table1(client: TestClient) -> None:
    response = client.post("/v1/workspace", json=grid_request())
    assert response.status_code == 200
    body = response.json()
    assert len(body["phi_y"]) == len(body["phi_x"]) == 161
    assert body["phi_y"][0] == -20 and body["phi_y"][-1] == pytest.approx(20)
    reason = np.array(body["reason"], dtype=object)
    reachable = np.array(body["reachable"])
    assert reason.shape == reachable.shape == (161, 161)
    counts = {name: int(np.sum(reason == name)) for name in REASONS[1:]}
    assert counts == {"closure1": 1248, "closure2": 1076, "closures": 40, "assembly_mode": 28,
                      "singular": 0}  # fmt: skip
    assert int(reachable.sum()) == 23529 and (reason[reachable] == None).all()  # noqa: E711
    assert set(body["reasons"]) == set(REASONS)
    cond = np.array(body["condition_number"], dtype=object)
    assert all(c is None for c in cond[~reachable])
    values = cond[reachable].astype(float)
    assert body["condition_range"] == pytest.approx([values.min(), values.max()])
    assert body["condition_range"] == pytest.approx([1.0, 867.2869], rel=1e-4)
    # row j, column i is (phi_y[i], phi_x[j]): phi_y = -20 is beyond leg 1's reach (eq. 10)
    assert reason[80, 0] == "closure1" and reason[160, 80] == "closure2" and reachable[80, 80]
    assert body["reachable_fraction"] == pytest.approx(23529 / 161**2)
    (ring,) = body["boundary"]
    assert ring[0] == ring[-1] and all(abs(v) <= 20 for p in ring for v in p)


def test_workspace_in_rad_is_the_same_grid(client: TestClient) -> None:
    deg = client.post("/v1/workspace", json=grid_request(step=1)).json()
    rad = client.post(
        "/v1/workspace",
        json={"phi_y": [-20 * DEG, 20 * DEG], "phi_x": [-20 * DEG, 20 * DEG], "step": DEG},
    ).json()
    assert rad["angle_unit"] == "rad" and rad["reachable"] == deg["reachable"]
    np.testing.assert_allclose(np.degrees(rad["phi_x"]), deg["phi_x"], atol=1e-9)
    np.testing.assert_allclose(np.degrees(rad["boundary"][0]), deg["boundary"][0], atol=1e-9)


def test_a_mechanism_of_ones_own_in_one_request(client: TestClient) -> None:
    """A 91 x 91 grid, 8281 poses that would take as many IK requests, in one; the batch IK with
    null rows agrees pose by pose."""
    request = {"angle_unit": "deg", "phi_y": [-45, 45], "phi_x": [-45, 45], "step": 1,
               "mechanism": OWN, "working_mode": "negative"}  # fmt: skip
    body = client.post("/v1/workspace", json=request).json()
    reachable = np.array(body["reachable"])
    assert reachable.shape == (91, 91) and 0.2 < reachable.mean() < 0.9
    py, px = np.meshgrid(body["phi_y"], body["phi_x"], indexing="xy")
    poses = np.column_stack([py.ravel(), px.ravel()]).tolist()
    ik = client.post(
        "/v1/ik",
        json={"orientations": poses, "angle_unit": "deg", "mechanism": OWN,
              "working_mode": "negative", "on_unreachable": "null"},
    ).json()  # fmt: skip
    singular = np.array(body["reason"]).ravel() == "singular"
    np.testing.assert_array_equal(np.array(ik["reachable"]) & ~singular, reachable.ravel())
    assert [row is None for row in ik["actuators"]] == [not r for r in ik["reachable"]]
    mech = Mechanism(alpha1=30 * DEG, alpha2=35 * DEG, beta=40 * DEG)
    box = (-45 * DEG, 45 * DEG)
    grid = workspace_grid(box, box, DEG, mech, WorkingMode(-1, -1))
    assert grid.reachable.tolist() == body["reachable"]


@pytest.mark.parametrize(
    ("change", "field", "index"),
    [
        ({"step": 0.01}, "step", None),  # 4001 x 4001 poses
        ({"phi_y": [20, -20]}, "phi_y", None),
        ({"phi_x": [-20, 400]}, "phi_x", 1),
        ({"step": 0}, "step", None),
        ({"mechanism": {"alpha1": 10, "alpha2": 80}}, "mechanism", None),
        ({"working_mode": "both"}, "working_mode", None),
    ],
)
def test_workspace_refuses_by_field(
    client: TestClient, change: dict[str, Any], field: str, index: int | None
) -> None:
    response = client.post("/v1/workspace", json=grid_request(**change))
    assert response.status_code == 422
    assert response.headers["content-type"] == "application/problem+json"
    problem = response.json()
    assert (problem["field"], problem["index"]) == (field, index)
    if field == "step" and change["step"]:
        assert str(MAX_WORKSPACE_CELLS) in problem["detail"]


def test_ik_and_jacobian_with_null_rows(client: TestClient) -> None:
    poses = [[0, 0], [-25, 0], [5, 5], [-17.5, -19.5], [0, 25]]
    common = {"orientations": poses, "angle_unit": "deg", "on_unreachable": "null"}
    ik = client.post("/v1/ik", json=common).json()
    assert ik["reachable"] == [True, False, True, False, False]
    for pose, row in zip(poses, ik["actuators"], strict=True):
        if row is not None:
            alone = client.post("/v1/ik", json={"orientations": [pose], "angle_unit": "deg"})
            assert alone.json()["actuators"][0] == row
    jac = client.post("/v1/jacobian", json=common).json()
    assert jac["reachable"] == ik["reachable"]
    assert [c is None for c in jac["condition_number"]] == [not r for r in jac["reachable"]]
    assert jac["condition_number"][0] == pytest.approx(1.0)
    alone = client.post("/v1/jacobian", json={"orientations": [[5, 5]], "angle_unit": "deg"})
    assert jac["jacobian"][2] == alone.json()["jacobian"][0]
    # nothing reachable at all is still an answer
    none = client.post("/v1/jacobian", json={**common, "orientations": [[-25, 0]]}).json()
    assert none == {"jacobian": [None], "condition_number": [None], "reachable": [False]}
    # the default is unchanged: a 422 for the batch, and no reachable member
    refused = client.post("/v1/ik", json={"orientations": poses, "angle_unit": "deg"})
    assert refused.status_code == 422 and refused.json()["index"] == 1
    plain = client.post("/v1/ik", json={"orientations": [[0, 0]]}).json()
    assert set(plain) == {"actuators", "angle_unit"}


def test_the_page_and_its_assets(client: TestClient) -> None:
    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    html = page.text
    referenced = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert "/static/playground.js" in referenced and "/static/playground.css" in referenced
    texts = [html]
    for name, media_type in ASSETS.items():
        asset = client.get(f"/static/{name}")
        assert asset.status_code == 200 and asset.headers["content-type"] == media_type
        texts.append(asset.text)
    for url in referenced:  # every reference is a path of this service (or inline data)
        if url.startswith("data:"):
            continue
        assert url.startswith("/"), url
        assert client.get(url).status_code == 200, url
    for text in texts:
        assert not FOREIGN.findall(text), FOREIGN.findall(text)
    for foreign in ('<script src="https://cdn.example.org/x.js">', "import('//unpkg.com/uplot')"):
        assert FOREIGN.search(foreign)  # the check would see one
    assert 'data-state="idle"' in html
    missing = client.get("/static/nothing.js")
    assert missing.status_code == 404 and missing.json()["type"] == "about:blank"
    assert client.get("/static/../main.py").status_code == 404
    paths = client.get("/openapi.json").json()["paths"]
    assert "/v1/workspace" in paths and "/" not in paths and "/static/{name}" not in paths


@pytest.mark.parametrize("name", ["eq29", "eq30"])
def test_examples_are_plan_requests(client: TestClient, name: str) -> None:
    body = client.get(f"/playground/examples/{name}").json()
    request = PlanRequest.model_validate(body)
    assert request.angle_unit == "deg" and len(request.waypoints) == (2 if name == "eq29" else 73)
    assert body == EXAMPLES[name]
    if name == "eq30":  # the circle of radius 10 deg, closed
        radii = np.hypot(*np.array(request.waypoints).T)
        np.testing.assert_allclose(radii, 10, rtol=1e-12)
        assert request.waypoints[0] == pytest.approx(request.waypoints[-1])
    assert client.get("/playground/examples/eq31").status_code == 404


def test_the_package_ships_the_page() -> None:
    project = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())
    assert "static/*" in project["tool"]["setuptools"]["package-data"]["api"]
    static = resources.files("api").joinpath("static")
    for name in ("index.html", *ASSETS):
        assert static.joinpath(name).is_file(), name


NEWCOMER = {"alpha1": 35, "alpha2": 40, "beta": 45}  # [deg] the issue's own mechanism
PNG = b"\x89PNG\r\n\x1a\n"


def test_workspace_axes_are_exact_to_the_step_in_deg_and_rad(client: TestClient) -> None:
    deg = client.post(
        "/v1/workspace", json=grid_request(phi_y=[-60, 0], phi_x=[-20, 20], step=0.5)
    ).json()
    assert deg["phi_y"][:3] == [-60.0, -59.5, -59.0] and deg["phi_y"][-1] == 0.0
    assert all(v == round(v, 1) for v in deg["phi_y"] + deg["phi_x"])
    rad = client.post(
        "/v1/workspace", json={"phi_y": [-0.5, 0.5], "phi_x": [-0.3, 0.3], "step": 0.01}
    )
    assert rad.status_code == 200
    text = rad.text  # the axes as the service prints them: no 0.07000000000000001
    assert '"phi_x":[-0.3,-0.29,-0.28,' in text and "0.07," in text
    assert all(v == round(v, 2) for v in rad.json()["phi_y"])


def test_workspace_max_condition_marks_the_usable_region(client: TestClient) -> None:
    request = grid_request(
        phi_y=[-40, 40], phi_x=[-40, 40], step=1, mechanism=NEWCOMER, max_condition=10
    )
    body = client.post("/v1/workspace", json=request).json()
    usable = np.array(body["usable"])
    reachable = np.array(body["reachable"])
    cond = np.array([[np.inf if c is None else c for c in row] for row in body["condition_number"]])
    np.testing.assert_array_equal(usable, reachable & (cond <= 10))
    assert body["max_condition"] == 10 and body["usable_fraction"] == pytest.approx(usable.mean())
    assert body["condition_range"][1] > 1e8  # reachable, badly conditioned: not usable
    assert body["usable_boundary"] and all(r[0] == r[-1] for r in body["usable_boundary"])
    plain = client.post("/v1/workspace", json={**request, "max_condition": None}).json()
    assert plain["usable"] is None and plain["usable_boundary"] is None
    refused = client.post("/v1/workspace", json={**request, "max_condition": 0.5})
    assert refused.status_code == 422 and refused.json()["field"] == "max_condition"


def test_workspace_as_a_picture(client: TestClient) -> None:
    request = grid_request(step=1, mechanism=NEWCOMER, max_condition=10)
    picture = client.post("/v1/workspace", json=request, headers={"Accept": "image/png"})
    assert picture.status_code == 200 and picture.headers["content-type"] == "image/png"
    assert picture.content.startswith(PNG)
    own = client.post("/v1/workspace.png", json=request)
    assert own.status_code == 200 and own.content.startswith(PNG)
    assert client.post("/v1/workspace", json=request, headers={"Accept": "*/*"}).json()["usable"]
    unreachable_box = client.post("/v1/workspace.png", json={**request, "step": -1})
    assert unreachable_box.status_code == 422
    assert unreachable_box.headers["content-type"] == "application/problem+json"


def test_workspace_refuses_an_accept_it_cannot_serve(client: TestClient) -> None:
    response = client.post(
        "/v1/workspace", json=grid_request(step=1), headers={"Accept": "text/csv"}
    )
    assert response.status_code == 406
    assert response.headers["content-type"] == "application/problem+json"
    assert "application/json, image/png" in response.json()["detail"]


@pytest.mark.parametrize(
    "bounds",
    [
        {"phi_y": [0, 114.59], "phi_x": [0, 0.98], "step": 114.59},
        {"phi_y": [0, 0], "phi_x": [0, 0]},
    ],
)
def test_a_picture_of_a_grid_one_pose_wide(client: TestClient, bounds: dict[str, Any]) -> None:
    request = {**grid_request(step=1, max_condition=5.9e76), **bounds}
    picture = client.post("/v1/workspace.png", json=request)
    assert picture.status_code == 200 and picture.content.startswith(PNG)
