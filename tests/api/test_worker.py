"""A solver process's warm-up (api.plan.worker.warm_up): a process of the cheap lane, which never
runs collocation (api.plan.cost), builds no collocation NLP; one of the general lane builds the
common ones (planner.planners.collocation.warm_up, recorded here instead of run: building them
is that module's own test)."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

import planner.planners.collocation as collocation
from api.main import create_app
from api.plan.lanes import CHEAP, GENERAL
from api.plan.worker import start_process, warm_up
from api.settings import Settings
from tests.conftest import TestClient

REPO_ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    ("lane", "nlps", "builds"),
    [(CHEAP, True, 0), (GENERAL, True, 1), (GENERAL, False, 0), (CHEAP, False, 0)],
)
def test_only_the_general_lane_builds_the_collocation_nlps_where_asked(
    lane: str, nlps: bool, builds: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[tuple[object, ...]] = []
    monkeypatch.setattr(collocation, "warm_up", lambda *args: calls.append(args))
    warm_up(lane, collocation=nlps)
    assert len(calls) == builds


@pytest.mark.parametrize("nlps", [True, False])
def test_the_service_warms_its_solver_processes_as_its_settings_say(nlps: bool) -> None:
    """``SPM_WARM_UP_COLLOCATION`` reaches every solver process's warm-up (the pool's
    picklable call)."""
    settings = Settings.from_env({"SPM_WARM_UP_COLLOCATION": "1" if nlps else "0"})
    assert settings.warm_up_collocation is nlps
    app = create_app(settings)
    with TestClient(app):
        call = app.state.plans.pool.warm_up
        assert (call.func, call.keywords) == (start_process, {"collocation": nlps})
        assert pickle.loads(pickle.dumps(call)).keywords == {"collocation": nlps}


def in_own_process(script: str) -> str:
    """What the Python ``script`` prints, run in a fresh interpreter from the repository."""
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=REPO_ROOT, check=True
    )
    return done.stdout


def test_a_started_solver_process_has_run_every_compiled_loop_and_frozen_its_heap() -> None:
    """``start_process`` runs every compiled loop of the planner once (its warm-up plans from
    rest and from a moving start, api.plan.worker), so that none is loaded or compiled in a
    user's plan, and freezes what the imports and the warm-up made: a full collection then
    traverses only what came later. Run in a process of its own, as a solver process is
    (freezing this test process's heap would keep its garbage cycles for good)."""
    script = (
        "import gc, json\n"
        "from api.plan.worker import start_process\n"
        "from planner.jit import not_yet_run\n"
        "start_process('cheap')\n"
        "print(gc.get_freeze_count(), len(gc.get_objects()))\n"
        "print(json.dumps(not_yet_run()))\n"
    )
    counts, pending = in_own_process(script).splitlines()
    frozen, collected = map(int, counts.split())
    assert frozen > 50_000  # numpy, scipy, toppra, matplotlib, the planner: ~190,000
    assert collected < frozen / 10
    assert json.loads(pending) == []


@pytest.mark.parametrize("starts", [True, False], ids=["ready", "failed"])
def test_the_server_freezes_its_heap_once_its_solver_processes_are_ready(starts: bool) -> None:
    """``api.main._start``: once the pool has started, the server's own heap is frozen (its
    full collections then traverse only what came later); where the start fails, nothing is
    (the server goes on answering /readyz 503). A pool of its own stands in for the solver
    processes; in a process of its own (see the test above)."""
    script = (
        "import asyncio, gc\n"
        "import api.main\n"
        "class Pool:\n"
        "    size = 1\n"
        "    async def start(self):\n"
        f"        if not {starts}: raise RuntimeError('no solver process')\n"
        "asyncio.run(api.main._start(Pool()))\n"
        "print(gc.get_freeze_count())\n"
    )
    frozen = int(in_own_process(script).split()[-1])
    if starts:
        assert frozen > 30_000  # fastapi, pydantic, numpy, the planner's model: ~70,000
    else:
        assert frozen == 0


def test_not_yet_run_names_a_compiled_loop_until_its_first_call() -> None:
    """What the warm-up test counts on: a ``compiled`` function is listed until it is called."""
    script = (
        "import json\n"
        "from planner.jit import not_yet_run\n"
        "from planner.model.closure_kernel import platform_rates\n"
        "import numpy as np\n"
        "before = not_yet_run()\n"
        "one = np.ones((1, 2))\n"
        "platform_rates(np.eye(2)[None], np.zeros((1, 2, 2, 2)), one, one)\n"
        "print(json.dumps([before, not_yet_run()]))\n"
    )
    before, after = json.loads(in_own_process(script))
    name = "planner.model.closure_kernel.platform_rates"
    assert name in before and name not in after
    assert "planner.model.closure_kernel.closures" in after  # imported, not called
