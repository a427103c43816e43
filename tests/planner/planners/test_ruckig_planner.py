"""The ``ruckig`` planner: jerk-limited chains of ruckig segments in actuator space.

Every plan is checked against the invariants ruckig's own tests use (limits held, target
reached, no NaN), here densely at 1 kHz and at every knot, through the waypoints' actuator
images, rest to rest; plus the chaining and torque-scaling claims of the module docstring.
"""

from __future__ import annotations

import pickle
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from ruckig import InputParameter, Result, Ruckig
from ruckig import Trajectory as RuckigTrajectory

from planner import (
    Infeasible,
    InvalidInput,
    actuator_torque,
    forward_kinematics,
    inverse_kinematics,
)
from planner.model.kinematics import differential_kinematics
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.path import make_path
from planner.planners.ruckig import (
    CHAININGS,
    MAX_SCALE_STEPS,
    OVERSHOOT,
    SCALE_RTOL,
    ActuatorMotion,
    Chaining,
    actuator_jerk,
    plan_ruckig,
)
from planner.planning import METHODS, plan
from planner.problem import OBJECTIVES, PlanInput, PlanProblem
from planner.trajectory import (
    LIMIT_TOLERANCE,
    VERIFY_PERIOD,
    JerkMotion,
    Limits,
    MotionSequence,
    Trajectory,
    knows_jerk,
)
from tests.helpers.workspace import random_workspace_poses

LIMITS = Limits(
    torque=(2.5, 2.5), velocity=(2.0, 2.0), acceleration=(20.0, 20.0), jerk=(200.0, 200.0)
)
# the same kinematic limits with torques that never bind: the kinematic claims, unscaled
KINEMATIC = Limits(
    torque=(1e3, 1e3), velocity=(2.0, 2.0), acceleration=(20.0, 20.0), jerk=(200.0, 200.0)
)
PAPER = {"eq29": EQ29_WAYPOINTS, "eq30": EQ30_WAYPOINTS}
WAYPOINT_TOL = 1e-9  # [rad] actuator angles at the waypoint times
REST_TOL = 1e-9  # [rad/s], [rad/s^2] at both ends
TIME_SCALE_TOL = 1e-9  # relative: a torque-scaled plan is the unscaled one played slower

_cache: dict[tuple[Any, ...], Trajectory] = {}


def planned(
    waypoints: np.ndarray, limits: Limits = LIMITS, chaining: Chaining = "auto"
) -> Trajectory:
    """Plans are shared between tests (eq30 takes about a second)."""
    key = (waypoints.tobytes(), limits, chaining)
    if key not in _cache:
        if chaining == "auto":
            _cache[key] = plan(PlanInput(waypoints, limits, method="ruckig"))
        else:
            problem = PlanProblem.of(PlanInput(waypoints, limits, method="ruckig"))
            _cache[key] = plan_ruckig(problem, chaining=chaining)
    return _cache[key]


def random_waypoints(seed: int) -> np.ndarray:
    """3 to 6 seeded waypoints within 12 deg (gravity alone stays below 2.5 N m there) whose
    spline path stays in the workspace (``plan`` validates it even though ruckig ignores it)."""
    rng = np.random.default_rng(seed)
    count = int(rng.integers(3, 7))
    for attempt in range(50):
        waypoints = random_workspace_poses(count, seed=1000 * seed + attempt, box_deg=12.0)
        try:
            make_path(waypoints)
            return waypoints
        except InvalidInput:
            continue
    raise AssertionError("no valid waypoint list drawn")


def dense_times(trajectory: Trajectory) -> np.ndarray:
    """1 kHz and every knot (jerk switch and waypoint)."""
    return trajectory.dense_times(VERIFY_PERIOD)


