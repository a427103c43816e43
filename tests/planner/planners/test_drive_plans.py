"""Every method with a drive: the returned torque is the actuators' own, and the limits hold."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import InvalidInput
from planner.model.drive import NO_DRIVE, Drive
from planner.model.dynamics import actuator_torque
from planner.paper_motions import EQ29_WAYPOINTS
from planner.planning import plan
from planner.problem import PlanInput
from planner.trajectory import LIMIT_TOLERANCE, Limits, Trajectory

LIMITS = Limits(torque=(2.5, 2.5), velocity=(2.0, 2.0))
JERK_LIMITS = Limits(
    torque=(2.5, 2.5), velocity=(2.0, 2.0), acceleration=(20.0, 20.0), jerk=(200.0, 200.0)
)
LIMITS_OF = {"toppra": LIMITS, "socp": LIMITS, "collocation": LIMITS, "ruckig": JERK_LIMITS}
DRIVE = Drive(inertia=(0.01, 0.02), viscous=(0.1, 0.1), coulomb=(0.1, 0.05))
PERIOD = 0.002  # [s]


@functools.cache
def planned(method: str, drive: Drive = DRIVE) -> Trajectory:
    return plan(
        PlanInput(
            EQ29_WAYPOINTS, LIMITS_OF[method], method=method, drive=drive, sample_period=PERIOD
        )
    )


@pytest.mark.parametrize("method", ["toppra", "socp", "collocation", "ruckig"])
def test_returned_torque_is_the_mechanism_s_plus_the_drive_s(method: str) -> None:
    trajectory = planned(method)
    s = trajectory.samples
    assert s is not None and trajectory.verification is not None
    mechanism = actuator_torque(s.phi, s.phi_dot, s.phi_ddot, trajectory.model)
    inertia, viscous, coulomb = (
        np.asarray(x) for x in (DRIVE.inertia, DRIVE.viscous, DRIVE.coulomb)
    )
    drive = inertia * s.theta_ddot + viscous * s.theta_dot + coulomb * np.sign(s.theta_dot)
    np.testing.assert_allclose(s.torque, mechanism + drive, rtol=1e-12, atol=1e-12)
    assert np.abs(drive).max() > 0.1  # the drive's share is not negligible here
    # every limit holds on the samples and on the dense check
    bound = 1 + LIMIT_TOLERANCE
    assert np.all(np.abs(s.torque) <= np.asarray(LIMITS.torque) * bound)
    assert np.all(np.abs(s.theta_dot) <= np.asarray(LIMITS.velocity) * bound)
    assert trajectory.verification.ok
    assert max(trajectory.verification.max_torque_ratio) <= bound
    # the drive costs time: the same method without one is faster
    assert trajectory.duration > planned(method, NO_DRIVE).duration * 1.01


@pytest.mark.parametrize("method", ["toppra", "ruckig"])
def test_a_drive_of_zero_terms_is_the_plan_without_one(method: str) -> None:
    zero = planned(method, Drive((0.0, 0.0), (0.0, 0.0), (0.0, 0.0)))
    none = planned(method, NO_DRIVE)
    assert zero.duration == none.duration
    assert zero.samples is not None and none.samples is not None
    np.testing.assert_array_equal(zero.samples.torque, none.samples.torque)


def test_collocation_with_zero_drive_parameters_is_the_plan_without_one() -> None:
    """The collocation NLP always carries the drive's terms as parameters: at 0 they vanish."""
    zero = planned("collocation", Drive((0.0, 0.0), (0.0, 0.0), (0.0, 0.0)))
    assert zero.duration == pytest.approx(planned("collocation", NO_DRIVE).duration, rel=1e-9)


def test_path_methods_agree_with_a_drive() -> None:
    """toppra and socp impose the same rows, the viscous term bounded alike."""
    assert planned("socp").duration == pytest.approx(planned("toppra").duration, rel=1e-3)
    # the free-shape collocation is no slower than the path methods
    assert planned("collocation").duration <= planned("toppra").duration * (1 + 1e-3)


def test_coulomb_friction_at_the_torque_limit_is_refused() -> None:
    with pytest.raises(InvalidInput) as raised:
        PlanInput(EQ29_WAYPOINTS, LIMITS, drive=Drive(coulomb=(0.1, 2.5)))
    assert raised.value.field == "drive.coulomb" and raised.value.index == 1
    assert "drive.coulomb[1] (actuator 2) = 2.5 N m" in raised.value.message
    assert math.isfinite(planned("toppra").duration)


@settings(max_examples=12, deadline=None)
@given(
    st.sampled_from(["toppra", "ruckig"]),
    st.tuples(st.floats(0.0, 0.05), st.floats(0.0, 0.05)),
    st.tuples(st.floats(0.0, 0.5), st.floats(0.0, 0.5)),
    st.tuples(st.floats(0.0, 0.5), st.floats(0.0, 0.5)),
)
def test_any_drive_keeps_every_limit(
    method: str,
    inertia: tuple[float, float],
    viscous: tuple[float, float],
    coulomb: tuple[float, float],
) -> None:
    drive = Drive(inertia, viscous, coulomb)
    trajectory = planned(method, drive)
    assert trajectory.verification is not None and trajectory.verification.ok
    s = trajectory.samples
    assert s is not None
    dense = trajectory.at(np.linspace(0.0, trajectory.duration, 4001))
    for sample in (s, dense):
        assert np.all(np.abs(sample.torque) <= np.asarray(LIMITS.torque) * (1 + LIMIT_TOLERANCE))
    assert trajectory.duration >= planned(method, NO_DRIVE).duration * (1 - 1e-9)
