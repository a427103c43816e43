"""The ``ruckig`` planner from a moving start (docs/ruckig.md, "From a moving start").

Starts are taken from valid ruckig plans at several times (the plan's own theta, theta_dot,
theta_ddot there) and planned again to the waypoints still ahead, or to new ones: the first
returned sample is the start, every limit holds (the plan's own dense check), the actuator
velocity and acceleration are continuous; a start the limits cannot hold brakes first and
says so; a start at rest gives the rest-to-rest plan; another mechanism than Table 1.
"""

from __future__ import annotations

from dataclasses import replace
from math import radians
from typing import Any

import numpy as np
import pytest

from planner import (
    Infeasible,
    InvalidInput,
    Limits,
    Mechanism,
    PlanInput,
    Trajectory,
    inverse_kinematics,
    plan,
)
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.planners.ruckig import plan_ruckig
from planner.planners.ruckig.start import BrakingVerification
from planner.problem import PlanProblem
from planner.start import StartState
from planner.tightening import sampled_within_limits
from planner.trajectory import LIMIT_TOLERANCE, VERIFY_PERIOD

LIMITS = Limits(
    torque=(2.5, 2.5), velocity=(2.0, 2.0), acceleration=(20.0, 20.0), jerk=(200.0, 200.0)
)
KINEMATIC = Limits(
    torque=(1e3, 1e3), velocity=(2.0, 2.0), acceleration=(20.0, 20.0), jerk=(200.0, 200.0)
)
OTHER = Mechanism(alpha1=radians(35), alpha2=radians(40), beta=radians(45), mass=8.0)
OTHER_LIMITS = Limits(
    torque=(6.0, 6.0), velocity=(3.0, 3.0), acceleration=(50.0, 50.0), jerk=(1000.0, 1000.0)
)
OTHER_TARGETS = np.radians([[8.0, -5.0], [-6.0, 7.0], [4.0, 4.0]])  # from (0, 0) deg
SMALL = np.radians([[0.0, 0.0], [6.0, -4.0], [-3.0, 7.0], [5.0, 5.0]])  # 4 waypoints
PERIOD = 2e-3  # [s] of the returned samples
POSITION_TOL = 1e-9  # [rad] the first sample's theta against the start
RATE_TOL = 1e-6  # [rad/s], [rad/s^2] its theta_dot and theta_ddot
CONTINUITY_TOL = 1e-8  # [rad/s] one-sided velocities at every knot; accelerations 1e3 times

_sources: dict[tuple[Any, ...], Trajectory] = {}


def source(waypoints: np.ndarray, limits: Limits, mech: Mechanism = Mechanism()) -> Trajectory:
    """The plan the starts are taken from (shared between tests)."""
    key = (waypoints.tobytes(), limits, mech)
    if key not in _sources:
        _sources[key] = plan(PlanInput(waypoints, limits, method="ruckig", mech=mech))
    return _sources[key]


def state_at(trajectory: Trajectory, t: float) -> StartState:
    """The actuators' state of ``trajectory`` at time t [s]."""
    sample = trajectory.at([t])
    return StartState(
        tuple(sample.theta[0]), tuple(sample.theta_dot[0]), tuple(sample.theta_ddot[0])
    )


def replanned(
    targets: np.ndarray, limits: Limits, start: StartState, mech: Mechanism = Mechanism()
) -> Trajectory:
    request = PlanInput(
        targets, limits, method="ruckig", mech=mech, start=start, sample_period=PERIOD
    )
    return plan(request)


def assert_from_start(trajectory: Trajectory, start: StartState, targets: np.ndarray) -> None:
    """The first sample is the start, the plan's own check passed, the rates are continuous
    and every target is passed in order."""
    first = trajectory.samples
    assert first is not None
    np.testing.assert_allclose(first.time[0], 0.0, atol=0.0)
    np.testing.assert_allclose(first.theta[0], start.position, rtol=0, atol=POSITION_TOL)
    np.testing.assert_allclose(first.theta_dot[0], start.velocity, rtol=0, atol=RATE_TOL)
    np.testing.assert_allclose(first.theta_ddot[0], start.acceleration, rtol=0, atol=RATE_TOL)
    check = trajectory.verification
    assert check is not None and check.ok, check
    t = trajectory.dense_times(VERIFY_PERIOD)
    right, left = trajectory.at(t), trajectory.at(t, left=True)
    np.testing.assert_allclose(right.theta_dot, left.theta_dot, rtol=0, atol=CONTINUITY_TOL)
    np.testing.assert_allclose(right.theta_ddot, left.theta_ddot, rtol=0, atol=1e3 * CONTINUITY_TOL)
    times = trajectory.waypoint_times
    assert len(times) == len(targets) + 1 and np.all(np.diff(times) > 0)
    np.testing.assert_allclose(trajectory.at(times[1:]).phi, targets, atol=1e-8)
    end = trajectory.at([trajectory.duration])
    np.testing.assert_allclose(end.theta_dot, 0.0, atol=1e-9)
    np.testing.assert_allclose(end.theta_ddot, 0.0, atol=1e-9)


