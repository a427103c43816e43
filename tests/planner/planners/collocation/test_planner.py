"""The free-path collocation planner: convergence, limits, and its relation to the path planners."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from planner import Infeasible, InvalidInput, SolverFailed, SolverTimeout
from planner.deadline import Deadline
from planner.model.kinematics import inverse_kinematics
from planner.paper_motions import EQ29_WAYPOINTS
from planner.planners.collocation import FALLBACKS, plan_collocation, warm_up
from planner.planners.collocation import plan as collocation_plan
from planner.planners.collocation.guess import (
    RELAXED_TORQUE,
    _guide,
    _initial_guess,
    _relaxed_guide,
)
from planner.planners.collocation.nlp import _solvers
from planner.planners.collocation.solve import _solve
from planner.planners.collocation.structure import _structure
from planner.planners.socp import plan_socp
from planner.planners.toppra import plan_toppra
from planner.problem import PlanInput, PlanProblem
from planner.start import StartState
from planner.trajectory import Limits, Trajectory

pytestmark = pytest.mark.slow(seconds=25)  # the longest files first (tests/conftest.py)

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
    key = (waypoints.tobytes(), per_segment, limits, tuple(sorted(kw.items(), key=str)))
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


# -- from a moving start ------------------------------------------------------------------------

JERK_LIMITS = Limits((2.5, 2.5), (2.0, 2.0), (35.0, 35.0), (700.0, 700.0))
START_POSE_TOL = 1e-9  # [rad] the first sample is the start's pose to this
START_RATE_TOL = 1e-6  # [rad/s], [rad/s^2] ... and its rates


def _state_of(trajectory: Trajectory, t: float) -> StartState:
    """The actuators' state of ``trajectory`` at ``t`` [s], as a measured start."""
    s = trajectory.at([t])
    return StartState(tuple(s.theta[0]), tuple(s.theta_dot[0]), tuple(s.theta_ddot[0]))


@pytest.mark.parametrize("limits", [LIMITS, JERK_LIMITS], ids=["torque-velocity", "jerk"])
def test_a_plan_from_a_moving_start_begins_in_the_start_state(limits: Limits) -> None:
    start = _state_of(colloc(FOUR, limits=limits, objective="time"), 0.5)
    moving = colloc(FOUR[2:], limits=limits, objective="time", start=start)
    first = moving.at([0.0])
    np.testing.assert_allclose(first.theta[0], start.position, atol=START_POSE_TOL)
    np.testing.assert_allclose(first.theta_dot[0], start.velocity, atol=START_RATE_TOL)
    if limits.jerk is not None:  # the acceleration may jump only where jerk is not limited
        np.testing.assert_allclose(first.theta_ddot[0], start.acceleration, atol=START_RATE_TOL)
    assert "braking" not in moving.stats and moving.stats.get("fallback") is None
    assert moving.verify(limits).ok
    np.testing.assert_allclose(moving.at([moving.duration]).phi[0], FOUR[-1], atol=1e-9)


def test_a_start_above_the_velocity_limit_brakes_first_and_says_so() -> None:
    limits = Limits((10.0, 10.0), (2.0, 2.0), (40.0, 40.0), (800.0, 800.0))
    home = inverse_kinematics(np.zeros((1, 2)))[0]
    start = StartState((home[0], home[1]), (2.4, -0.5), (0.0, 0.0))  # actuator 1 above 2 rad/s
    braked = colloc(MOVE[1:], limits=limits, objective="time", start=start)
    braking = braked.stats["braking"]
    assert braking["duration"] > 0.0 and "start.velocity of actuator 1" in braking["reason"]
    first = braked.at([0.0])
    np.testing.assert_allclose(first.theta[0], start.position, atol=START_POSE_TOL)
    np.testing.assert_allclose(first.theta_dot[0], start.velocity, atol=START_RATE_TOL)
    np.testing.assert_allclose(first.theta_ddot[0], start.acceleration, atol=START_RATE_TOL)
    check = braked.verification
    assert check is not None and check.ok  # the velocity excused only while it brakes
    after = braked.at(np.linspace(braking["duration"], braked.duration, 200))
    assert (np.abs(after.theta_dot) <= np.asarray(limits.velocity) * (1 + 1e-6)).all()
    assert braked.verify(limits).max_velocity_ratio[0] > 1.0  # what the start itself carries
    np.testing.assert_allclose(braked.at([braked.duration]).phi[0], MOVE[-1], atol=1e-9)


