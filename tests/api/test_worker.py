"""A solver process's warm-up (api.plan.worker.warm_up): a process of the cheap lane, which never
runs collocation (api.plan.cost), builds no collocation NLP; one of the general lane builds the
common ones (planner.planners.collocation.warm_up, recorded here instead of run: building them
is that module's own test)."""

from __future__ import annotations

import pytest

import planner.planners.collocation as collocation
from api.plan.lanes import CHEAP, GENERAL
from api.plan.worker import warm_up


@pytest.mark.parametrize(("lane", "builds"), [(CHEAP, 0), (GENERAL, 1)])
def test_only_the_general_lane_builds_the_collocation_nlps(
    lane: str, builds: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[tuple[object, ...]] = []
    monkeypatch.setattr(collocation, "warm_up", lambda *args: calls.append(args))
    warm_up(lane)
    assert len(calls) == builds