CASES = {
    "eq29": (EQ29_WAYPOINTS, LIMITS),
    "eq29_kinematic": (EQ29_WAYPOINTS, KINEMATIC),
    "small": (SMALL, LIMITS),
    "small_kinematic": (SMALL, KINEMATIC),
    "eq30_every_8th": (EQ30_WAYPOINTS[::8], LIMITS),
}


@pytest.mark.parametrize(
    ("name", "share"),
    [
        ("eq29", 0.1),
        ("eq29", 0.5),
        ("eq29", 0.77),
        ("eq29_kinematic", 0.33),
        ("small", 0.2),
        ("small", 0.6),
        ("small_kinematic", 0.45),
        ("eq30_every_8th", 0.33),
    ],
)
def test_a_plan_from_a_state_of_a_plan_to_its_remaining_waypoints(name: str, share: float) -> None:
    waypoints, limits = CASES[name]
    plan_before = source(waypoints, limits)
    t = share * plan_before.duration
    start = state_at(plan_before, t)
    ahead = waypoints[int(np.searchsorted(plan_before.waypoint_times, t, side="right")) :]
    trajectory = replanned(ahead, limits, start)
    assert_from_start(trajectory, start, ahead)
    assert trajectory.stats["braking"] is None  # a plan's own state is one its limits hold
    assert trajectory.stats["start_strategy"] == "chain"


@pytest.mark.parametrize("name", ["eq29", "small"])
def test_a_plan_from_a_state_of_a_plan_to_new_targets(name: str) -> None:
    waypoints, limits = CASES[name]
    plan_before = source(waypoints, limits)
    start = state_at(plan_before, 0.4 * plan_before.duration)
    targets = np.radians([[5.0, -3.0], [-4.0, 6.0]])
    trajectory = replanned(targets, limits, start)
    assert_from_start(trajectory, start, targets)


@pytest.mark.parametrize("limits", [LIMITS, KINEMATIC], ids=["torque", "kinematic"])
def test_a_start_at_rest_gives_the_rest_to_rest_plan(limits: Limits) -> None:
    waypoints = EQ30_WAYPOINTS[::8]
    start = StartState(tuple(inverse_kinematics(waypoints[:1])[0]))
    from_rest = plan(PlanInput(waypoints, limits, method="ruckig"))
    from_start = plan(PlanInput(waypoints[1:], limits, method="ruckig", start=start))
    assert from_start.duration == pytest.approx(from_rest.duration, rel=0, abs=1e-12)
    assert from_start.stats["chaining"] == from_rest.stats["chaining"]
    assert from_start.stats["braking"] is None and "start_strategy" not in from_start.stats


def test_the_stop_chain_rests_at_every_waypoint_after_the_start() -> None:
    plan_before = source(SMALL, KINEMATIC)
    start = state_at(plan_before, 0.2 * plan_before.duration)
    ahead = SMALL[1:]
    problem = PlanProblem.of(PlanInput(ahead, KINEMATIC, method="ruckig", start=start))
    trajectory = plan_ruckig(problem, chaining="stop")
    rest = trajectory.at(trajectory.waypoint_times[1:])
    np.testing.assert_allclose(rest.theta_dot, 0.0, atol=1e-9)
    np.testing.assert_allclose(rest.theta_ddot, 0.0, atol=1e-9)
    first = trajectory.at([0.0])
    np.testing.assert_allclose(first.theta_dot[0], start.velocity, atol=RATE_TOL)
    assert trajectory.verification is not None and trajectory.verification.ok


