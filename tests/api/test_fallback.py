"""The fallback contract: a plan that is not its method's own optimum says so where a client
looks first (the body's ``fallback`` member and the X-Plan-Fallback header), its stats describe
what was returned, and ``"fallback": "never"`` turns the fallback into the method's error.

The failure is forced in-process (socp's cone solve made to fail), through the very function the
solver processes run (api.plan.worker.solve_and_render); the route's header is checked on a
service that answers with such a rendered body.
"""

from __future__ import annotations

import json
from typing import Any

import pytest

from api.main import create_app
from api.plan import worker
from api.plan.request import plan_job
from api.plan.result import Rendered
from api.plan.service import Answer, PlanService
from api.routes.plan import FALLBACK_HEADER
from api.schemas import PlanRequest, PlanResponse
from api.settings import Settings
from planner.errors import SolverFailed
from tests.conftest import TestClient

REQUEST = {
    "waypoints": [[10.0, -10.0], [-10.0, 10.0]],
    "angle_unit": "deg",
    "method": "socp",
    "objective": "time_effort",
    "effort_weight": 0.1,
    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    "sample_period": 0.01,
}
REASON = "Clarabel ended with status InsufficientProgress"


@pytest.fixture
def failing_cone_solve(monkeypatch: pytest.MonkeyPatch) -> None:
    from planner.planners.socp import plan as socp_plan

    def failing(*args: Any, **kwargs: Any) -> Any:
        raise SolverFailed(REASON, field="method")

    monkeypatch.setattr(socp_plan, "solve_socp", failing)


def solved(**changes: Any) -> tuple[Any, Rendered]:
    job = plan_job(PlanRequest.model_validate({**REQUEST, **changes}), Settings(), "json")
    return worker.solve_and_render(job)


@pytest.mark.usefixtures("failing_cone_solve")
def test_a_fallback_is_labelled_and_its_stats_describe_what_was_returned() -> None:
    _, rendered = solved()
    body = json.loads(rendered.body)
    PlanResponse.model_validate(body)
    assert body["method"] == "socp" and body["objective"] == "time_effort"
    assert body["fallback"] == {"returned": "toppra", "reason": REASON}
    assert rendered.fallback == "toppra"
    # the objective's value is the returned plan's: its duration plus the weighted effort
    expected = body["duration"] + 0.1 * body["effort"]
    assert body["stats"]["objective_value"] == pytest.approx(expected, rel=1e-3)
    assert body["stats"]["certificate"] is None


@pytest.mark.usefixtures("failing_cone_solve")
def test_fallback_never_gives_the_methods_error() -> None:
    with pytest.raises(SolverFailed, match="InsufficientProgress"):
        solved(fallback="never")


def test_a_plan_of_its_own_method_says_no_fallback() -> None:
    _, rendered = solved(method="toppra", objective="time", effort_weight=0.0)
    assert json.loads(rendered.body)["fallback"] is None and rendered.fallback is None


@pytest.mark.parametrize("returned", [None, "toppra_slowed"])
def test_the_route_names_the_fallback_in_a_header(
    monkeypatch: pytest.MonkeyPatch, returned: str | None
) -> None:
    async def answer(self: PlanService, job: Any) -> Answer:
        return Answer(Rendered(b"{}", "application/json", returned), cached=False)

    monkeypatch.setattr(PlanService, "answer", answer)
    with TestClient(create_app(Settings(warm_up=False))) as client:
        response = client.post("/v1/plan", json=REQUEST)
    assert response.status_code == 200
    assert response.headers[FALLBACK_HEADER] == (returned or "none")


def test_an_unknown_fallback_policy_is_refused_by_the_schema() -> None:
    with TestClient(create_app(Settings(warm_up=False))) as client:
        response = client.post("/v1/plan", json={**REQUEST, "fallback": "sometimes"})
    assert response.status_code == 422
    assert response.json()["errors"][0]["pointer"] == "/fallback"
