"""The ``ruckig`` planner from a moving start (docs/ruckig.md, "From a moving start").

Starts are taken from valid ruckig plans at several times (the plan's own theta, theta_dot,
theta_ddot there) and planned again to the waypoints still ahead, or to new ones: the first
returned sample is the start, every limit holds (the plan's own dense check), the actuator
velocity and acceleration are continuous; a start the limits cannot hold brakes first and
says so; one whose acceleration needs more torque than its limit brakes that acceleration and
holds the torque limit after its torque window; a start at rest gives the rest-to-rest plan;
another mechanism than Table 1.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from math import radians
from types import SimpleNamespace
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
from planner.deadline import Deadline
from planner.jit import NO_JIT
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.planners.ruckig import ActuatorMotion, plan_ruckig
from planner.planners.ruckig import head as head_search
from planner.planners.ruckig.start import BrakingVerification
from planner.planners.ruckig.torque import Planned
from planner.problem import PlanProblem
from planner.start import StartState
from planner.tightening import sampled_within_limits
from planner.trajectory import LIMIT_TOLERANCE, VERIFY_PERIOD
from tests.helpers.starts import start_torque, torque_over_start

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


def test_a_start_over_the_torque_limits_coasting_is_infeasible_naming_start_velocity() -> None:
    """No plan changes the state it starts in: a start whose torque is over a limit even
    without its acceleration is refused."""
    with pytest.raises(Infeasible) as error:
        replanned(OTHER_TARGETS, OTHER_LIMITS, other_start((30.0, 0.0), (0.0, 0.0)), OTHER)
    assert error.value.field == "start.velocity" and error.value.index == 0
    assert "the start state itself needs" in error.value.message


TORQUE_OVER = 1.2  # the start's torque over the limit, relative (the test's starts)


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["positive", "negative"])
@pytest.mark.parametrize("actuator", [0, 1])
def test_a_start_acceleration_over_the_torque_limit_brakes_it_and_says_so(
    actuator: int, sign: float
) -> None:
    """A state of a plan at its largest acceleration of one sign, that acceleration scaled
    until its torque is TORQUE_OVER times the limit (coasting within): the plan leaves it
    exactly, excuses that actuator's torque only during its torque window, where the torque
    comes down to the limit, and holds every limit after it, the jerk limit everywhere."""
    plan_before = source(SMALL, LIMITS)
    t, start = torque_over_start(plan_before, actuator, sign, TORQUE_OVER, LIMITS.torque[0])
    measured = start_torque(plan_before, start)
    np.testing.assert_allclose(abs(measured[actuator]), TORQUE_OVER * 2.5, rtol=1e-9)
    assert abs(start.acceleration[actuator]) < LIMITS.acceleration[actuator]  # a kinematic start
    ahead = SMALL[int(np.searchsorted(plan_before.waypoint_times, t, side="right")) :]
    trajectory = replanned(ahead, LIMITS, start)
    assert_from_start(trajectory, start, ahead)  # first sample, own check ok, targets reached
    braking = trajectory.stats["braking"]
    n = actuator + 1
    named = f"start.acceleration {start.acceleration[actuator]:.6g} rad/s^2 of actuator {n}"
    assert named in braking["reason"]
    assert "needs 3 N m, above its 2.5 N m torque limit" in braking["reason"]
    window = braking["torque_durations"][actuator]
    assert 0.0 < window <= braking["duration"] and braking["torque_durations"][1 - actuator] == 0
    check = trajectory.verification
    assert isinstance(check, BrakingVerification) and check.brake == (0.0, 0.0)
    assert check.torque_brake == tuple(braking["torque_durations"])
    # the window is the time the accelerations need at the jerk limit to reach the head's
    # acceleration limits: the start's acceleration over them, over the jerk limit
    head = braking["scale"] * LIMITS.acceleration[0]
    over = np.max(np.abs(start.acceleration) - head) / LIMITS.jerk[0]
    assert window == pytest.approx(over, rel=1e-12)
    dense = trajectory.dense_times(VERIFY_PERIOD)
    sample = trajectory.at(dense)
    bound = 1.0 + LIMIT_TOLERANCE
    limit = np.asarray(LIMITS.torque)
    after = dense >= window
    assert np.all(np.abs(sample.torque[after]) <= limit * bound)
    inside = np.abs(sample.torque[~after, actuator])  # over the limit at first, then down
    assert inside[0] == pytest.approx(TORQUE_OVER * 2.5, rel=1e-9)
    assert np.all(np.diff(inside) <= 1e-9)  # [N m]: rounding where two dense times nearly meet
    end = trajectory.at([window]).torque[0, actuator]
    assert abs(end) <= limit[actuator] * bound
    jerks = [trajectory.motion.actuator_jerk(dense, left) for left in (False, True)]
    for jerk in jerks:
        assert np.all(np.abs(jerk) <= np.asarray(LIMITS.jerk) * bound)
    # honest: unexcused, the check sees the start's own torque
    assert trajectory.verify(LIMITS).max_torque_ratio[actuator] >= TORQUE_OVER * (1 - 1e-9)


def test_a_start_over_the_acceleration_and_the_torque_limit_brakes_for_both() -> None:
    """Above its acceleration limit and needing more torque than its limit: the velocity and
    acceleration excused during the brake, the torque during the torque window."""
    start = other_start((1.0, 0.0), (80.0, 0.0))
    trajectory = replanned(OTHER_TARGETS, OTHER_LIMITS, start, OTHER)
    braking = trajectory.stats["braking"]
    assert "start.acceleration of actuator 1 is 80 rad/s^2, above its limit" in braking["reason"]
    assert "torque limit" in braking["reason"]
    check = trajectory.verification
    assert isinstance(check, BrakingVerification) and check.ok
    assert check.brake[0] > 0.0 and check.torque_brake[0] > 0.0
    assert check.torque_brake[0] == pytest.approx(braking["torque_durations"][0], rel=0)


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


def test_braking_to_rest_first_from_a_start_acceleration_over_the_torque_limit() -> None:
    """The fallback braking to rest excuses the torque only during its torque window too."""
    from planner.planners.ruckig.brake import brake_first
    from planner.planners.ruckig.segment import kinematic_limits
    from planner.planners.ruckig.start import MovingStart

    _, start = torque_over_start(source(SMALL, LIMITS), 0, 1.0, TORQUE_OVER, LIMITS.torque[0])
    problem = PlanProblem.of(PlanInput(SMALL[1:], LIMITS, method="ruckig", start=start))
    moving = MovingStart.of(problem, kinematic_limits(LIMITS))
    assert moving is not None and moving.torque_excused == (True, False)
    trajectory = brake_first(problem, moving, plan_ruckig)
    window = trajectory.stats["braking"]["torque_durations"][0]
    check = trajectory.verification
    assert isinstance(check, BrakingVerification) and check.ok and window > 0.0
    assert check.torque_brake == (window, 0.0)
    dense = trajectory.dense_times(VERIFY_PERIOD)
    torque = trajectory.at(dense[dense >= window]).torque
    assert np.all(np.abs(torque) <= np.asarray(LIMITS.torque) * (1.0 + LIMIT_TOLERANCE))
    np.testing.assert_allclose(
        trajectory.at([0.0]).theta_ddot[0], start.acceleration, atol=RATE_TOL
    )


# Re-plans recorded in benchmarks.replan's loop (2026-12-21; limits REPLAN_LIMITS): a start
# whose first failing head's bound puts the next scale within HEAD_REFINE_GAP of it (6 head
# checks before, 3 bisections among them), and one whose bound-guided steps stall (19 checks
# before: 16 scales each 0.6-0.8% lower than the one before, its bound as far below). Start
# (position, velocity, acceleration) [rad, rad/s, rad/s^2], target [rad], head checks at most.
REPLAN_LIMITS = Limits(
    torque=(5.0, 5.0), velocity=(2.0, 2.0), acceleration=(20.0, 20.0), jerk=(400.0, 400.0)
)
RECORDED = {
    "bound lands close": (
        StartState((1.122211371473488, 0.7289432397745514),
                   (0.5862989943982289, -0.4449709391922189), (0.0, 20.0)),
        (0.036884734891665744, 0.13880124423697918), 3,
    ),
    "bounds stall": (
        StartState((1.1422846365023156, 1.1112639660607015),
                   (0.7734739342304312, -0.570424440186879),
                   (3.8870690010704734, -5.2891318688720395)),
        (0.1265413219302127, -0.052633591690982945), 8,
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(RECORDED))
def test_recorded_replans_spend_few_head_checks(case: str, monkeypatch: pytest.MonkeyPatch) -> None:
    start, target, most = RECORDED[case]
    scales: list[float] = []  # of each head check
    checked = head_search._checked_head

    def counted(*args: Any) -> Any:
        scales.append(args[4])
        return checked(*args)

    monkeypatch.setattr(head_search, "_checked_head", counted)
    targets = np.array([target])
    request = PlanInput(
        targets, REPLAN_LIMITS, method="ruckig", start=start, sample_period=0.01
    )  # the loop's period
    trajectory = plan(request)
    assert_from_start(trajectory, start, targets)
    assert trajectory.stats["head_jerk"] == "unscaled"
    assert len(scales) <= most
    if case == "bounds stall":  # HEAD_STALL bound-guided steps, then a HEAD_STEP
        stall = head_search.HEAD_STALL
        assert all(0.99 < b / a < 1.0 for a, b in itertools.pairwise(scales[:stall]))
        assert scales[stall] == pytest.approx(head_search.HEAD_STEP * scales[stall - 1])


BOUNDS = {  # a failing stand-in head's bound at scale h; its heads pass at 0.93 or below
    "receding": lambda h: 0.99 * h,  # as far below at every scale: the steps stall
    "converging": lambda h: 0.5 * (h + 0.93),  # half the gap to 0.93 a step
    "none": lambda h: None,  # no bound: HEAD_STEPs
}


@pytest.mark.parametrize("bounds", sorted(BOUNDS))
def test_the_head_search_follows_converging_bounds_and_steps_past_stalled_ones(
    bounds: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The search's logic on stand-in heads (BOUNDS): bounds that recede with the scale are
    followed until HEAD_STALL failing heads have given them, then a HEAD_STEP is taken;
    converging ones are followed to the passing scale; without bounds the scale goes down by
    HEAD_STEPs; a passing scale is refined towards the failing one above while that is more
    than HEAD_REFINE_GAP above it, at most HEAD_REFINE times."""
    passes_at, bound = 0.93, BOUNDS[bounds]
    scales: list[float] = []

    def stand_in(*args: Any) -> tuple[Any, float | None]:
        h, failures = args[4], args[6]
        scales.append(h)
        if h <= passes_at:
            return ("head", None), None
        failures.append("fails")
        return None, bound(h)

    def assembled(*args: Any) -> Planned:
        stand_in_trajectory: Any = SimpleNamespace(stats={})
        return Planned(stand_in_trajectory, args[4], 0)

    monkeypatch.setattr(head_search, "_checked_head", stand_in)
    monkeypatch.setattr(head_search, "_assembled", assembled)
    unused: Any = None
    planned = head_search._head_search(
        unused, unused, unused, unused, Deadline(60.0), "x", unused, False
    )
    assert planned.trajectory.stats["head_tries"] == len(scales)
    ratios = [b / a for a, b in itertools.pairwise(scales)]
    stall, step, rtol = head_search.HEAD_STALL, head_search.HEAD_STEP, head_search.HEAD_RTOL
    if bounds == "receding":
        guided = 0.99 * (1.0 - rtol)
        assert ratios[: stall - 1] == pytest.approx([guided] * (stall - 1))
        assert ratios[stall - 1] == pytest.approx(step)
    elif bounds == "converging":
        assert min(ratios) > step
    else:
        assert ratios[0] == pytest.approx(step)
    first_pass = next(i for i, h in enumerate(scales) if h <= passes_at)
    refined = len(scales) - 1 - first_pass
    above = min(h for h in scales if h > passes_at)
    assert planned.scale <= passes_at < above
    gap_left = above > planned.scale * (1.0 + head_search.HEAD_REFINE_GAP)
    assert refined == head_search.HEAD_REFINE if gap_left else refined <= head_search.HEAD_REFINE


