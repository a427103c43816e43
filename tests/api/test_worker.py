"""A solver process's warm-up (api.plan.worker.warm_up): a process of the cheap lane, which never
runs collocation (api.plan.cost), builds no collocation NLP; one of the general lane builds the
common ones (planner.planners.collocation.warm_up, recorded here instead of run: building them
is that module's own test)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import planner.planners.collocation as collocation
from api.plan.lanes import CHEAP, GENERAL
from api.plan.worker import warm_up

REPO_ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(("lane", "builds"), [(CHEAP, 0), (GENERAL, 1)])
def test_only_the_general_lane_builds_the_collocation_nlps(
    lane: str, builds: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[tuple[object, ...]] = []
    monkeypatch.setattr(collocation, "warm_up", lambda *args: calls.append(args))
    warm_up(lane)
    assert len(calls) == builds


def test_a_started_solver_process_leaves_its_start_up_heap_out_of_collections() -> None:
    """``start_process`` freezes what the imports and the warm-up made (api.plan.worker): a full
    collection then traverses only what came later. Run in a process of its own, as a solver
    process is (freezing this test process's heap would keep its garbage cycles for good)."""
    script = (
        "import gc\n"
        "from api.plan.worker import start_process\n"
        "start_process('cheap')\n"
        "print(gc.get_freeze_count(), len(gc.get_objects()))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=REPO_ROOT, check=True
    )
    frozen, collected = map(int, done.stdout.split())
    assert frozen > 50_000  # numpy, scipy, toppra, matplotlib, the planner: ~190,000
    assert collected < frozen / 10
