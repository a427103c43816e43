"""In-process tests of what the live playground draws with: ``POST /v1/linkage`` (the
mechanism's unit vectors, the library's numbers in the request's units) and the page's modules.

The page itself, streaming and drawing in a browser, is tests/api/test_playground_browser.py.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator

import numpy as np
import pytest

from api.main import create_app
from api.routes.playground import ASSETS
from api.settings import Settings
from planner import Mechanism, WorkingMode
from planner.model.kinematics import linkage
from tests.conftest import TestClient

SAME_ATOL = 1e-12  # the service and the library compute the same floats (unit vectors [-])
POSES_DEG = [[0.0, 0.0], [10.0, -5.0], [-6.0, 12.0]]  # [deg] reachable with Table 1
OWN = {"alpha1": 30, "alpha2": 35, "beta": 40}  # [deg] a mechanism other than Table 1


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(warm_up=False))) as test_client:
        yield test_client


def test_linkage_is_the_librarys_in_the_requests_unit(client: TestClient) -> None:
    response = client.post("/v1/linkage", json={"orientations": POSES_DEG, "angle_unit": "deg"})
    assert response.status_code == 200
    body = response.json()
    links = linkage(np.radians(POSES_DEG))
    assert body["angle_unit"] == "deg"
    np.testing.assert_allclose(body["actuator_axes"], links.actuator_axes, atol=SAME_ATOL)
    np.testing.assert_allclose(body["joints"], links.joints, atol=SAME_ATOL)
    np.testing.assert_allclose(body["platform"], links.platform, atol=SAME_ATOL)
    np.testing.assert_allclose(body["actuators"], np.degrees(links.theta), rtol=SAME_ATOL)
    # the closures hold in the body: the lower links alpha1 long, the upper ones alpha2
    joints, platform = np.array(body["joints"]), np.array(body["platform"])
    lower = np.einsum("nij,ij->ni", joints, np.array(body["actuator_axes"]))
    upper = np.einsum("nij,nij->ni", joints, platform[:, :2])
    mech = Mechanism()
    np.testing.assert_allclose(lower, math.cos(mech.alpha1), atol=SAME_ATOL)
    np.testing.assert_allclose(upper, math.cos(mech.alpha2), atol=1e-11)
    rad = client.post("/v1/linkage", json={"orientations": np.radians(POSES_DEG).tolist()})
    assert rad.json()["angle_unit"] == "rad"
    np.testing.assert_allclose(rad.json()["joints"], body["joints"], atol=SAME_ATOL)
    np.testing.assert_allclose(rad.json()["actuators"], links.theta, atol=SAME_ATOL)


def test_linkage_of_an_own_mechanism_and_the_negative_mode(client: TestClient) -> None:
    request = {
        "orientations": POSES_DEG[:2],
        "angle_unit": "deg",
        "mechanism": OWN,
        "working_mode": "negative",
    }
    body = client.post("/v1/linkage", json=request).json()
    mech = Mechanism(**{name: math.radians(value) for name, value in OWN.items()})
    links = linkage(np.radians(POSES_DEG[:2]), mech, WorkingMode(-1, -1))
    np.testing.assert_allclose(body["joints"], links.joints, atol=SAME_ATOL)
    np.testing.assert_allclose(body["actuator_axes"], links.actuator_axes, atol=SAME_ATOL)
    assert all(theta < 0 for theta in body["actuators"][0])  # the other branch at home


def test_linkage_refuses_an_unreachable_pose_by_its_index(client: TestClient) -> None:
    response = client.post(
        "/v1/linkage", json={"orientations": [[0, 0], [40, 0]], "angle_unit": "deg"}
    )
    assert response.status_code == 422
    problem = response.json()
    assert problem["field"] == "orientations" and problem["index"] == 1
    assert "closure 1" in problem["detail"]
    empty = client.post("/v1/linkage", json={"orientations": []})
    assert empty.status_code == 422 and empty.json()["errors"][0]["pointer"] == "/orientations"


def test_linkage_is_in_the_schema_and_the_modules_are_served(client: TestClient) -> None:
    schema = client.get("/openapi.json").json()
    assert "/v1/linkage" in schema["paths"]
    assert {"LinkageRequest", "LinkageResponse"} <= set(schema["components"]["schemas"])
    for name in ("motion.js", "mechanism.js", "animation.js", "live.js"):
        asset = client.get(f"/static/{name}")
        assert asset.status_code == 200 and asset.headers["content-type"] == ASSETS[name]
    imported = set()
    for name in ASSETS:  # every module a module imports is an asset of the page
        imported |= set(re.findall(r'from "/static/([\w.]+)"', client.get(f"/static/{name}").text))
    assert imported and imported <= set(ASSETS), imported - set(ASSETS)
