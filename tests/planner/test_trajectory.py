"""Exact evaluation of a timed path, the Trajectory type, resampling and verification."""

from __future__ import annotations

import numpy as np
import pytest

from planner import InvalidInput, SolverFailed, actuator_torque
from planner.model.mechanism import TABLE1
from planner.paper_motions import EQ29_WAYPOINTS
from planner.path import make_path
from planner.path_timing import PathTiming
from planner.trajectory import (
    LIMIT_TOLERANCE,
    Limits,
    MotionSequence,
    Trajectory,
    evaluation_times,
)


def timing() -> PathTiming:
    piece = make_path(np.radians([[0, 0], [8, 4], [12, -6]])).pieces[0]
    grid = np.linspace(0, piece.length, 41)
    # a rest-to-rest speed profile: x = s_dot^2 rises then falls
    x = 0.4 * np.sin(np.pi * grid / piece.length) ** 2
    return PathTiming(piece, grid, x)


def test_path_state_is_constant_acceleration_per_interval() -> None:
    tm = timing()
    t = np.linspace(0, tm.duration, 5001)
    s, s_dot, s_ddot = tm.path_state(t)
    # x = s_dot^2 is linear in s inside each interval, and matches the grid values at knots
    np.testing.assert_allclose(np.interp(s, tm.grid, tm.x), s_dot**2, atol=1e-12)
    dt = 1e-7
    for k in range(0, len(t) - 1, 250):
        tk = np.array([t[k] + 2 * dt])
        ahead, behind = tm.path_state(tk + dt)[0], tm.path_state(tk - dt)[0]
        np.testing.assert_allclose((ahead - behind) / (2 * dt), tm.path_state(tk)[1], atol=1e-7)
    np.testing.assert_allclose(tm.path_state(tm.times)[0], tm.grid, atol=1e-12)
    assert s_ddot.shape == t.shape


def test_time_at_inverts_path_state() -> None:
    tm = timing()
    t = np.linspace(0, tm.duration, 333)
    s, _, _ = tm.path_state(t)
    np.testing.assert_allclose(tm.time_at(s), t, atol=1e-9)


def test_platform_state_matches_finite_differences_in_time() -> None:
    tm = timing()
    t = 0.5 * (tm.times[:-1] + tm.times[1:])  # mid-interval: the acceleration jumps at knots
    dt = 1e-6
    _, phi_dot, phi_ddot = tm.platform_state(t)
    ahead, behind = tm.platform_state(t + dt), tm.platform_state(t - dt)
    np.testing.assert_allclose((ahead[0] - behind[0]) / (2 * dt), phi_dot, atol=1e-7)
    np.testing.assert_allclose((ahead[1] - behind[1]) / (2 * dt), phi_ddot, atol=1e-5)


def make_trajectory(motion: object) -> Trajectory:
    return Trajectory(
        motion=motion,
        method="test",
        objective="time",
        model="rigid_body",
        waypoint_times=np.zeros(1),
    )  # type: ignore[arg-type]


def test_trajectory_sample_is_the_model_applied_to_the_motion() -> None:
    tm = timing()
    trajectory = make_trajectory(tm)
    sample = trajectory.at(np.linspace(0, tm.duration, 50))
    phi, phi_dot, phi_ddot = tm.platform_state(sample.time)
    np.testing.assert_array_equal(sample.phi, phi)
    np.testing.assert_allclose(
        sample.torque, actuator_torque(phi, phi_dot, phi_ddot, "rigid_body", TABLE1), atol=1e-12
    )
    assert np.abs(sample.theta_dot[[0, -1]]).max() < 1e-12  # rest to rest


@pytest.mark.parametrize("period", [0.001, 0.0137, 0.5])
def test_resample_includes_both_ends(period: float) -> None:
    trajectory = make_trajectory(timing())
    sample = trajectory.resample(period)
    assert sample.time[0] == 0.0
    assert sample.time[-1] == pytest.approx(trajectory.duration, abs=1e-12)
    assert (
        np.diff(sample.time)[:-1] == pytest.approx(period, abs=1e-12)
        if len(sample.time) > 2
        else True
    )
    assert np.diff(sample.time).max() <= period + 1e-12


