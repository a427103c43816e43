"""planner.mujoco.actuators: a plan's drive and torque limit as MuJoCo options, the torque-speed
envelope and the saturation of a run (no MuJoCo needed)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planner import InvalidInput
from planner.model.drive import Drive
from planner.mujoco.actuators import (
    envelope_torque,
    force_range,
    plan_options,
    saturation,
    validate_envelope,
)
from planner.mujoco.mjcf import MjcfOptions
from planner.problem import PlanInput
from planner.trajectory import Limits

ENVELOPE = [(0.0, 6.0), (2.0, 6.0), (4.0, 2.0)]  # [rad/s, N m]: flat, then falling to 2 N m


def test_the_plan_input_gives_the_drive_and_the_force_range() -> None:
    drive = Drive(inertia=(0.01, 0.02), viscous=0.1, coulomb=(0.2, 0.1))
    inp = PlanInput(
        np.radians([[5.0, -5.0], [-5.0, 5.0]]), Limits((4.0, 7.0), (2.0, 2.0)), drive=drive
    )
    options = plan_options(inp, options=MjcfOptions(timestep=5e-4))
    assert options.drive == drive and options.force_range == (4.0, 7.0)
    assert options.timestep == 5e-4  # the rest of the options kept
    # an envelope's peak lowers the range where it is below the limit
    assert plan_options(inp, ENVELOPE).force_range == (4.0, 6.0)
    assert force_range((4.0, 7.0)) == (4.0, 7.0)


@pytest.mark.parametrize(
    ("speed", "torque"),
    [(0.0, 6.0), (1.0, 6.0), (-2.0, 6.0), (3.0, 4.0), (-3.5, 3.0), (4.0, 2.0), (9.0, 2.0)],
)
def test_the_envelope_is_piecewise_linear_in_the_speed_held_beyond_its_end(
    speed: float, torque: float
) -> None:
    assert float(envelope_torque(ENVELOPE, np.array(speed))) == pytest.approx(torque, rel=1e-15)


@pytest.mark.parametrize(
    ("envelope", "index"),
    [
        ([(0.5, 6.0), (2.0, 3.0)], 0),  # does not start at speed 0
        ([(0.0, 6.0), (2.0, 3.0), (2.0, 2.0)], 2),  # speeds not increasing
        ([(0.0, 6.0), (2.0, 0.0)], 1),  # no torque
        ([(0.0, 6.0), (float("nan"), 3.0)], 1),
    ],
)
def test_a_bad_envelope_names_its_point(envelope: list[tuple[float, float]], index: int) -> None:
    with pytest.raises(InvalidInput) as info:
        validate_envelope(envelope)
    assert info.value.field == "envelope" and info.value.index == index


def test_saturation_counts_the_steps_beyond_the_range_and_the_envelope() -> None:
    options = MjcfOptions(force_range=(5.0, 6.0))
    torque = np.array([[4.0, -6.0], [-5.5, 1.0], [4.5, 5.0], [0.0, 0.0]])
    theta_dot = np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 3.5], [4.0, 4.0]])
    sat = saturation(torque, theta_dot, options)
    assert sat.steps == (1, 0) and sat.count == 1
    assert sat.max_ratio == pytest.approx((1.1, 1.0))
    # the envelope at 3 rad/s allows 4 N m, at 3.5 rad/s 3 N m
    sat = saturation(torque, theta_dot, options, ENVELOPE)
    assert sat.steps == (2, 1)
    assert sat.max_ratio == pytest.approx((4.5 / 4.0, 5.0 / 3.0))
    assert saturation(torque, theta_dot, MjcfOptions()).count == 0  # unlimited


@given(st.floats(0.0, 10.0), st.floats(0.1, 10.0))
def test_a_torque_at_the_envelope_never_saturates(speed: float, scale: float) -> None:
    envelope = [(0.0, 6.0 * scale), (2.0, 6.0 * scale), (4.0, 2.0 * scale)]
    allowed = float(envelope_torque(envelope, np.array(speed)))
    torque = np.array([[allowed, -allowed]])
    sat = saturation(torque, np.array([[speed, -speed]]), MjcfOptions(), envelope)
    assert sat.count == 0 and sat.max_ratio == pytest.approx((1.0, 1.0), rel=1e-15)