def test_another_mechanism_from_a_state_of_its_own_plan() -> None:
    waypoints = np.concatenate([np.zeros((1, 2)), OTHER_TARGETS])
    plan_before = source(waypoints, OTHER_LIMITS, OTHER)
    t = 0.4 * plan_before.duration
    start = state_at(plan_before, t)
    ahead = waypoints[int(np.searchsorted(plan_before.waypoint_times, t, side="right")) :]
    trajectory = replanned(ahead, OTHER_LIMITS, start, OTHER)
    assert_from_start(trajectory, start, ahead)
    assert trajectory.mech == OTHER


def other_start(velocity: tuple[float, float], acceleration: tuple[float, float]) -> StartState:
    """A start at the pose (0, 0) deg of OTHER."""
    theta = inverse_kinematics(np.zeros((1, 2)), OTHER)[0]
    return StartState((float(theta[0]), float(theta[1])), velocity, acceleration)


@pytest.mark.parametrize(
    ("velocity", "acceleration", "reason"),
    [
        ((4.2, 0.5), (0.0, 0.0), "start.velocity of actuator 1 is 4.2 rad/s, above its limit 3"),
        ((2.8, 0.0), (25.0, 0.0), "reach 3.1125 rad/s, above its velocity limit 3 rad/s"),
    ],
)
def test_a_start_the_limits_cannot_hold_brakes_first_and_says_so(
    velocity: tuple[float, float], acceleration: tuple[float, float], reason: str
) -> None:
    start = other_start(velocity, acceleration)
    trajectory = replanned(OTHER_TARGETS, OTHER_LIMITS, start, OTHER)
    braking = trajectory.stats["braking"]
    assert braking is not None and reason in braking["reason"]
    assert braking["duration"] > 0.0
    check = trajectory.verification
    assert isinstance(check, BrakingVerification) and check.ok and max(check.brake) > 0.0
    # during the brake only actuator 1's velocity is over its limit; torque and jerk never
    sample = trajectory.samples
    assert sample is not None
    np.testing.assert_allclose(sample.theta[0], start.position, atol=POSITION_TOL)
    np.testing.assert_allclose(sample.theta_dot[0], start.velocity, atol=RATE_TOL)
    np.testing.assert_allclose(sample.theta_ddot[0], start.acceleration, atol=RATE_TOL)
    bound = 1.0 + LIMIT_TOLERANCE
    after = sample.time >= check.brake[0]
    assert np.all(np.abs(sample.theta_dot[after]) <= np.asarray(OTHER_LIMITS.velocity) * bound)
    assert np.all(np.abs(sample.torque) <= np.asarray(OTHER_LIMITS.torque) * bound)
    assert np.max(np.abs(sample.theta_dot[:, 0])) > OTHER_LIMITS.velocity[0]


def test_a_braking_plan_solved_again_for_its_samples_excuses_its_brake_again() -> None:
    """planner.tightening.sampled_within_limits re-solves a plan whose samples its check does
    not cover and checks the re-solve the way its planner did: a braking plan's re-solve
    excuses its brake (BrakingVerification.redone), where a plain check fails on it."""
    start = other_start((4.2, 0.5), (0.0, 0.0))
    problem = PlanProblem.of(
        PlanInput(OTHER_TARGETS, OTHER_LIMITS, method="ruckig", mech=OTHER, start=start)
    )
    braking = plan_ruckig(problem)
    own = braking.verification
    assert isinstance(own, BrakingVerification) and own.ok
    assert not braking.verify(OTHER_LIMITS).ok  # over the velocity limit during the brake
    redone = own.redone(braking, OTHER_LIMITS)
    assert isinstance(redone, BrakingVerification) and redone.ok and redone.brake == own.brake
    # handed without its check, the plan fails the plain one, so it is solved again
    unchecked = replace(braking, verification=None)
    sampled = sampled_within_limits(problem, plan_ruckig, unchecked, PERIOD)
    assert isinstance(sampled.verification, BrakingVerification) and sampled.verification.ok
    assert sampled.stats["sample_tightenings"] == 1
    assert sampled.samples is not None
    np.testing.assert_allclose(sampled.samples.theta_dot[0], start.velocity, atol=RATE_TOL)


def test_a_start_too_fast_to_stop_is_infeasible_naming_start_velocity() -> None:
    with pytest.raises(Infeasible) as error:
        replanned(OTHER_TARGETS, OTHER_LIMITS, other_start((7.0, 0.0), (0.0, 0.0)), OTHER)
    assert error.value.field == "start.velocity"
    assert "too fast to stop" in error.value.message and "N m" in error.value.message
    assert "slower start" in error.value.message