def test_resample_rejects_a_bad_period() -> None:
    with pytest.raises(InvalidInput):
        make_trajectory(timing()).resample(0.0)


def dense_peaks(trajectory: Trajectory, count: int = 400_001) -> tuple[np.ndarray, np.ndarray]:
    """Largest |torque| and |theta_dot| (2,) on ``count`` equally spaced times and every knot,
    both one-sided values: an independent reference ~400 times denser than verify's grid."""
    uniform = np.linspace(0, trajectory.duration, count)
    t = np.unique(np.concatenate([uniform, trajectory.motion.knots()]))
    right, left = trajectory.at(t), trajectory.at(t, left=True)
    tau = np.maximum(np.abs(right.torque), np.abs(left.torque)).max(axis=0)
    return tau, np.abs(right.theta_dot).max(axis=0)


def test_verify_reports_the_largest_ratio_and_fails_beyond_the_limit() -> None:
    trajectory = make_trajectory(timing())
    t = trajectory.dense_times()
    assert np.diff(t).max() <= 1e-3
    assert np.isin(trajectory.motion.knots(), t).all()
    ends, is_knot = trajectory.check_times()
    assert np.diff(evaluation_times(ends)).max() <= 1e-3 * (1 + 1e-12)  # verify's own times
    assert np.isin(trajectory.motion.knots(), ends[is_knot]).all()
    peak_tau, peak_vel = dense_peaks(trajectory)
    check = trajectory.verify(Limits(tuple(peak_tau), tuple(peak_vel)))  # type: ignore[arg-type]
    # at a limit, the true peaks, found between check points, to far better than the 1e-6
    # tolerance
    np.testing.assert_allclose(check.max_torque_ratio, 1.0, rtol=1e-9)
    np.testing.assert_allclose(check.max_velocity_ratio, 1.0, rtol=1e-9)
    assert check.ok
    # far below a limit, the largest value evaluated: within the 1 kHz samples' curvature error
    # of the peak, and never above it (every ratio reported is a value of the trajectory)
    far = trajectory.verify(Limits(tuple(2 * peak_tau), tuple(2 * peak_vel)))  # type: ignore[arg-type]
    for ratio in (far.max_torque_ratio, far.max_velocity_ratio):
        np.testing.assert_allclose(ratio, 0.5, rtol=1e-4)
        assert max(ratio) <= 0.5 * (1 + 1e-12)
    low = trajectory.verify(Limits(tuple(0.9 * peak_tau), tuple(2 * peak_vel)))  # type: ignore[arg-type]
    assert not low.ok
    assert min(low.max_torque_ratio) > 1.1


def test_verify_finds_a_peak_between_its_samples() -> None:
    # the samples alone (knots and the 1 kHz grid) miss the true velocity peak by 3e-6,
    # beyond LIMIT_TOLERANCE: a limit set at the sampled peak must fail
    trajectory = make_trajectory(timing())
    t = trajectory.dense_times()
    sampled_vel = np.abs(trajectory.at(t).theta_dot).max(axis=0)
    peak_tau, peak_vel = dense_peaks(trajectory)
    assert (peak_vel / sampled_vel - 1).max() > 2 * LIMIT_TOLERANCE
    check = trajectory.verify(Limits(tuple(2 * peak_tau), tuple(sampled_vel)))  # type: ignore[arg-type]
    assert not check.ok
    np.testing.assert_allclose(check.max_velocity_ratio, peak_vel / sampled_vel, rtol=1e-9)


def test_verify_covers_the_times_it_is_given() -> None:
    trajectory = make_trajectory(timing())
    extra = np.linspace(0, trajectory.duration, 7)[1:-1] + 1.234e-4
    peak_tau, peak_vel = dense_peaks(trajectory)
    limits = Limits(tuple(2 * peak_tau), tuple(2 * peak_vel))  # type: ignore[arg-type]
    plain, more = trajectory.verify(limits), trajectory.verify(limits, include=extra)
    assert more.samples > plain.samples
    np.testing.assert_allclose(more.max_torque_ratio, plain.max_torque_ratio, rtol=1e-9)


