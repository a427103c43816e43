"""planner.mujoco.actuators: a plan's drive, torque limit and torque-speed envelope as MuJoCo
options, and the saturation of a run (no MuJoCo needed)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planner.model.drive import Drive
from planner.mujoco.actuators import force_range, plan_options, saturation
from planner.mujoco.mjcf import MjcfOptions
from planner.problem import PlanInput
from planner.torque_speed import torque_speed
from planner.trajectory import Limits

CURVE = [[0.0, 6.0], [2.0, 6.0], [4.0, 2.0]]  # [rad/s, N m]: flat, then falling to 2 N m
ENVELOPE = torque_speed(CURVE)


def test_the_plan_input_gives_the_drive_and_the_force_range() -> None:
    drive = Drive(inertia=(0.01, 0.02), viscous=0.1, coulomb=(0.2, 0.1))
    waypoints = np.radians([[5.0, -5.0], [-5.0, 5.0]])
    inp = PlanInput(waypoints, Limits((4.0, 7.0), (2.0, 2.0)), drive=drive)
    options = plan_options(inp, MjcfOptions(timestep=5e-4))
    assert options.drive == drive and options.force_range == (4.0, 7.0)
    assert options.timestep == 5e-4  # the rest of the options kept
    # the envelope's peak lowers the range where it is below the limit
    limits = Limits((4.0, 7.0), (2.0, 2.0), torque_speed=ENVELOPE)
    assert plan_options(PlanInput(waypoints, limits)).force_range == (4.0, 6.0)
    assert force_range((4.0, 7.0)) == (4.0, 7.0)


def test_saturation_counts_the_steps_beyond_the_range_and_the_envelope() -> None:
    options = MjcfOptions(force_range=(5.0, 6.0))
    torque = np.array([[4.0, -6.0], [-5.5, 1.0], [4.5, 5.0], [0.0, 0.0], [0.5, 0.0]])
    theta_dot = np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 3.5], [4.0, 4.0], [4.5, 0.0]])
    sat = saturation(torque, theta_dot, options)
    assert sat.steps == (1, 0) and sat.count == 1
    assert sat.max_ratio == pytest.approx((1.1, 1.0))
    # the envelope at 3 rad/s allows 4 N m, at 3.5 rad/s 3 N m, and nothing beyond 4 rad/s
    sat = saturation(torque, theta_dot, options, ENVELOPE)
    assert sat.steps == (3, 1)
    assert sat.max_ratio[1] == pytest.approx(5.0 / 3.0) and sat.max_ratio[0] == np.inf
    assert saturation(torque, theta_dot, MjcfOptions()).count == 0  # unlimited


@given(st.floats(0.0, 4.0), st.floats(0.1, 10.0))
def test_a_torque_at_the_envelope_never_saturates(speed: float, scale: float) -> None:
    envelope = torque_speed([[s, t * scale] for s, t in CURVE])
    allowed = float(envelope.torque_at(np.array([[speed, speed]]))[0, 0])
    torque = np.array([[allowed, -allowed]])
    sat = saturation(torque, np.array([[speed, -speed]]), MjcfOptions(), envelope)
    assert sat.count == 0 and sat.max_ratio == pytest.approx((1.0, 1.0), rel=1e-15)