@pytest.mark.parametrize(
    ("velocity", "acceleration", "field"),
    [((30.0, 0.0), (0.0, 0.0), "start.velocity"), ((1.0, 0.0), (80.0, 0.0), "start.acceleration")],
)
def test_a_start_over_the_torque_limits_itself_is_infeasible(
    velocity: tuple[float, float], acceleration: tuple[float, float], field: str
) -> None:
    with pytest.raises(Infeasible) as error:
        replanned(OTHER_TARGETS, OTHER_LIMITS, other_start(velocity, acceleration), OTHER)
    assert error.value.field == field and error.value.index == 0
    assert "the start state itself needs" in error.value.message


def test_a_moving_start_ends_at_rest_only() -> None:
    start = other_start((1.0, 0.0), (0.0, 0.0))
    with pytest.raises(InvalidInput) as error:
        plan(
            PlanInput(
                OTHER_TARGETS, OTHER_LIMITS, method="ruckig", mech=OTHER, start=start, end_speed=0.1
            )
        )
    assert error.value.field == "end_speed"


def test_braking_to_rest_first_then_the_chain_from_rest() -> None:
    """The fallback where no chain from the start holds the limits (``brake_first``), here
    called directly: it leaves the start exactly, rests at its braked pose and goes on from
    there through every target, all of it within the limits but the excused ones."""
    from planner.planners.ruckig.brake import brake_first
    from planner.planners.ruckig.segment import kinematic_limits
    from planner.planners.ruckig.start import MovingStart

    start = other_start((5.0, 0.0), (0.0, 0.0))
    problem = PlanProblem.of(
        PlanInput(OTHER_TARGETS, OTHER_LIMITS, method="ruckig", mech=OTHER, start=start)
    )
    moving = MovingStart.of(problem, kinematic_limits(OTHER_LIMITS))
    assert moving is not None and moving.excused == (True, False)
    trajectory = brake_first(problem, moving, plan_ruckig)
    braking = trajectory.stats["braking"]
    assert trajectory.stats["start_strategy"] == "brake_first"
    assert "start.velocity of actuator 1 is 5 rad/s" in braking["reason"]
    assert 0.0 < braking["scale"] <= 1.0
    first = trajectory.at([0.0, braking["duration"]])
    np.testing.assert_allclose(first.theta[0], start.position, atol=POSITION_TOL)
    np.testing.assert_allclose(first.theta_dot[0], start.velocity, atol=RATE_TOL)
    np.testing.assert_allclose(first.theta_dot[1], 0.0, atol=1e-9)  # at rest after braking
    np.testing.assert_allclose(first.phi[1], braking["pose"], atol=1e-9)
    check = trajectory.verification
    assert isinstance(check, BrakingVerification) and check.ok
    assert check.brake == (braking["duration"], 0.0)
    times = trajectory.waypoint_times
    assert len(times) == len(OTHER_TARGETS) + 1
    np.testing.assert_allclose(trajectory.at(times[1:]).phi, OTHER_TARGETS, atol=1e-8)


def test_a_braking_segment_is_evaluated_exactly_as_ruckig_does() -> None:
    """The brake pre-trajectory's phases come before the profile's (``phase_arrays``): the
    motion equals ruckig's ``at_time`` there too, and a pickled copy keeps the brake."""
    import pickle

    from planner.planners.ruckig import ActuatorMotion

    start = other_start((4.2, 0.5), (0.0, 0.0))
    problem = PlanProblem.of(
        PlanInput(OTHER_TARGETS, OTHER_LIMITS, method="ruckig", mech=OTHER, start=start)
    )
    trajectory = plan_ruckig(problem, chaining="stop")
    motion = trajectory.motion
    assert isinstance(motion, ActuatorMotion)
    first = motion.segments[0]
    assert first.brake[0] > 0.0 and first.trajectory is not None
    local = np.random.default_rng(0).uniform(0.0, first.duration, 40)
    ours = motion.actuator_state(local)
    theirs = np.array([first.trajectory.at_time(t) for t in local])  # (40, 3, 2)
    for order in range(3):
        np.testing.assert_allclose(ours[order], theirs[:, order], rtol=0, atol=1e-12)
    copy = pickle.loads(pickle.dumps(trajectory))
    assert copy.motion.segments[0].brake == first.brake
