"""Fair scheduling: a cheap plan is not starved by expensive ones.

- which plans are cheap (api.plan.cost), from the method, the waypoints and the samples;
- the cap of plans in flight per client (api.plan.clients, ``SPM_CLIENT_MAX_INFLIGHT``);
- against a real server with the default settings (two solver processes, one kept for cheap
  plans): while two maximal collocation plans are in flight, 3-waypoint toppra plans are
  answered 200, in well under 10 s each (the bound asserted is generous: the machine is shared;
  the measured ratio to the unloaded latency is recorded, and benchmarks.fairness measures it);
  and with the cap at 3, a client's fourth plan in flight is answered 429 too-many-plans.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import httpx
import numpy as np
import pytest

from api.limits import MAX_WAYPOINTS, RETRY_AFTER_IN_FLIGHT
from api.plan.clients import ClientPlans, TooManyPlans
from api.plan.cost import is_cheap
from api.plan.request import plan_job
from api.problems import TYPE_PREFIX
from api.schemas import PlanRequest
from api.settings import Settings
from benchmarks import fairness
from benchmarks.load import three_waypoint_plan
from tests.conftest import REPO_ROOT, Server, clean_env, free_port, server_process
from tests.conftest import uvicorn_command as command

LOADED_BOUND = 10.0  # [s] a cheap plan while the expensive ones run, at most (generous)
CAP = 3  # [-] SPM_CLIENT_MAX_INFLIGHT of the test's server
HTTP_TIMEOUT = 60.0  # [s]
LIMITS = {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]}


def job(method: str, waypoints: int, **members: object) -> object:
    path = np.stack([np.linspace(-5, 5, waypoints), np.zeros(waypoints)], axis=1).tolist()
    body = {"waypoints": path, "angle_unit": "deg", "method": method, "limits": LIMITS}
    return plan_job(PlanRequest.model_validate({**body, **members}), Settings(), "json")


@pytest.mark.parametrize(
    ("method", "waypoints", "members", "cheap"),
    [
        ("toppra", 3, {}, True),
        ("toppra", 100, {"sample_period": 0.01}, True),
        ("toppra", MAX_WAYPOINTS, {}, False),
        ("toppra", 3, {"sample_period": 1e-4}, False),  # 10 kHz samples
        ("ruckig", 3, {"limits": {**LIMITS, "acceleration": [50, 50], "jerk": [1e4, 1e4]}}, True),
        ("socp", 20, {}, True),
        ("socp", MAX_WAYPOINTS, {}, False),
        ("collocation", 2, {}, False),
        ("collocation", MAX_WAYPOINTS, {}, False),
        # a long given duration: many samples to check and render
        ("socp", 3, {"objective": "peak_torque", "duration": 50.0}, False),
        ("socp", 3, {"objective": "peak_torque", "duration": 2.0}, True),
    ],
)
def test_which_plans_are_cheap(
    method: str, waypoints: int, members: dict[str, object], cheap: bool
) -> None:
    assert is_cheap(job(method, waypoints, **members)) is cheap  # type: ignore[arg-type]


def test_a_client_has_at_most_its_cap_in_flight() -> None:
    plans = ClientPlans(2)
    with plans.hold("a"), plans.hold("a"):
        with pytest.raises(TooManyPlans, match="2 plans in flight"), plans.hold("a"):
            pass
        with plans.hold("b"):  # another client
            pass
        with ClientPlans(2).hold(None):  # not from a request: not counted
            pass
    assert plans.in_flight == {}
    with ClientPlans(0).hold("a"), ClientPlans(0).hold("a"):  # 0: no cap
        pass


def test_fair_scheduling_settings() -> None:
    assert Settings().reserved_workers == 1  # of the default 2
    assert Settings(workers=1).reserved_workers == 0
    assert Settings.from_env({"SPM_CHEAP_WORKERS": "0"}).reserved_workers == 0
    assert Settings.from_env({"SPM_CLIENT_MAX_INFLIGHT": "4"}).client_max_inflight == 4
    assert Settings().client_max_inflight == 0  # no cap by default
    with pytest.raises(ValueError, match="cheap_workers"):
        Settings(workers=2, cheap_workers=2)


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The default settings but the per-client cap; no grace at its stop: the collocation plans
    still running are stopped with their processes."""
    port = free_port()
    log = tmp_path_factory.mktemp("fairness") / "uvicorn.log"
    env = {**clean_env(), "SPM_CLIENT_MAX_INFLIGHT": str(CAP), "SPM_DRAIN_TIMEOUT": "0"}
    with server_process(command(port), port, REPO_ROOT, env, log) as running:
        yield running


@pytest.mark.server
@pytest.mark.slow
def test_a_cheap_plan_is_answered_while_maximal_collocations_run(
    server: Server, record_property: pytest.RecordProperty
) -> None:
    figures = fairness.measure(server.url, expensive=2, probes=3, wait=False)
    record_property("fairness_ratio", figures["ratio"])
    print(
        f"toppra alone {figures['unloaded_median_ms']:.1f} ms, during two maximal collocation "
        f"plans {figures['loaded_median_ms']:.1f} ms: ratio {figures['ratio']:.2f}"
    )
    assert figures["expensive_in_flight"] >= 2
    assert figures["loaded_statuses"] == [200, 200, 200]
    assert max(figures["loaded_seconds"]) < LOADED_BOUND
    assert figures["expensive_statuses"] == []  # still running: they held the solver

    # the same client's plans in flight: 2 collocations, a third waiting, then a fourth refused
    third = threading.Thread(
        target=lambda: httpx.post(
            f"{server.url}/v1/plan", json=fairness.maximal_collocation(7), timeout=HTTP_TIMEOUT
        ),
        daemon=True,
    )
    before = fairness.in_flight(server.url)
    third.start()
    deadline = time.monotonic() + HTTP_TIMEOUT
    while fairness.in_flight(server.url) < before + 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    refused = httpx.post(
        f"{server.url}/v1/plan", json=three_waypoint_plan(99), timeout=HTTP_TIMEOUT
    )
    assert refused.status_code == 429
    assert refused.headers["retry-after"] == str(RETRY_AFTER_IN_FLIGHT)
    assert refused.json()["type"] == TYPE_PREFIX + "too-many-plans"
