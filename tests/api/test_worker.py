"""A solver process's warm-up (api.plan.worker.warm_up): a process of the cheap lane, which never
runs collocation (api.plan.cost), builds no collocation NLP; one of the general lane builds the
common ones. Each in a fresh interpreter, whose NLP cache starts empty."""

from __future__ import annotations

import subprocess
import sys

import pytest

from api.plan.lanes import CHEAP, GENERAL
from planner.planners.collocation import WARM_UP_STRUCTURES
from tests.conftest import REPO_ROOT, clean_env

BUILT_AFTER_WARM_UP = (
    "from api.plan.worker import warm_up\n"
    "from planner.planners.collocation.nlp import _solvers\n"
    "warm_up({lane!r})\n"
    "print(_solvers.cache_info().currsize)\n"
)


@pytest.mark.parametrize(("lane", "built"), [(CHEAP, 0), (GENERAL, len(WARM_UP_STRUCTURES))])
def test_only_the_general_lane_builds_the_collocation_nlps(lane: str, built: int) -> None:
    run = subprocess.run(
        [sys.executable, "-c", BUILT_AFTER_WARM_UP.format(lane=lane)],
        cwd=REPO_ROOT,
        env=clean_env(),
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert int(run.stdout.split()[-1]) == built, run.stderr
