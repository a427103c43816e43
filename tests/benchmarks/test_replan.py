"""benchmarks.replan at --quick size: a real server on loopback, each quick method's closed loop
for a few simulated seconds, and the files it writes.

What is checked is what must hold whatever the machine's load: the files and keys, continuity
at every splice, the plans' torques within their limits as executed, the executed torques within
a stated tolerance, and figures that agree with each other. Nothing is asserted on speed: the
latencies and their targets are the benchmark's report (docs/replan.md).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchmarks.replan.loop import MAX_PLAN_AGE, Update
from benchmarks.replan.metrics import MAX_REFUSED_REQUESTS, _refused_requests
from benchmarks.replan.run import main
from benchmarks.replan.targets import TARGETS
from benchmarks.replan.task import LIMITS, METHODS, QUICK_METHODS, TICK
from planner.mujoco.replay import DEFAULT_GAINS

pytestmark = [pytest.mark.slow(seconds=30), pytest.mark.server]

FILES = ("replan.json", "replan.md", "replan.png")
SERVER_LOG = "replan_server.log"  # may be empty: the server logs warnings and errors only
METHOD_KEYS = (
    "latency_p50", "latency_p99", "latency_p50_ratio", "latency_p99_ratio", "discontinuities",
    "limit_violations", "missed_updates", "updates", "tracking_error_rms", "tracking_error_max",
    "declined", "fallbacks",
)  # fmt: skip
PLAN_TOLERANCE = 1e-6  # [-] a plan's torque, as executed, within limit * (1 + this)
# The executed torque is the plan's plus the PD's answer to the reference's change at a splice:
# the new plan at t - t_meas against the old one at t, which part by what they did over the
# plan's age (at most MAX_PLAN_AGE, else it is not spliced). Both within the velocity limit
# v_max, they differ by at most 2 v_max in rate and 2 v_max MAX_PLAN_AGE in angle, so
# |tau| <= tau_max + kd 2 v_max + kp 2 v_max MAX_PLAN_AGE (17 times the limit). Beyond it, the
# loop diverged; what a run reaches is the benchmark's figure (5 and 12 in a full run).
KP, KD = DEFAULT_GAINS.kp[0], DEFAULT_GAINS.kd[0]
V_MAX, TAU_MAX = LIMITS["velocity"][0], LIMITS["torque"][0]
EXECUTED_TORQUE_TOLERANCE = 1 + (KD + KP * MAX_PLAN_AGE) * 2 * V_MAX / TAU_MAX  # [-]: 17
# Methods whose plans do not yet leave a moving start at its velocity (docs/replan.md)
NOT_FROM_A_MOVING_START = {"collocation": "collocation plans from the start pose at rest"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("replan")
    assert main(["--out", str(out), "--quick"]) == 0
    return out, json.loads((out / "replan.json").read_text())


def test_files_and_keys(quick: tuple[Path, dict[str, Any]]) -> None:
    out, results = quick
    for name in FILES:
        assert (out / name).stat().st_size > 0, name
    assert (out / SERVER_LOG).is_file()
    assert list(results["methods"]) == list(QUICK_METHODS)
    assert results["core_seconds"] > 0 and results["settings"]["quick"] is True
    for name, figures in results["methods"].items():
        missing = [k for k in METHOD_KEYS if k not in figures]
        assert not missing, (name, missing)
    md = (out / "replan.md").read_text()
    assert all(f"| {name} |" in md for name in QUICK_METHODS) and "](replan.png)" in md


@pytest.mark.parametrize("method", QUICK_METHODS)
def test_every_splice_is_continuous(quick: tuple[Path, dict[str, Any]], method: str) -> None:
    figures = quick[1]["methods"][method]
    assert figures["plans"] > 0, f"{method} answered no plan"
    if method in NOT_FROM_A_MOVING_START and figures["discontinuities"]:
        pytest.xfail(NOT_FROM_A_MOVING_START[method])
    assert figures["discontinuities"] == 0, figures
    assert figures["position_gap_max"] <= 1e-9 and figures["velocity_gap_max"] <= 1e-6


@pytest.mark.parametrize("method", QUICK_METHODS)
def test_the_torques_stay_within_the_limits(
    quick: tuple[Path, dict[str, Any]], method: str
) -> None:
    figures = quick[1]["methods"][method]
    # the plans' samples: only a plan asked from a state already beyond a limit may exceed it
    assert figures["limit_violations"] == figures["limit_violations_over_limit_starts"]
    assert figures["limit_violations_held_starts"] == 0
    if not figures["starts_over_limit"]:
        assert figures["feedforward_torque_ratio_max"] <= 1 + PLAN_TOLERANCE
    assert figures["executed_torque_ratio_max"] <= EXECUTED_TORQUE_TOLERANCE, figures


def test_the_numbers_agree(quick: tuple[Path, dict[str, Any]]) -> None:
    results = quick[1]
    assert results["core_seconds"] == min(results["core_measurements"])
    assert len(results["core_measurements"]) == len(results["methods"]) + 1
    for name, m in results["methods"].items():
        assert m["diverged_at"] is None  # MuJoCo never found the simulation unstable
        assert m["lost_at"] is None, m["lost_because"]  # the robot stayed in its working mode
        assert m["updates"] == round(METHODS[name].quick_seconds / TICK)
        answered = m["plans"] + m["declined"] + sum(m["refused"].values())
        assert answered + m["superseded"] + m["unanswered"] == m["updates"]
        assert m["superseded"] + m["unanswered"] <= m["missed_updates"] <= m["updates"]
        assert 0 <= m["spliced"] <= m["plans"] and m["fallbacks"] <= m["plans"]
        assert 0 < m["latency_p50"] <= m["latency_p99"] <= m["latency_max"]
        assert m["core_seconds"] in results["core_measurements"]
        for key in ("latency_p50", "latency_p99"):
            assert m[f"{key}_ratio"] == pytest.approx(m[key] / m["core_seconds"], rel=1e-12)
        assert 0 <= m["tracking_error_rms"] <= m["tracking_error_max"]
        kept = m["refused_requests"]
        assert len(kept) == min(sum(m["refused"].values()), MAX_REFUSED_REQUESTS)
        assert all(r["request"]["method"] == name and "id" not in r["request"] for r in kept)
        assert m["simulated_seconds"] == pytest.approx(METHODS[name].quick_seconds)
        cpu = m["cpu"]  # the machine's cores over the loop, shares (Linux)
        assert cpu is not None and sum(cpu.values()) == pytest.approx(1.0, rel=1e-9)
        assert cpu["busy"] > 0 and all(0 <= v <= 1 for v in cpu.values())
    judged = {(t.figure, name) for t in TARGETS for name in t.methods if name in results["methods"]}
    assert {(r["figure"], r["method"]) for r in results["targets"]} == judged
    for row in results["targets"]:
        value = results["methods"][row["method"]][row["figure"]]
        assert row["value"] == value
        if row["full_run"]:
            assert row["met"] is None  # a quick run is too short to judge it
        else:
            assert row["met"] == (value <= row["bound"])


def test_every_refusal_but_a_decline_is_kept_with_the_request_it_answered() -> None:
    """``refused_requests`` (benchmarks.replan.metrics): each refusal's type, field and the
    body it answered, in order, a path method's decline of a start (start.velocity) left out."""
    zero = np.zeros(2)
    problems = [("start.velocity", "infeasible"), ("limits", "solver-failed"), (None, None),
                ("time_limit", "time-limit")]  # fmt: skip
    updates = []
    for tick, (field, kind) in enumerate(problems):
        update = Update(tick, tick * TICK, zero, zero, zero, zero, request={"tick": tick})
        update.status = 200 if kind is None else 422
        update.problem_field, update.problem_type = field, kind
        updates.append(update)
    kept = _refused_requests(updates)
    assert [(r["type"], r["field"], r["request"]) for r in kept] == [
        ("solver-failed", "limits", {"tick": 1}),
        ("time-limit", "time_limit", {"tick": 3}),
    ]
    assert [r["t"] for r in kept] == [TICK, 3 * TICK]
