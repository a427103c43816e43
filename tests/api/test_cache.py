"""The result cache (api.plan.cache) and the logs (api.logs), in-process."""

from __future__ import annotations

import asyncio
import dataclasses
import gc
import json
import logging
import types

import numpy as np
import pytest

from api.logs import JsonFormatter, RequestIdFilter
from api.plan.cache import ENTRY_OVERHEAD, PlanCache, plan_key, render_key
from api.plan.job import PlanJob
from api.plan.request import plan_job
from api.plan.result import PlanResult, Rendered
from api.schemas import PlanRequest
from api.settings import Settings
from planner.trajectory import TrajectorySample, Verification

REQUEST = {
    "waypoints": [[0.0, 0.0], [5.0, -5.0]],
    "angle_unit": "deg",
    "limits": {"torque": [2.5, 2.5], "velocity": [100.0, 100.0]},
}
SAMPLES = 100  # [-] of a fake result


def job(**changes: object) -> PlanJob:
    return plan_job(PlanRequest.model_validate({**REQUEST, **changes}), Settings(), "json")


def result(duration: float = 1.0) -> PlanResult:
    t = np.linspace(0.0, duration, SAMPLES)
    pair = np.zeros((SAMPLES, 2))
    sample = TrajectorySample(t, pair, pair, pair, pair, pair, pair, pair)
    check = Verification(True, (0.5, 0.5), (0.5, 0.5), None, None, 1e-3, SAMPLES)
    return PlanResult(
        "toppra", "time", "rigid_body", duration, t[[0, -1]], 0.01, sample, check, {}, 0.0
    )


def test_the_key_ignores_how_a_plan_is_rendered() -> None:
    base = job()
    assert plan_key(base) == plan_key(dataclasses.replace(base, output="png"))
    assert plan_key(base) == plan_key(dataclasses.replace(base, angle_unit="deg"))
    renamed = job(joint_names=["yaw", "pitch"])
    assert plan_key(base) == plan_key(renamed)  # one solve for both ...
    assert render_key(base) != render_key(renamed)  # ... and a body for each
    other_unit = "rad" if base.angle_unit == "deg" else "deg"
    assert render_key(base) != render_key(dataclasses.replace(base, angle_unit=other_unit))
    assert plan_key(base) != plan_key(job(sample_period=0.002))
    assert plan_key(base) != plan_key(job(waypoints=[[0.0, 0.0], [5.0, -5.000001]]))


def test_the_cache_is_bounded_least_recently_used_first_out() -> None:
    entry = ENTRY_OVERHEAD + 15 * SAMPLES * 8 + 2 * 8 + 10  # arrays, times and a 10-byte body
    cache = PlanCache(max_bytes=int(2.5 * entry))
    body = Rendered(b"0123456789", "application/json")
    for key in (b"a", b"b"):
        cache.put(key, result(), ("json", "rad"), body)
    assert cache.get(b"a") is not None  # a is now the most recent
    cache.put(b"c", result(), ("json", "rad"), body)
    assert len(cache) == 2 and cache.get(b"b") is None and cache.get(b"a") is not None
    assert cache.size <= cache.max_bytes
    assert cache.rendered(b"a", ("json", "rad")) == body
    assert cache.rendered(b"a", ("csv", "rad")) is None
    assert PlanCache(0).max_bytes == 0


def tracked_under(root: object) -> int:
    """The containers the garbage collector traverses that ``root`` holds (itself included),
    classes, modules and functions aside."""
    seen: set[int] = set()
    stack = [root]
    while stack:
        item = stack.pop()
        shared = isinstance(item, type | types.ModuleType | types.FunctionType)
        if id(item) in seen or not gc.is_tracked(item) or shared:
            continue
        seen.add(id(item))
        stack.extend(gc.get_referents(item))
    return len(seen)


def test_a_cached_result_is_kept_as_one_object_and_given_back_whole() -> None:
    """A result's stats (nested dicts and lists) are not kept as objects the collector traverses
    at every full collection: per entry a fixed few, however large its stats."""
    stats = {"refinement": [[0.01 / (k + 1), 1.0] for k in range(50)], "limit_scale": [[1.0]]}
    big = dataclasses.replace(result(), stats=stats)
    cache = PlanCache(max_bytes=1 << 30)
    body = Rendered(b"{}", "application/json")
    cache.put(b"small", result(), ("json", "rad"), body)
    cache.put(b"big", big, ("json", "rad"), body)
    assert tracked_under(big) > 50  # as the worker returned it
    empty = tracked_under(PlanCache(max_bytes=1 << 30))
    assert tracked_under(cache) - empty <= 2 * 6  # two entries: entry, its bodies, a body
    back = cache.get(b"big")
    assert back is not None and back.stats == stats and back.duration == big.duration
    np.testing.assert_array_equal(back.sample.theta, big.sample.theta)
    assert back.verification == big.verification


def test_concurrent_requests_for_one_plan_solve_it_once() -> None:
    solves = 0

    async def solve() -> tuple[PlanResult, Rendered]:
        nonlocal solves
        solves += 1
        await asyncio.sleep(0.05)
        return result(2.0), Rendered(b"{}", "application/json")

    async def test() -> list[tuple[PlanResult, Rendered | None]]:
        cache = PlanCache(10**8)
        return list(await asyncio.gather(*(cache.solve_once(b"k", solve) for _ in range(5))))

    answers = asyncio.run(test())
    assert solves == 1
    assert sum(body is not None for _, body in answers) == 1  # the others render their own
    assert {r.duration for r, _ in answers} == {2.0}


def test_a_failed_solve_is_raised_to_every_waiter_and_not_kept() -> None:
    async def solve() -> tuple[PlanResult, Rendered]:
        await asyncio.sleep(0.01)
        raise ValueError("infeasible")

    async def test() -> PlanCache:
        cache = PlanCache(10**8)
        outcomes = await asyncio.gather(
            *(cache.solve_once(b"k", solve) for _ in range(3)), return_exceptions=True
        )
        assert all(isinstance(o, ValueError) for o in outcomes)
        return cache

    assert len(asyncio.run(test())) == 0


def test_a_json_log_line() -> None:
    record = logging.makeLogRecord(
        {
            "name": "api.plan.service",
            "levelname": "INFO",
            "msg": "plan %s",
            "args": ("x",),
            "status": 200,
        }
    )
    RequestIdFilter().filter(record)
    line = json.loads(JsonFormatter().format(record))
    assert line["message"] == "plan x" and line["request_id"] == "-"
    assert (
        line["status"] == 200 and line["logger"] == "api.plan.service" and line["level"] == "INFO"
    )
    assert line["time"].endswith("+00:00")


@pytest.mark.parametrize("exc", [ValueError("boom")])
def test_a_json_log_line_with_an_exception(exc: Exception) -> None:
    try:
        raise exc
    except ValueError:
        import sys

        record = logging.makeLogRecord({"msg": "failed", "exc_info": sys.exc_info()})
    line = json.loads(JsonFormatter().format(record))
    assert "ValueError: boom" in line["exception"]