def assert_valid(trajectory: Trajectory, waypoints: np.ndarray, limits: Limits) -> None:
    """Every invariant a ruckig plan must hold."""
    check = trajectory.verify(limits)
    assert check.ok, check
    t = dense_times(trajectory)
    bound = 1.0 + LIMIT_TOLERANCE
    for left in (False, True):
        sample = trajectory.at(t, left)
        jerk = actuator_jerk(trajectory, t, left)
        for values in (sample.phi, sample.theta, sample.theta_dot, sample.torque, jerk):
            assert np.all(np.isfinite(values))
        assert np.all(np.abs(sample.theta_dot) <= np.asarray(limits.velocity) * bound)
        assert np.all(np.abs(sample.theta_ddot) <= np.asarray(limits.acceleration) * bound)
        assert np.all(np.abs(jerk) <= np.asarray(limits.jerk) * bound)
        assert np.all(np.abs(sample.torque) <= np.asarray(limits.torque) * bound)
    # through every waypoint, in order, at its time
    times = trajectory.waypoint_times
    assert len(times) == len(waypoints)
    assert times[0] == 0.0 and times[-1] == pytest.approx(trajectory.duration, abs=1e-12)
    assert np.all(np.diff(times) > 0)
    at_waypoints = trajectory.at(times)
    np.testing.assert_allclose(at_waypoints.theta, inverse_kinematics(waypoints), atol=WAYPOINT_TOL)
    np.testing.assert_allclose(at_waypoints.phi, waypoints, atol=1e-8)  # through FK's rounding
    # rest to rest
    ends = trajectory.at([0.0, trajectory.duration])
    np.testing.assert_allclose(ends.theta_dot, 0.0, atol=REST_TOL)
    np.testing.assert_allclose(ends.theta_ddot, 0.0, atol=REST_TOL)
    np.testing.assert_allclose(ends.phi_dot, 0.0, atol=REST_TOL)
    # time-optimal: some limit is active
    ratios = [*check.max_torque_ratio, *check.max_velocity_ratio]
    ratios += [*(check.max_acceleration_ratio or ()), *(check.max_jerk_ratio or ())]
    assert max(ratios) > 0.999
    # the planner's own passing check travels with the trajectory (the service reuses it)
    assert trajectory.verification is not None and trajectory.verification.ok
    assert trajectory.verification.max_torque_ratio == check.max_torque_ratio
    stats = trajectory.stats
    assert stats["gridpoints"] == len(waypoints) - 1
    assert stats["objective_value"] == trajectory.duration == stats["chained_duration"]
    assert stats["chaining"] in CHAININGS and stats["solve_time"] > 0
    assert 0 <= stats["iterations"] <= MAX_SCALE_STEPS
    assert trajectory.duration <= stats["stop_duration"] * (1 + 1e-12)
    assert stats["single_segment_duration"] <= trajectory.duration * (1 + 1e-12)


@pytest.mark.parametrize("name", ["eq29", "eq30"])
def test_paper_paths(name: str) -> None:
    waypoints = PAPER[name]
    trajectory = planned(waypoints)
    assert_valid(trajectory, waypoints, LIMITS)
    kinematic = planned(waypoints, KINEMATIC)
    assert_valid(kinematic, waypoints, KINEMATIC)
    assert kinematic.stats["limit_scale"] == 1.0 and not kinematic.stats["torque_scaled"]
    # the torque limit of 2.5 N m binds on both paths: slower than the kinematic optimum
    assert trajectory.stats["torque_scaled"] and trajectory.duration > kinematic.duration
    assert max(trajectory.verify(LIMITS).max_torque_ratio) > 1 - 1e-3


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_random_waypoints(seed: int) -> None:
    waypoints = random_waypoints(seed)
    for limits in (LIMITS, KINEMATIC):
        assert_valid(planned(waypoints, limits), waypoints, limits)