def test_ruckig_from_a_moving_start_takes_only_the_waypoints_of_a_path() -> None:
    """ruckig plans in actuator space: its problem's path starts at the start pose and is the
    natural spline, none of the splines that leave a moving start (those are toppra's)."""
    plan_from = source(EQ29_WAYPOINTS, LIMITS)
    start = state_at(plan_from, 0.4 * plan_from.duration)
    request = PlanInput(EQ29_WAYPOINTS[1:], LIMITS, method="ruckig", start=start)
    path_limits = replace(LIMITS, jerk=None)
    theirs = PlanProblem.of(replace(request, method="toppra", limits=path_limits))
    ours = PlanProblem.of(request)
    assert ours.platform is not None
    np.testing.assert_array_equal(ours.geometry.waypoints[0], ours.platform.phi)
    np.testing.assert_array_equal(ours.geometry.waypoints, theirs.geometry.waypoints)
    first = ours.geometry.pieces[0]
    assert np.abs(first.spline(0.0, 2)).max() < 1e-12  # natural at the start
    assert np.abs(theirs.geometry.pieces[0].spline(0.0, 1) - first.spline(0.0, 1)).max() > 1e-3


@pytest.mark.parametrize("braking", [False, True])
def test_the_compiled_phases_are_the_numpy_ones_bit_for_bit(braking: bool) -> None:
    """A chain's actuator states from the compiled loop (``ruckig.phase_kernel``) and from
    numpy, at every knot from both sides, every segment start, times past both ends and seeded
    random ones; a braking start's chain has the brake pre-trajectory's phases too."""
    start = other_start((4.2, 0.5) if braking else (1.0, -0.5), (0.0, 0.0))
    motion = replanned(OTHER_TARGETS, OTHER_LIMITS, start, OTHER).motion
    assert isinstance(motion, ActuatorMotion)
    assert (motion._phases[0].shape[2] == 10) == braking  # the brake's 2 phases before the 7
    rng = np.random.default_rng(3)
    t = np.concatenate(
        [motion.knots(), motion.starts, [-1.0, 1e9], rng.uniform(0, motion.duration, 300)]
    )
    for left in (False, True):
        compiled = motion.actuator_state(t, left)
        with pytest.MonkeyPatch.context() as patch:
            patch.setenv(NO_JIT, "1")
            reference = motion.actuator_state(t, left)
        for got, want in zip(compiled, reference, strict=True):
            np.testing.assert_array_equal(got, want)
