"""POST /v1/sizing in process: the library's sizing in the service's solver processes, a
candidate without a plan as a result, invalid input as a 422 naming field and index; and
``spm-planner size``, in process and with --url."""

from __future__ import annotations

import asyncio
import copy
import json
import warnings
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from click.testing import CliRunner

from api.cli import cli
from api.drain import Drain
from api.main import create_app
from api.plan.clients import ClientPlans
from api.plan.pool import WorkerTimeout
from api.plan.sizing import sized
from api.problems import TYPE_PREFIX
from api.settings import Settings
from planner.duty import Duty
from planner.errors import SolverTimeout
from planner.paper_motions import EQ29_WAYPOINTS
from planner.problem import PlanInput
from planner.sizing import MAX_CANDIDATES, RPM, Candidate, SizingResult, check_request, size
from planner.trajectory import Limits
from tests.helpers.problems import refused

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

SAME = 1e-9  # [-] relative: the route's numbers against the library's
MOTOR = {"rotor_inertia": 3.95e-6, "peak_torque": 0.477, "continuous_torque": 0.159}
PLAN: dict[str, Any] = {
    "waypoints": EQ29_WAYPOINTS.tolist(),
    "limits": {"torque": [1000, 1000], "velocity": [100, 100]},
    "duty": {"dwell": 1.0},
    "sample_period": 0.01,
}
BODY: dict[str, Any] = {
    "plan": PLAN,
    "candidates": [
        {"gear_ratio": 1, **MOTOR, "max_speed": 6000 * RPM, "efficiency": 0.9},
        {"name": "N=50", "gear_ratio": 50, **MOTOR, "max_speed_rpm": 6000, "efficiency": 0.9},
    ],
}


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=1, warm_up=False))) as test_client:
        yield test_client


@pytest.fixture(scope="module")
def answered(client: TestClient) -> dict[str, Any]:
    response = client.post("/v1/sizing", json=BODY)
    assert response.status_code == 200, response.text
    body: dict[str, Any] = response.json()
    return body


def test_the_route_answers_the_librarys_sizing(answered: dict[str, Any]) -> None:
    request = PlanInput(
        EQ29_WAYPOINTS, Limits((1000, 1000), (100, 100)), duty=Duty(1.0), sample_period=0.01
    )
    candidates = [
        Candidate(n, **MOTOR, max_speed=6000 * RPM, efficiency=0.9)  # type: ignore[arg-type]
        for n in (1, 50)
    ]
    weak, strong = size(request, candidates)
    assert answered["method"] == "toppra" and answered["objective"] == "time"
    assert answered["fastest"] == 1 and answered["required_duration"] is None
    first, second = answered["candidates"]
    assert first["name"] == "0" and second["name"] == "N=50"
    assert second["works"] and second["reason"] is None
    assert second["duration"] == pytest.approx(strong.duration, rel=SAME)
    for name in ("torque_ratio", "speed_ratio", "rms_ratio", "rms_torque"):
        assert second[name] == pytest.approx(getattr(strong, name), rel=SAME), name
    assert second["joint"] == pytest.approx(
        {
            "torque": 50 * 0.9 * 0.477,
            "velocity": 6000 * RPM / 50,
            "rms_torque": 50 * 0.9 * 0.159,
            "inertia": 50**2 * 3.95e-6,
        },
        rel=1e-12,
    )
    # N = 1: 0.429 N m at the joint cannot hold the first pose: a result, not an error
    assert not first["works"] and first["duration"] is None and first["torque_ratio"] is None
    assert weak.reason is not None
    assert first["reason"]["type"] == TYPE_PREFIX + "infeasible"
    assert first["reason"]["field"] == weak.reason.field == "limits.torque"


@pytest.mark.parametrize(
    ("change", "field", "index"),
    [
        ({"gear_ratio": -1}, "candidates.gear_ratio", 1),  # the schema's bound
        ({"max_speed": 600.0}, "candidates.max_speed", 1),  # and max_speed_rpm
        ({"continuous_torque": 0.5}, "candidates.continuous_torque", 1),  # above the peak
        ({"efficiency": 0}, "candidates.efficiency", 1),
        ({"torque": 1}, "candidates.torque", 1),  # an unknown member
    ],
)
def test_an_invalid_candidate_names_its_field_and_index(
    client: TestClient, change: dict[str, Any], field: str, index: int
) -> None:
    body = copy.deepcopy(BODY)
    body["candidates"][1].update(change)
    problem = refused(client.post("/v1/sizing", json=body), field, index)
    if "errors" not in problem:  # refused after the schema: the detail names it too
        assert problem["detail"].startswith(f"candidates[{index}]: ")


def test_the_plan_and_the_number_of_candidates_are_checked(client: TestClient) -> None:
    body = copy.deepcopy(BODY)
    body["candidates"] = body["candidates"][1:] * (MAX_CANDIDATES + 1)
    refused(client.post("/v1/sizing", json=body), "candidates", None)
    body = copy.deepcopy(BODY)
    body["plan"]["limits"]["torque"] = [0, 1]
    refused(client.post("/v1/sizing", json=body), "plan.limits.torque", 0)
    body = copy.deepcopy(BODY)
    body["plan"]["waypoints"] = [[0.1, -0.1], [-1.0, 0.2]]  # the plan's own error: all of it
    response = client.post("/v1/sizing", json=body)
    assert response.status_code == 422 and response.json()["field"] == "waypoints"