def test_two_waypoints_are_one_rest_to_rest_segment() -> None:
    trajectory = planned(EQ29_WAYPOINTS, KINEMATIC)
    stats = trajectory.stats
    assert stats["gridpoints"] == 1 and stats["chaining_cost"] == pytest.approx(1.0, abs=1e-12)
    assert stats["single_segment_duration"] == pytest.approx(trajectory.duration, rel=1e-12)
    # an independent ruckig solve of the same segment
    otg, inp, reference = Ruckig(2), InputParameter(2), RuckigTrajectory(2)
    theta = inverse_kinematics(EQ29_WAYPOINTS)
    inp.current_position, inp.target_position = theta[0].tolist(), theta[1].tolist()
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [2.0] * 2, [20.0] * 2, [200.0] * 2
    assert otg.calculate(inp, reference) == Result.Working
    assert trajectory.duration == pytest.approx(reference.duration, rel=1e-12)


def test_an_actuator_that_keeps_still() -> None:
    theta = np.array([[0.9, 0.8], [0.9, 0.9], [0.9, 1.0], [0.9, 0.95]])  # actuator 1 still
    waypoints = forward_kinematics(theta)
    chainings: tuple[Chaining, ...] = ("pass_through", "stop")
    for chaining in chainings:
        trajectory = planned(waypoints, KINEMATIC, chaining)
        assert_valid(trajectory, waypoints, KINEMATIC)
        still = trajectory.at(dense_times(trajectory)).theta[:, 0]
        np.testing.assert_allclose(still, 0.9, atol=1e-12)
    assert (
        planned(waypoints, KINEMATIC, "pass_through").duration
        < planned(waypoints, KINEMATIC, "stop").duration
    )


def test_closed_circle_has_no_single_segment_cost() -> None:
    stats = planned(EQ30_WAYPOINTS, KINEMATIC).stats
    assert stats["single_segment_duration"] == 0.0  # the circle ends where it starts
    assert stats["chaining_cost"] is None


@pytest.mark.parametrize("name", ["eq30", "random"])
def test_pass_through_is_no_slower_than_stop(name: str) -> None:
    waypoints = EQ30_WAYPOINTS if name == "eq30" else random_waypoints(5)
    passing = planned(waypoints, KINEMATIC, "pass_through")
    stopping = planned(waypoints, KINEMATIC, "stop")
    assert_valid(passing, waypoints, KINEMATIC)
    assert_valid(stopping, waypoints, KINEMATIC)
    assert passing.duration <= stopping.duration
    assert passing.stats["stop_duration"] == pytest.approx(stopping.duration, rel=1e-12)
    # the search keeps only shortening steps: never slower than the chain it starts from
    assert passing.duration <= passing.stats["reference_duration"] * (1 + 1e-12)
    if name == "eq30":  # 72 short segments: passing through is many times faster
        assert passing.duration < 0.2 * stopping.duration
    # stopping really stops at every waypoint
    rest = stopping.at(stopping.waypoint_times)
    np.testing.assert_allclose(rest.theta_dot, 0.0, atol=REST_TOL)
    np.testing.assert_allclose(rest.theta_ddot, 0.0, atol=REST_TOL)
    auto = planned(waypoints, LIMITS)
    assert auto.duration == min(auto.stats["torque_feasible_durations"].values())
    if name == "random":  # auto picks the faster under the torque limits too
        for strategy in ("stop", "pass_through"):
            assert auto.duration <= planned(waypoints, LIMITS, strategy).duration * (1 + 1e-12)


@pytest.mark.parametrize("chaining", ["stop", "pass_through"])
def test_actuators_do_not_detour_between_waypoints(chaining: Chaining) -> None:
    """Each actuator stays within its two waypoints' range (stop), or passes it by at most
    OVERSHOOT times the segment's move (pass-through)."""
    waypoints = random_waypoints(6)
    trajectory = planned(waypoints, KINEMATIC, chaining)
    assert isinstance(trajectory.motion, ActuatorMotion)
    theta = inverse_kinematics(waypoints)
    allowed = 0.0 if chaining == "stop" else OVERSHOOT
    for k, (t0, t1) in enumerate(
        zip(trajectory.waypoint_times[:-1], trajectory.waypoint_times[1:], strict=True)
    ):
        x = trajectory.motion.actuator_state(np.linspace(t0, t1, 500))[0]
        low, high = np.minimum(theta[k], theta[k + 1]), np.maximum(theta[k], theta[k + 1])
        slack = allowed * np.max(high - low) + 1e-12
        assert np.all(x >= low - slack) and np.all(x <= high + slack)