# -- fallbacks and their labels -----------------------------------------------------------------


def _failing(*args: Any, **kwargs: Any) -> Any:
    raise SolverFailed("collocation: Ipopt ended with Restoration_Failed", field="method")


def test_fallback_never_raises_the_solvers_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(collocation_plan, "_solve_verified", _failing)
    request = PlanInput(MOVE, LIMITS, method="collocation", fallback="never")
    with pytest.raises(SolverFailed, match="Restoration_Failed"):
        plan_collocation(PlanProblem.of(request))


@pytest.mark.parametrize(
    ("objective", "duration", "name"),
    [
        ("time", None, "toppra"),
        ("effort", 1.0, "toppra_slowed"),
        ("peak_torque", 1.0, "toppra_slowed"),
    ],
)
def test_a_forced_fallback_says_what_it_returned(
    monkeypatch: pytest.MonkeyPatch, objective: str, duration: float | None, name: str
) -> None:
    monkeypatch.setattr(collocation_plan, "_solve_verified", _failing)
    request = PlanInput(MOVE, LIMITS, method="collocation", objective=objective, duration=duration)
    returned = plan_collocation(PlanProblem.of(request))
    stats = returned.stats
    assert stats["fallback"] == name and name in FALLBACKS
    assert "Restoration_Failed" in stats["fallback_reason"]
    assert stats["solver_status"] == f"fallback: {name}"
    check = returned.verify(LIMITS)
    expected = {
        "time": returned.duration,
        "effort": returned.effort(),
        "peak_torque": max(check.max_torque_ratio),
    }[objective]
    assert stats["objective_value"] == pytest.approx(expected, rel=1e-9)
    assert check.ok and returned.method == "collocation" and returned.objective == objective


def test_the_deadline_stops_ipopt_with_a_timeout() -> None:
    """Ipopt is stopped by the plan's deadline (its iteration callback), never by an option of
    the NLP: a deadline already past turns the solve into SolverTimeout, not another answer."""

    class Spent(Deadline):
        def check(self, what: str) -> None:  # let the solve start, past its deadline
            pass

    problem = PlanProblem.of(PlanInput(MOVE, LIMITS, method="collocation", time_limit=60.0))
    structure = _structure(problem, "time", None)
    guide = _guide(problem, problem.deadline)
    x0 = _initial_guess(guide, structure, None, problem)
    with pytest.raises(SolverTimeout, match="User_Requested_Stop") as caught:
        _solve(problem, structure, LIMITS, None, x0, Spent(0.0))
    assert caught.value.field == "time_limit"


def test_warm_up_builds_the_structures_it_lists() -> None:
    cheap = ((2, "time", ()),)
    warm_up(cheap)
    problem = PlanProblem.of(PlanInput(MOVE * 0.7, LIMITS, method="collocation"))
    misses = _solvers.cache_info().misses
    _solvers(_structure(problem, "time", None))  # the same structure: built already
    assert _solvers.cache_info().misses == misses