def test_the_operation_is_named(client: TestClient) -> None:
    operation = client.get("/openapi.json").json()["paths"]["/v1/sizing"]["post"]
    assert operation["operationId"] == "sizing"
    assert "422" in operation["responses"] and "503" in operation["responses"]


# -- spm-planner size -----------------------------------------------------------------------


def run(*args: str) -> Any:
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def files(tmp_path: Path, body: dict[str, Any]) -> tuple[str, str]:
    request, candidates = tmp_path / "request.json", tmp_path / "candidates.json"
    request.write_text(json.dumps(body["plan"]))
    candidates.write_text(json.dumps(body["candidates"]))
    return str(request), str(candidates)


def assert_close(ours: Any, theirs: Any, where: str = "") -> None:
    """Equal JSON, numbers to SAME (relative)."""
    if isinstance(theirs, dict):
        assert isinstance(ours, dict) and set(ours) == set(theirs), where
        for key in theirs:
            assert_close(ours[key], theirs[key], f"{where}/{key}")
    elif isinstance(theirs, list):
        assert isinstance(ours, list) and len(ours) == len(theirs), where
        for k, (a, b) in enumerate(zip(ours, theirs, strict=True)):
            assert_close(a, b, f"{where}/{k}")
    elif isinstance(theirs, float):
        assert ours == pytest.approx(theirs, rel=SAME), where
    else:
        assert ours == theirs, where


def test_the_cli_answers_as_the_route(
    tmp_path: Path, answered: dict[str, Any], client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    request, candidates = files(tmp_path, BODY)
    result = run("size", request, "--candidates", candidates, "--json")
    assert result.exit_code == 0, result.stderr
    assert_close(json.loads(result.stdout), answered)
    sent: list[str] = []

    def post(url: str, path: str, raw: bytes) -> bytes:  # --url, to the in-process service
        sent.append(url + path)
        return client.post(path, content=raw, headers={"Content-Type": "application/json"}).content

    monkeypatch.setattr("api.cli.remote.post", post)
    url = "http://127.0.0.1:1"
    result = run("size", request, "--candidates", candidates, "--json", "--url", url)
    assert result.exit_code == 0 and sent == [url + "/v1/sizing"]
    assert json.loads(result.stdout) == answered


def test_the_cli_prints_a_table_and_refuses_as_the_service(tmp_path: Path) -> None:
    request, candidates = files(tmp_path, BODY)
    table = run("size", request, "--candidates", candidates).stdout.splitlines()
    assert table[0] == "method toppra, time-optimal"
    assert table[3].startswith("| 0 | 1 | - |") and table[3].endswith("| no: limits.torque |")
    assert table[4].startswith("| N=50 | 50 |") and table[4].endswith("| yes |")
    assert table[5] == "fastest that works: N=50"
    bad = copy.deepcopy(BODY)
    bad["candidates"][1]["gear_ratio"] = 0
    request, candidates = files(tmp_path, bad)
    result = run("size", request, "--candidates", candidates)
    assert result.exit_code == 2
    problem = json.loads(result.stderr)
    assert (problem["field"], problem["index"]) == ("candidates.gear_ratio", 1)


# -- the candidates in the pool ---------------------------------------------------------------


class FakePool:
    """A pool of 3 workers, 1 kept for cheap calls, that answers at once; a candidate of gear
    ratio LATE runs past its bound."""

    LATE = 7.0
    size, reserved = 3, 1

    def __init__(self) -> None:
        self.running = self.most = 0
        self.bounds: list[float] = []

    async def run(self, fn: Any, arg: Any, timeout: float, cheap: bool = False) -> Any:
        self.running += 1
        self.most = max(self.most, self.running)
        self.bounds.append(timeout)
        try:
            await asyncio.sleep(0.01)
            if fn is check_request:
                return None
            candidate = arg[1]
            if candidate.gear_ratio == self.LATE:
                raise WorkerTimeout("past its bound")
            pair = (0.5, 0.5)
            return SizingResult(candidate, True, 1.0, pair, pair, pair, pair, None)
        finally:
            self.running -= 1


def test_the_candidates_run_in_the_pool_bounded_as_plans() -> None:
    pool, settings = FakePool(), Settings(solve_margin=4.0)
    plans = SimpleNamespace(pool=pool, settings=settings, drain=Drain(1.0), clients=ClientPlans(0))
    request = PlanInput(EQ29_WAYPOINTS, Limits((1.0, 1.0), (1.0, 1.0)), time_limit=3.0)
    ratios = [1.0, 2.0, FakePool.LATE, 4.0, 5.0]
    candidates = [Candidate(n, **MOTOR, max_speed=600.0) for n in ratios]  # type: ignore[arg-type]
    results = asyncio.run(sized(plans, request, candidates))  # type: ignore[arg-type]
    assert [r.candidate.gear_ratio for r in results] == ratios  # in order
    assert [r.works for r in results] == [True, True, False, True, True]
    late = results[2].reason
    assert isinstance(late, SolverTimeout) and late.field == "time_limit"
    assert pool.most == 2  # the workers for plans: 3 less the one kept for cheap calls
    assert set(pool.bounds) == {3.0 + 4.0}  # time_limit + the service's margin
