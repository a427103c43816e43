"""The OpenAPI schema serves generated clients: operation ids that read as names, the shared
choices declared once, every non-JSON output an operation whose body a client reads as text or
bytes; and a client generated from the running server's /openapi.json with
openapi-python-client (at test time, into a temporary directory) plans, gets a CSV, a picture
and the workspace, and reads the service's problems."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from api.main import create_app
from api.settings import Settings

OPERATIONS = {
    ("GET", "/healthz"): "health",
    ("GET", "/readyz"): "ready",
    ("GET", "/v1/mechanism"): "mechanism",
    ("GET", "/v1/mechanism/mjcf"): "mechanism_mjcf",
    ("POST", "/v1/ik"): "ik",
    ("POST", "/v1/fk"): "fk",
    ("POST", "/v1/jacobian"): "jacobian",
    ("POST", "/v1/dynamics"): "dynamics",
    ("POST", "/v1/linkage"): "linkage",
    ("POST", "/v1/workspace"): "workspace",
    ("POST", "/v1/workspace.png"): "workspace_png",
    ("POST", "/v1/plan"): "plan",
    ("POST", "/v1/plan.csv"): "plan_csv",
    ("POST", "/v1/plan.png"): "plan_png",
    ("POST", "/v1/plan.mcap"): "plan_mcap",
    ("POST", "/v1/sizing"): "sizing",
    ("POST", "/v1/sense"): "sense",
}
SHARED = {
    "AngleUnit": ["rad", "deg"],
    "WorkingModeName": ["positive", "negative"],
    "ModelName": ["rigid_body", "paper"],
    "MethodName": ["toppra", "socp", "collocation", "ruckig"],
}
EQ29 = {
    "waypoints": [[10, -10], [-10, 10]],
    "angle_unit": "deg",
    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    "sample_period": 0.05,
}
UNREACHABLE = {**EQ29, "waypoints": [[10, -10], [-25, 10]]}
PACKAGE = "spm_planner_client"  # the generated package's name (never committed)
GENERATE_TIMEOUT = 300  # [s]


@pytest.fixture(scope="module")
def schema() -> dict[str, Any]:
    openapi: dict[str, Any] = create_app(Settings(warm_up=False)).openapi()
    return openapi


def test_operation_ids_read_as_names(schema: dict[str, Any]) -> None:
    found = {
        (method.upper(), path): operation["operationId"]
        for path, item in schema["paths"].items()
        for method, operation in item.items()
    }
    assert found == OPERATIONS


def _inline_enums(node: Any) -> Iterator[list[Any]]:
    """Every ``enum`` written out in ``node`` (a schema), outside the components named SHARED."""
    if isinstance(node, dict):
        if "enum" in node:
            yield node["enum"]
        for value in node.values():
            yield from _inline_enums(value)
    elif isinstance(node, list):
        for value in node:
            yield from _inline_enums(value)


def test_shared_choices_are_one_component_each(schema: dict[str, Any]) -> None:
    components = schema["components"]["schemas"]
    for name, values in SHARED.items():
        assert components[name]["enum"] == values
    others = {k: v for k, v in components.items() if k not in SHARED}
    inline = list(_inline_enums([others, schema["paths"]]))
    for values in SHARED.values():
        assert values not in inline, f"{values} written out again instead of referenced"
    unit = components["PlanRequest"]["properties"]["angle_unit"]
    assert unit["$ref"] == "#/components/schemas/AngleUnit" and unit["default"] == "rad"
    response_unit = components["FKResponse"]["properties"]["angle_unit"]
    assert response_unit["$ref"] == "#/components/schemas/AngleUnit"


def test_every_non_json_output_is_an_operation_of_its_own(schema: dict[str, Any]) -> None:
    def ok(path: str) -> dict[str, Any]:
        content: dict[str, Any] = schema["paths"][path]["post"]["responses"]["200"]["content"]
        return content

    assert set(ok("/v1/plan")) == {"application/json"}
    formats = schema["components"]["schemas"]["PlanRequest"]["properties"]["format"]
    assert formats["enum"] == ["default", "joint_trajectory"]  # both JSON
    assert ok("/v1/plan.csv") == {"text/csv": {"schema": {"type": "string"}}}
    binary = {"schema": {"type": "string", "format": "binary"}}
    for path, media_type in (
        ("/v1/plan.png", "image/png"),
        ("/v1/plan.mcap", "application/x-mcap"),
        ("/v1/workspace.png", "image/png"),
    ):
        assert ok(path) == {media_type: binary, "application/octet-stream": binary}
    mjcf = schema["paths"]["/v1/mechanism/mjcf"]["get"]["responses"]["200"]["content"]
    assert mjcf["text/xml"] == {"schema": {"type": "string"}}


def _generate(url: str, where: Path) -> ModuleType:
    """The client openapi-python-client generates from ``url``'s /openapi.json, imported."""
    with urllib.request.urlopen(f"{url}/openapi.json", timeout=30) as response:
        (where / "openapi.json").write_bytes(response.read())
    config = where / "config.json"
    config.write_text(json.dumps({"post_hooks": [], "package_name_override": PACKAGE}))
    command = [sys.executable, "-m", "openapi_python_client", "generate"]
    command += ["--path", str(where / "openapi.json"), "--config", str(config)]
    command += ["--meta", "none", "--output-path", str(where / PACKAGE)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=GENERATE_TIMEOUT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Unable to" not in done.stdout and "Warning" not in done.stdout, done.stdout
    sys.path.insert(0, str(where))
    return importlib.import_module(PACKAGE)


@pytest.fixture
def generated(live_server: str, tmp_path: Path) -> Iterator[ModuleType]:
    try:
        yield _generate(live_server, tmp_path)
    finally:
        sys.path.remove(str(tmp_path))
        for name in [n for n in sys.modules if n == PACKAGE or n.startswith(PACKAGE + ".")]:
            del sys.modules[name]


@pytest.mark.server
def test_a_generated_client_plans_and_reads_problems(
    generated: ModuleType, live_server: str
) -> None:
    import httpx

    def load(name: str) -> Any:
        return importlib.import_module(f"{PACKAGE}.{name}")

    models = load("models")
    assert not hasattr(models, "PlanRequestAngleUnit")  # one AngleUnit for every body
    client = generated.Client(base_url=live_server, timeout=httpx.Timeout(120.0))
    body = models.PlanRequest.from_dict(EQ29)
    assert body.angle_unit is models.AngleUnit.DEG
    planned = load("api.plan.plan").sync(client=client, body=body)
    assert isinstance(planned, models.PlanResponse)
    assert planned.duration == pytest.approx(0.5018, rel=1e-3)
    csv = load("api.plan.plan_csv").sync(client=client, body=body)
    assert isinstance(csv, str) and csv.startswith("time [s],theta1 [deg]")
    refused = load("api.plan.plan_csv").sync_detailed(
        client=client, body=models.PlanRequest.from_dict(UNREACHABLE)
    )
    assert refused.status_code == 422 and isinstance(refused.parsed, models.Problem)
    assert refused.parsed.type_.endswith("/unreachable") and refused.parsed.field == "waypoints"
    picture = load("api.plan.plan_png").sync(client=client, body=body)
    assert picture.payload.read().startswith(b"\x89PNG")
    request = {"angle_unit": "deg", "phi_y": [-30, 30], "phi_x": [-30, 30], "step": 2}
    request |= {"mechanism": {"alpha1": 35, "alpha2": 40, "beta": 45}, "max_condition": 10}
    grid = load("api.model.workspace").sync(
        client=client, body=models.WorkspaceRequest.from_dict(request)
    )
    assert grid.phi_y[:2] == [-30.0, -28.0] and grid.usable_fraction > 0.3
    assert load("api.health.health").sync(client=client).status == "ok"
    assert "<mujoco" in load("api.sensor.mechanism_mjcf").sync(client=client)