def test_a_braking_that_cannot_hold_is_refused_without_the_softest_ones(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A start the fuzz drew (``--starts --seed 2031``; the paper model, 0.75 N m): no braking
    holds the torque limits, the hardest ones for their deceleration, the softest ones for
    their drift (its torque ratio falls to 1.18 at 1/64 of the acceleration limit, then
    rises). The halving stops once it rises: 8 brakings, not 40 of ever longer ones (27 s).
    The plan itself now takes this start (the free path, from a guide timed under relaxed
    torque limits: gravity stops the spline), so the braking is asked directly."""
    from planner.planners.collocation import braking

    deg = np.pi / 180.0
    limits = Limits(
        (0.753631406612705, 0.7638049371530442),
        (215.29017791288524 * deg,) * 2,
        (3010.165516667822 * deg,) * 2,
        (31382.56003607572 * deg,) * 2,
    )
    start = StartState(
        (71.45425162712597 * deg, 42.03358840439352 * deg),
        (4.9600347863801515 * deg, 82.1915490284196 * deg),
        (-23.367400713567267 * deg, 69.83562953872459 * deg),
    )
    waypoints = np.array([[9.928, -2.87], [-1.162, 6.693], [5.424, 9.176]]) * deg
    request = PlanInput(
        waypoints, limits, method="collocation", model="paper", start=start, time_limit=60.0
    )
    tried = []
    brake = braking._brake

    def counted(*args: Any) -> Any:
        tried.append(args[2])
        return brake(*args)

    monkeypatch.setattr(braking, "_brake", counted)

    def unreached(rest: PlanProblem) -> Trajectory:
        raise AssertionError("no braking holds: nothing is planned after it")

    problem = PlanProblem.of(request)
    with pytest.raises(Infeasible, match="too fast to stop") as refused:
        braking.brake_first(problem, unreached, "asked")
    assert refused.value.field == "start.velocity"
    assert plan_collocation(problem).verification.ok  # type: ignore[union-attr]
    assert len(tried) == 8
    assert np.allclose(tried[-1] / tried[0], 2.0**-7)


def _regression_start(index: int) -> PlanProblem:
    """A START_REGRESSION_REQUESTS re-plan as the service converts it."""
    from api.plan.request import plan_job
    from api.schemas import PlanRequest
    from api.settings import Settings
    from benchmarks.fuzz import START_REGRESSION_REQUESTS

    body = PlanRequest.model_validate(START_REGRESSION_REQUESTS[index])
    return PlanProblem.of(plan_job(body, Settings(), "json").input)


@pytest.mark.parametrize("index", [0, 1], ids=["jerk", "plain"])
def test_a_start_whose_spline_gravity_stops_is_planned_on_the_free_path(index: int) -> None:
    """Gravity above the torque limits on the spline from the start: toppra finds no timing of
    it; collocation's guide is then timed under relaxed torque limits (a starting point only),
    and the free path carries the platform through, from the start's own state, within the
    limits. Refused before (the start braked, which the limits cannot either)."""
    problem = _regression_start(index)
    with pytest.raises(Infeasible) as spline:
        plan_toppra(replace(problem, method="toppra", limits=replace(problem.limits, jerk=None)))
    assert spline.value.field == "limits.torque" and "gravity" in spline.value.message
    guide = _relaxed_guide(problem, Deadline(30.0), spline.value)
    assert guide.stats["guide_relaxed"] in RELAXED_TORQUE
    unjerked = replace(problem.limits, jerk=None)  # a toppra motion does not know its jerk
    assert max(guide.verify(unjerked).max_torque_ratio) > 1.0  # no motion of the problem
    result = plan_collocation(problem)
    assert result.verification is not None and result.verification.ok
    assert "fallback" not in result.stats and "braking" not in result.stats
    assert result.stats["toppra_duration"] is None  # nothing toppra timed within the limits
    first, start = result.at([0.0]), problem.start
    assert start is not None
    np.testing.assert_allclose(first.theta[0], start.position, atol=START_POSE_TOL)
    np.testing.assert_allclose(first.theta_dot[0], start.velocity, atol=START_RATE_TOL)
    if problem.limits.jerk is not None:
        np.testing.assert_allclose(first.theta_ddot[0], start.acceleration, atol=START_RATE_TOL)