def test_motion_is_evaluated_exactly_as_ruckig_does() -> None:
    trajectory = planned(random_waypoints(7), KINEMATIC, "pass_through")
    motion = trajectory.motion
    assert isinstance(motion, ActuatorMotion)
    rng = np.random.default_rng(0)
    for segment, start in zip(motion.segments, motion.starts, strict=True):
        local = rng.uniform(0.0, segment.duration, 40)
        ours = motion.actuator_state(local + start)
        theirs = np.array([segment.trajectory.at_time(t) for t in local])  # (40, 3, 2)
        for order in range(3):
            np.testing.assert_allclose(ours[order], theirs[:, order], rtol=0, atol=1e-12)
    # a pickled trajectory (as a process pool returns it) evaluates the same
    copy = pickle.loads(pickle.dumps(trajectory))
    t = np.linspace(0.0, trajectory.duration, 101)
    np.testing.assert_array_equal(copy.at(t).torque, trajectory.at(t).torque)
    # the jerk is the derivative of the acceleration, away from the switches
    t = rng.uniform(0.0, trajectory.duration, 200)
    step = 1e-7
    numeric = (motion.actuator_state(t + step)[2] - motion.actuator_state(t - step)[2]) / (2 * step)
    switches = motion.knots()
    clear = np.min(np.abs(t[:, None] - switches[None, :]), axis=1) > 2 * step
    np.testing.assert_allclose(numeric[clear], actuator_jerk(motion, t)[clear], atol=1e-3)


def test_torque_limit_just_above_static_gravity_is_met_by_scaling() -> None:
    """Generous kinematic limits, torque limit 10% above the largest static torque on the path:
    the planner slows the motion uniformly to the largest scale that passes."""
    generous = Limits((1e3, 1e3), (20.0, 20.0), (500.0, 500.0), (2e4, 2e4))
    free = planned(EQ29_WAYPOINTS, generous)
    sample = free.at(dense_times(free))
    rest = np.zeros_like(sample.phi)
    static = np.abs(actuator_torque(sample.phi, rest, rest)).max()
    torque = 1.1 * float(static)
    limits = Limits((torque, torque), generous.velocity, generous.acceleration, generous.jerk)
    scaled = planned(EQ29_WAYPOINTS, limits)
    assert_valid(scaled, EQ29_WAYPOINTS, limits)
    stats = scaled.stats
    s = stats["limit_scale"]
    assert stats["torque_scaled"] and 0.0 < s < 0.5
    assert 1 <= stats["iterations"] <= MAX_SCALE_STEPS
    assert max(scaled.verify(limits).max_torque_ratio) > 1 - 1e-3
    np.testing.assert_allclose(stats["kinematic_limits"]["velocity"], 20.0 * s**0.5, rtol=1e-12)
    np.testing.assert_allclose(stats["kinematic_limits"]["acceleration"], 500.0 * s, rtol=1e-12)
    np.testing.assert_allclose(stats["kinematic_limits"]["jerk"], 2e4 * s**1.5, rtol=1e-12)
    # the same curve played 1/sqrt(s) times slower
    assert scaled.duration == pytest.approx(free.duration / s**0.5, rel=TIME_SCALE_TOL)
    t = np.linspace(0.0, free.duration, 50)
    np.testing.assert_allclose(scaled.at(t / s**0.5).phi, free.at(t).phi, atol=1e-12)
    # and the largest such scale: a little faster breaks a torque limit
    motion = scaled.motion
    assert isinstance(motion, ActuatorMotion)
    faster = Trajectory(
        motion.time_scaled(1 + 3 * SCALE_RTOL),
        "ruckig",
        "time",
        "rigid_body",
        scaled.waypoint_times,
    )
    assert not faster.verify(limits).ok


