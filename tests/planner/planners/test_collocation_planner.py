"""The free-path collocation planner: convergence, limits, and its relation to the path planners."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from planner import Infeasible, InvalidInput
from planner.model.kinematics import inverse_kinematics
from planner.paper_motions import EQ29_WAYPOINTS
from planner.planners.collocation import plan_collocation
from planner.planners.collocation.nlp import _solvers
from planner.planners.socp import plan_socp
from planner.planners.toppra import plan_toppra
from planner.problem import PlanInput, PlanProblem
from planner.trajectory import Limits, Trajectory

LIMITS = Limits(torque=(2.5, 2.5), velocity=(2.0, 2.0))
MOVE = np.radians([[0.0, 0.0], [10.0, -10.0]])  # a rest-to-rest move
FOUR = np.radians([[0.0, 0.0], [10.0, -10.0], [-5.0, -12.0], [-10.0, 8.0]])
TEST_TIME_LIMIT = 600.0  # [s] (the default, 30 s, gives Ipopt 21 s: a loaded machine can use it up)
_cache: dict[tuple[Any, ...], Trajectory] = {}


def colloc(
    waypoints: np.ndarray, per_segment: int | None = None, limits: Limits = LIMITS, **kw: Any
) -> Trajectory:
    # a wall-clock budget no load can exhaust: the answer must not depend on the machine's load
    kw.setdefault("time_limit", TEST_TIME_LIMIT)
    key = (waypoints.tobytes(), per_segment, limits, tuple(sorted(kw.items())))
    if key not in _cache:
        _cache[key] = plan_collocation(
            PlanProblem.of(PlanInput(waypoints, limits, method="collocation", **kw)), per_segment
        )
    return _cache[key]


def test_effort_optimum_converges_as_the_grid_refines() -> None:
    coarse = colloc(MOVE, 10, objective="effort", duration=1.0)
    fine = colloc(MOVE, 20, objective="effort", duration=1.0)
    finest = colloc(MOVE, 40, objective="effort", duration=1.0)
    errors = [abs(t.effort() - finest.effort()) for t in (coarse, fine)]
    assert errors[1] < errors[0] / 4  # at least second order
    assert errors[1] < 1e-4 * finest.effort()
    # the torques at the ends of the motion converge at second order too (no trapezoidal
    # zig-zag there): each halving of the intervals cuts their change by about 4
    ends = [t.at([0.0, 1.0]).torque for t in (coarse, fine, finest)]
    first, second = np.abs(ends[1] - ends[0]).max(), np.abs(ends[2] - ends[1]).max()
    assert second < first / 3
    assert second < 2e-3 * np.abs(ends[2]).max()
    # the solver's own Simpson objective agrees with the dense integral of the returned motion
    assert fine.stats["objective_value"] == pytest.approx(fine.effort(), rel=1e-5)
    for t in (coarse, fine):
        assert t.duration == pytest.approx(1.0, rel=1e-12)
        assert t.verify(LIMITS).ok


def test_minimum_effort_beats_every_other_motion_of_the_same_duration() -> None:
    best = colloc(MOVE, 40, objective="effort", duration=1.0)
    on_path = plan_socp(
        PlanProblem.of(
            PlanInput(MOVE, LIMITS, method="socp", objective="peak_torque", duration=1.0)
        )
    )
    assert best.effort() < on_path.effort()
    np.testing.assert_allclose(best.at([0.0, 1.0]).phi, MOVE, atol=1e-9)
    np.testing.assert_allclose(best.at([0.0, 1.0]).theta_dot, 0.0, atol=1e-9)


@pytest.mark.parametrize("waypoints", [EQ29_WAYPOINTS, FOUR], ids=["eq29", "four"])
def test_free_path_minimum_time_is_never_longer_than_toppra(waypoints: np.ndarray) -> None:
    fast = colloc(waypoints, objective="time")
    path_time = plan_toppra(PlanProblem.of(PlanInput(waypoints, LIMITS))).duration
    assert fast.duration <= path_time
    assert fast.stats.get("fallback") is None  # a real collocation optimum, not the fallback
    check = fast.verify(LIMITS)
    assert check.ok and max(*check.max_torque_ratio, *check.max_velocity_ratio) > 0.99
    # every waypoint, in order, at its time
    sample = fast.at(fast.waypoint_times)
    np.testing.assert_allclose(sample.phi, waypoints, atol=1e-9)
    np.testing.assert_allclose(sample.theta, inverse_kinematics(waypoints), atol=1e-9)
    assert np.all(np.diff(fast.waypoint_times) > 0)


def test_peak_torque_for_a_cycle_time_is_at_most_the_fixed_path_optimum() -> None:
    free = colloc(FOUR, objective="peak_torque", duration=2.5)
    fixed = plan_socp(
        PlanProblem.of(
            PlanInput(FOUR, LIMITS, method="socp", objective="peak_torque", duration=2.5)
        )
    )
    peak_free = max(free.verify(LIMITS).max_torque_ratio)
    peak_fixed = max(fixed.verify(LIMITS).max_torque_ratio)
    assert free.duration == pytest.approx(2.5, rel=1e-12)
    assert peak_free <= peak_fixed * (1 + 1e-3)
    assert free.stats["peak_torque_ratio"] == pytest.approx(peak_free)


def test_acceleration_and_jerk_limits_hold_densely() -> None:
    limits = Limits((2.5, 2.5), (2.0, 2.0), acceleration=(6.0, 6.0), jerk=(60.0, 60.0))
    t = colloc(MOVE, limits=limits, objective="time")
    check = t.verify(limits)
    assert check.ok
    assert check.max_jerk_ratio is not None and check.max_acceleration_ratio is not None
    assert max(*check.max_jerk_ratio, *check.max_acceleration_ratio) > 0.99
    assert t.duration > colloc(MOVE, objective="time").duration


def test_too_short_a_duration_says_the_shortest_found() -> None:
    with pytest.raises(Infeasible, match=r"shortest feasible duration found is 0\.33") as caught:
        colloc(MOVE, objective="effort", duration=0.2)
    assert caught.value.field == "duration"


def test_duration_is_required_for_effort() -> None:
    with pytest.raises(InvalidInput) as caught:
        colloc(MOVE, objective="effort")
    assert caught.value.field == "duration"


def test_the_nlp_is_built_once_and_reused() -> None:
    colloc(MOVE, 12, objective="effort", duration=1.5)
    hits = _solvers.cache_info().hits
    plan_collocation(
        PlanProblem.of(
            PlanInput(
                MOVE * 0.5,
                LIMITS,
                method="collocation",
                objective="effort",
                duration=1.2,
                time_limit=TEST_TIME_LIMIT,
            )
        ),
        12,
    )
    assert _solvers.cache_info().hits > hits
