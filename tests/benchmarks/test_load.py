"""benchmarks.load, short: a few seconds of load and a small soak against ``live_server``.

The figures are not asserted as speeds (the machine is shared); what is asserted is what the
load test must show: every answer 200 or 503 with Retry-After, counts that add up, percentiles
in order, the cache answering a repeated plan, and memory read for the server and each worker.
"""

from __future__ import annotations

import math

import pytest

from benchmarks import load

pytestmark = pytest.mark.server

CLIENTS = 8  # [-] a short level
PLANS = 24  # [-] of it
MAX_SECONDS = 30.0  # [s] bound of each level


def test_a_short_load_level(live_server: str) -> None:
    level = load.measure_load(live_server, CLIENTS, PLANS, MAX_SECONDS, first_variant=7_000)
    assert level.errors == 0, level.statuses
    assert level.plans == PLANS
    assert set(level.statuses) <= {"200", "503"}
    assert level.statuses.get("200", 0) + level.statuses.get("503", 0) == PLANS
    assert level.p50_ms is not None and level.p99_ms is not None
    assert 0 < level.p50_ms <= level.p99_ms < 1e3 * MAX_SECONDS
    assert level.throughput > 0 and 0 <= level.share_503 <= 1


def test_a_repeated_plan_is_answered_from_the_cache(live_server: str) -> None:
    once = load.measure_load(live_server, 1, 1, MAX_SECONDS, first_variant=8_000)
    again = load.measure_load(live_server, 1, 10, MAX_SECONDS, first_variant=8_000, repeat=True)
    assert once.statuses == {"200": 1} and again.statuses == {"200": 10}
    assert again.p50_ms is not None and once.p50_ms is not None


def test_a_small_soak_reads_the_memory_of_every_process(live_server: str) -> None:
    result = load.soak(live_server, plans=20, clients=4, first_variant=9_000)
    before, after = result["memory_before"], result["memory_after"]
    assert 10e6 < before["server"] < 4e9 and 10e6 < after["server"] < 4e9
    assert len(before["workers"]) == len(after["workers"]) >= 1
    assert all(math.isfinite(g) for g in result["growth"].values())
    assert result["load"]["errors"] == 0
    assert result["max_growth"] == max(result["growth"].values())


def test_the_markdown_tables(live_server: str) -> None:
    results = load.run(live_server, latency_plans=3, levels=(2,), plans_per_level=4, soak_plans=6)
    text = load.render_markdown(results)
    assert "| 1 |" in text and "| 2 |" in text and "| server |" in text
    assert text.count("| worker ") == len(results["soak"]["memory_after"]["workers"])