def test_time_scaling_is_what_ruckig_returns_for_scaled_limits() -> None:
    """The documented identity behind the torque scaling, on ruckig itself."""
    theta = inverse_kinematics(random_waypoints(8)[:2])
    s = 0.3
    durations, samples = [], []
    for factor in (1.0, s):
        otg, inp, trajectory = Ruckig(2), InputParameter(2), RuckigTrajectory(2)
        inp.current_position, inp.target_position = theta[0].tolist(), theta[1].tolist()
        inp.current_velocity = inp.target_velocity = [0.3 * factor**0.5, -0.2 * factor**0.5]
        inp.max_velocity = [2.0 * factor**0.5] * 2
        inp.max_acceleration = [20.0 * factor] * 2
        inp.max_jerk = [200.0 * factor**1.5] * 2
        assert otg.calculate(inp, trajectory) == Result.Working
        durations.append(trajectory.duration)
        samples.append(
            [trajectory.at_time(u * trajectory.duration)[0] for u in np.linspace(0, 1, 9)]
        )
    assert durations[1] == pytest.approx(durations[0] / s**0.5, rel=1e-9)
    np.testing.assert_allclose(samples[1], samples[0], atol=1e-9)


def test_missing_acceleration_or_jerk_limit_is_invalid_input() -> None:
    for name in ("acceleration", "jerk"):
        values = {"acceleration": (20.0, 20.0), "jerk": (200.0, 200.0)}
        values[name] = None  # type: ignore[assignment]
        limits = Limits((2.5, 2.5), (2.0, 2.0), **values)
        with pytest.raises(InvalidInput) as error:
            plan(PlanInput(EQ29_WAYPOINTS, limits, method="ruckig"))
        assert error.value.field == f"limits.{name}"
        assert name in error.value.message


def test_static_gravity_above_the_torque_limit_is_infeasible() -> None:
    waypoints = random_waypoints(9)
    rest = np.zeros_like(waypoints)
    static = np.abs(actuator_torque(waypoints, rest, rest))
    k, i = np.unravel_index(int(np.argmax(static)), static.shape)
    torque = 0.9 * float(static[k, i])
    limits = Limits((torque, torque), LIMITS.velocity, LIMITS.acceleration, LIMITS.jerk)
    with pytest.raises(Infeasible) as error:
        plan(PlanInput(waypoints, limits, method="ruckig"))
    assert error.value.field == "limits.torque" and error.value.index == i
    assert f"actuator {i + 1} at waypoint {k}" in error.value.message
    assert f"{static[k, i]:.4g} N m" in error.value.message


def test_other_inputs_are_rejected() -> None:
    with pytest.raises(InvalidInput) as error:
        plan(PlanInput(EQ29_WAYPOINTS, LIMITS, method="ruckig", start_speed=0.1))
    assert error.value.field == "start_speed"
    with pytest.raises(InvalidInput) as error:
        plan(
            PlanInput(
                EQ29_WAYPOINTS, LIMITS, method="ruckig", objective="peak_torque", duration=1.0
            )
        )
    assert error.value.field == "objective"
    with pytest.raises(InvalidInput) as error:
        plan_ruckig(
            PlanProblem.of(PlanInput(EQ29_WAYPOINTS, LIMITS, method="ruckig")), chaining="sometimes"
        )  # type: ignore[arg-type]
    assert error.value.field == "chaining"
    with pytest.raises(InvalidInput) as error:
        actuator_jerk(MotionSequence(()), [0.0])  # type: ignore[arg-type]
    assert error.value.field == "trajectory"


def test_registered_as_a_method() -> None:
    assert METHODS["ruckig"].__name__ == plan_ruckig.__name__  # imported on first use
    assert OBJECTIVES["ruckig"] == ("time",)


