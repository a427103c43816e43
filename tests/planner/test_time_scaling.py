"""planner.time_scaling: a trajectory played slower keeps its path and its limits, and
``end_on_grid`` puts a plan's last sample on the grid of its sample period."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import InvalidInput, Limits, Mechanism, PlanInput, plan
from planner.sampling import grid_time
from planner.start import StartState
from planner.time_scaling import JerkTimeScaled, TimeScaled, slowed
from planner.trajectory import LIMIT_TOLERANCE

DEG = math.pi / 180.0
EQ29 = np.radians([[10.0, -10.0], [-10.0, 10.0]])
PAPER = Limits(torque=(2.5, 2.5), velocity=(2.0, 2.0))
JERK = Limits(torque=(50, 50), velocity=(1.5, 1.5), acceleration=(10, 10), jerk=(100, 100))
NEWCOMER = Mechanism(alpha1=35 * DEG, alpha2=40 * DEG, beta=45 * DEG)
PERIOD = 0.002  # [s] a 500 Hz controller


def test_a_slowed_trajectory_is_the_same_path_slower() -> None:
    trajectory = plan(PlanInput(EQ29, PAPER))
    k = 1.7
    slow = slowed(trajectory, k * trajectory.duration)
    assert isinstance(slow.motion, TimeScaled) and slow.stats["end_on_grid"] == pytest.approx(k)
    t = np.linspace(0.0, trajectory.duration, 57)
    fast, late = trajectory.at(t), slow.at(k * t)
    np.testing.assert_allclose(late.phi, fast.phi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(late.theta_dot, fast.theta_dot / k, rtol=0, atol=1e-12)
    np.testing.assert_allclose(late.theta_ddot, fast.theta_ddot / k**2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(slow.waypoint_times, trajectory.waypoint_times * k)
    check = slow.verify(PAPER)
    assert check.ok and max(check.max_velocity_ratio) <= 1.0 / k + 1e-9


@pytest.mark.parametrize(
    ("method", "limits", "path"),
    [("toppra", PAPER, "spline"), ("socp", PAPER, "linear"), ("ruckig", JERK, "spline")],
)
def test_end_on_grid_puts_the_last_sample_on_the_grid(
    method: str, limits: Limits, path: str
) -> None:
    waypoints = np.radians([[10.0, -10.0], [0.0, 5.0], [-10.0, 10.0]])
    free = plan(PlanInput(waypoints, limits, method=method, path=path, sample_period=PERIOD))
    ended = plan(
        PlanInput(
            waypoints, limits, method=method, path=path, sample_period=PERIOD, end_on_grid=True
        )
    )
    count = round(ended.duration / PERIOD)
    assert ended.duration == grid_time(count, PERIOD)  # exactly k x period, as sampled
    assert free.duration <= ended.duration < free.duration * (1 + 1e-6) + PERIOD
    assert ended.stats["end_on_grid"] >= 1.0 - 1e-9
    assert ended.samples is not None and ended.verification is not None
    times = ended.samples.time
    np.testing.assert_array_equal(times, [grid_time(k, PERIOD) for k in range(count + 1)])
    assert ended.verification.ok
    ratios = [*ended.verification.max_torque_ratio, *ended.verification.max_velocity_ratio]
    assert max(ratios) <= 1.0 + LIMIT_TOLERANCE
    if method == "ruckig":
        assert isinstance(ended.motion, JerkTimeScaled)
        assert ended.verification.max_jerk_ratio is not None


def test_end_on_grid_for_another_mechanism() -> None:
    request = PlanInput(
        np.radians([[15.0, -10.0], [-5.0, 20.0]]),
        PAPER,
        mech=NEWCOMER,
        sample_period=PERIOD,
        end_on_grid=True,
    )
    trajectory = plan(request)
    assert trajectory.duration == grid_time(round(trajectory.duration / PERIOD), PERIOD)
    assert trajectory.verification is not None and trajectory.verification.ok


def test_end_on_grid_is_refused_where_a_slow_down_changes_the_motion() -> None:
    with pytest.raises(InvalidInput, match="sample_period") as info:
        PlanInput(EQ29, PAPER, end_on_grid=True)
    assert info.value.field == "end_on_grid"
    moving = StartState(position=(1.26, 1.33), velocity=(0.3, -0.2))
    for options in (
        {"start": moving},
        {"start_speed": 0.1},
        {"end_speed": 0.1},
    ):
        with pytest.raises(InvalidInput) as info:
            PlanInput(EQ29, PAPER, sample_period=PERIOD, end_on_grid=True, **options)  # type: ignore[arg-type]
        assert info.value.field == "end_on_grid", options
    with pytest.raises(InvalidInput) as info:
        PlanInput(EQ29, PAPER, sample_period=PERIOD, end_on_grid="yes")  # type: ignore[arg-type]
    assert info.value.field == "end_on_grid"
    at_rest = StartState(position=(1.26, 1.33))
    PlanInput(EQ29[1:], PAPER, sample_period=PERIOD, end_on_grid=True, start=at_rest)