def test_a_sequence_plays_its_parts_in_turn() -> None:
    path = make_path(np.radians([[0, 0], [10, 0], [10, 10]]), "linear")
    parts = tuple(
        PathTiming(p, np.linspace(0, p.length, 11), 0.3 * np.sin(np.linspace(0, np.pi, 11)) ** 2)
        for p in path.pieces
    )
    seq = MotionSequence(parts)
    assert seq.duration == pytest.approx(parts[0].duration + parts[1].duration)
    phi, phi_dot, _ = seq.platform_state(np.array([0.0, parts[0].duration, seq.duration]))
    np.testing.assert_allclose(phi, np.radians([[0, 0], [10, 0], [10, 10]]), atol=1e-12)
    np.testing.assert_allclose(phi_dot, 0.0, atol=1e-12)
    assert len(seq.knots()) == 21


def test_effort_integrates_torque_squared() -> None:
    trajectory = make_trajectory(timing())
    t = np.linspace(0, trajectory.duration, 200_001)
    reference = np.trapezoid(np.sum(trajectory.at(t).torque ** 2, axis=1), t)
    assert trajectory.effort() == pytest.approx(reference, rel=1e-5)


def test_limits_are_validated() -> None:
    with pytest.raises(InvalidInput, match=r"limits\.torque"):
        Limits((0.0, 1.0), (1.0, 1.0))
    with pytest.raises(InvalidInput, match=r"limits\.acceleration"):
        Limits((1.0, 1.0), (1.0, 1.0), (np.inf, 1.0))
    assert EQ29_WAYPOINTS.shape == (2, 2)


def test_a_sequence_takes_each_one_sided_value_from_the_part_on_that_side() -> None:
    """At a part's start (a linear path leaving a waypoint) the value from the right is that
    part's first, from the left the previous part's last: they differ, the platform having
    stopped with one acceleration and started with another (on this request socp's torque is
    1 + 1.6e-6 x its limit just after a waypoint: a dense check that took the previous part's
    value there would not see it)."""
    from planner.planning import plan
    from planner.problem import PlanInput

    waypoints = np.radians([[-3.61, -5.221], [-10.112, -4.538], [1.596, -11.787], [-5.952, -9.63]])
    trajectory = plan(PlanInput(waypoints, Limits((2.5, 2.5), (2.0, 2.0)), path="linear"))
    motion = trajectory.motion
    assert isinstance(motion, MotionSequence) and len(motion.parts) >= 3
    for k in range(1, len(motion.parts)):
        t = motion.starts[k : k + 1]
        before, after = motion.parts[k - 1], motion.parts[k]
        for left, part, local in ((True, before, before.duration), (False, after, 0.0)):
            mine = motion.platform_state(t, left)
            theirs = part.platform_state(np.array([local]), left)
            for a, b in zip(mine, theirs, strict=True):
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
        right, from_left = trajectory.at(t), trajectory.at(t, left=True)
        assert np.abs(right.phi_ddot - from_left.phi_ddot).max() > 1e-3


@pytest.mark.parametrize("at", [0, 4, 9])
def test_a_timing_at_rest_on_both_ends_of_an_interval_is_a_solver_failure(at: int) -> None:
    """Speeds at 0 on both ends of an interval (a solver's, to its tolerance) would never leave
    it: an infinite duration. PathTiming refuses it as SolverFailed naming the interval."""
    piece = make_path(EQ29_WAYPOINTS, "linear").pieces[0]
    grid = np.linspace(0.0, piece.length, 11)
    x = np.full(11, 0.5)
    x[at : at + 2] = [0.0, -1e-12]  # below 0 by rounding: 0
    with pytest.raises(SolverFailed, match=f"interval {at} "):
        PathTiming(piece, grid, x)
    x[at + 1] = 1e-12
    assert np.isfinite(PathTiming(piece, grid, x).duration)