# Durations of a per-actuator pattern search run long (104,816 segments on eq. 30), kept as
# data: the search may be at most 1% slower.
PATTERN_SEARCH_DURATIONS = {"LIMITS": 1.601580, "KINEMATIC": 1.366819}  # [s] eq. 30, auto
SEARCH_SEGMENTS_EQ30 = 5_000  # ruckig segments the eq. 30 search plans at the most (it plans 4,660)


@pytest.mark.parametrize("name", ["LIMITS", "KINEMATIC"])
def test_eq30_search_is_cheaper_and_as_fast(name: str) -> None:
    limits = LIMITS if name == "LIMITS" else KINEMATIC
    trajectory = planned(EQ30_WAYPOINTS, limits)
    stats = trajectory.stats
    assert stats["chaining"] == "pass_through"
    assert trajectory.duration <= PATTERN_SEARCH_DURATIONS[name] * 1.01
    assert stats["search_segments"] < SEARCH_SEGMENTS_EQ30
    # the torque scaling starts at its samples' bound: one or two dense verifications
    assert stats["iterations"] <= (2 if name == "LIMITS" else 0)


# Kinematic durations of the search without the polish's early stop (11,685 segments on eq. 30)
# on eq. 30's every 2nd and 4th waypoint, kept as data: a fixed smaller budget that fits eq. 30
# in 100 ms leaves such mid-size problems up to 17% slower; the early stop may not.
MID_SIZE_DURATIONS = {2: 1.289256, 4: 1.182238}  # [s] KINEMATIC, auto


@pytest.mark.parametrize("every", [2, 4])
def test_mid_size_chains_are_as_fast_as_before(every: int) -> None:
    trajectory = planned(EQ30_WAYPOINTS[::every], KINEMATIC)
    assert trajectory.stats["chaining"] == "pass_through"
    assert trajectory.duration <= MID_SIZE_DURATIONS[every] * 1.01


ROUND_OFF_TOL = 1e-9  # relative: a plan through waypoints moved by one ulp, against the plan
ROUND_OFF_MOVES = 3  # seeded one-ulp moves of every waypoint coordinate tried


@pytest.mark.parametrize("every", [1, 4])
def test_round_off_does_not_change_the_plan(every: int) -> None:
    """Another CPU rounds the waypoints' actuator angles differently in the last bit (numpy's
    AVX-512 trigonometry does); the search's answer may not depend on it (docs/ruckig.md,
    "Round-off"). Without LIMIT_MARGIN such moves change eq. 30's every 4th waypoint's plan
    by up to 0.14% and eq. 30's by 3.5%."""
    waypoints = EQ30_WAYPOINTS[::every]
    duration = planned(waypoints, KINEMATIC).duration
    rng = np.random.default_rng(0)
    for _ in range(ROUND_OFF_MOVES):
        moved = waypoints + rng.integers(-1, 2, waypoints.shape) * np.spacing(waypoints)
        assert planned(moved, KINEMATIC).duration == pytest.approx(duration, rel=ROUND_OFF_TOL)


@pytest.mark.parametrize("name", ["eq30", "random"])
def test_torque_bound_on_refined_samples_is_the_dense_one(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The bound on s from 2 ms samples refined beside their peak is the one 1 ms samples
    give, to well within the first probe's margin (SCALE_RTOL / 2); so is the bound of one
    pass over every 1 ms sample (a motion of at most ONE_PASS_SAMPLES samples), and it is no
    larger: its samples include the refined ones."""
    from planner.planners.ruckig import torque

    waypoints = EQ30_WAYPOINTS if name == "eq30" else random_waypoints(3)
    trajectory = planned(waypoints)
    motion = trajectory.motion
    assert isinstance(motion, ActuatorMotion)
    problem = PlanProblem.of(PlanInput(waypoints, LIMITS, method="ruckig"))
    unit = torque.ruckig_trajectory(
        problem, motion.time_scaled(1 / trajectory.stats["limit_scale"])
    )
    monkeypatch.setattr(torque, "ONE_PASS_SAMPLES", 0)
    refined = torque._largest_scale(problem, unit, 1.0, "test")
    monkeypatch.setattr(torque, "ONE_PASS_SAMPLES", 10**9)
    one_pass = torque._largest_scale(problem, unit, 1.0, "test")
    monkeypatch.setattr(torque, "ONE_PASS_SAMPLES", 0)
    monkeypatch.setattr(torque, "BOUND_PERIOD", VERIFY_PERIOD)
    monkeypatch.setattr(torque, "BOUND_BAND", 0.0)
    dense = torque._largest_scale(problem, unit, 1.0, "test")
    assert refined == pytest.approx(dense, rel=SCALE_RTOL / 20)
    assert one_pass == pytest.approx(dense, rel=SCALE_RTOL / 20)
    assert one_pass <= refined
    assert refined == pytest.approx(trajectory.stats["limit_scale"], rel=SCALE_RTOL)


def test_package_exports_its_public_names() -> None:
    import planner.planners.ruckig as package

    for name in package.__all__:
        assert getattr(package, name) is not None
    assert package.plan_ruckig is plan_ruckig and package.ActuatorMotion is ActuatorMotion


def test_the_motion_s_own_kinematics_are_the_ones_solved_for_its_poses() -> None:
    """A ruckig motion finds its poses by forward kinematics and solves their kinematics on the
    way; the trajectory takes those (``Trajectory.platform``) instead of solving them again:
    the same numbers, bit for bit, and the samples at every knot as ``at`` gives them. A
    trajectory of another mechanism than the motion's solves its own."""
    trajectory = planned(EQ29_WAYPOINTS)
    motion = trajectory.motion
    assert isinstance(motion, ActuatorMotion) and knows_jerk(motion)
    t = np.linspace(0.0, trajectory.duration, 97)
    phi, phi_dot, phi_ddot, state = trajectory.platform(t, left=True)
    alone = motion.platform_state(t, left=True)
    for mine, theirs in zip((phi, phi_dot, phi_ddot), alone, strict=True):
        np.testing.assert_array_equal(mine, theirs)
    solved = differential_kinematics(phi, trajectory.mech, trajectory.mode)
    for name in ("theta", "jacobian", "hessian"):
        np.testing.assert_array_equal(getattr(state, name), getattr(solved, name))
    knots = motion.knots()
    right, left = trajectory.both_sides(knots, np.arange(len(knots)))
    own = trajectory.at(knots)
    for name in ("theta", "theta_dot", "theta_ddot", "torque"):
        np.testing.assert_array_equal(getattr(right, name), getattr(own, name))
        # the left side takes the right side's kinematics where the poses agree (SAME_POSE)
        mine, alone = getattr(left, name), getattr(trajectory.at(knots, left=True), name)
        np.testing.assert_allclose(mine, alone, rtol=1e-12, atol=1e-12)
    bent = replace(trajectory.mech, alpha2=trajectory.mech.alpha2 + 1e-3)  # another geometry
    theirs = replace(trajectory, mech=bent).platform(t, left=True)[3]
    np.testing.assert_array_equal(theirs.theta, differential_kinematics(phi, bent).theta)
    assert np.abs(theirs.theta - state.theta).max() > 1e-5


PATH_LIMITS = Limits(torque=(2.5, 2.5), velocity=(2.0, 2.0), acceleration=(20.0, 20.0))


def test_only_a_motion_with_a_jerk_knows_its_jerk() -> None:
    ruckig = planned(EQ29_WAYPOINTS).motion
    path = plan(PlanInput(EQ29_WAYPOINTS, PATH_LIMITS, method="toppra")).motion
    assert knows_jerk(ruckig) and isinstance(ruckig, JerkMotion)
    assert not knows_jerk(path) and not isinstance(path, JerkMotion)
    assert knows_jerk(MotionSequence((ruckig,))) is False
