"""The drive's terms: validation, the torque, and the path coefficients that carry them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner import InvalidInput
from planner.model.drive import NO_DRIVE, Drive
from planner.model.dynamics import actuator_torque
from planner.model.kinematics import inverse_kinematics
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1
from planner.paper_motions import EQ30_WAYPOINTS
from planner.path import ActuatorPath, make_path
from planner.planners.path_problem import GridData, grid_data
from planner.trajectory import Limits
from tests.helpers.finite_differences import derivative

DRIVE = Drive(inertia=(2e-3, 1e-3), viscous=(0.05, 0.1), coulomb=(0.04, 0.02))


def test_a_number_is_both_actuators_and_zero_is_no_drive() -> None:
    drive = Drive(inertia=1e-3, viscous=0, coulomb=(0.1, 0.2))  # type: ignore[arg-type]
    assert drive.inertia == (1e-3, 1e-3) and drive.viscous == (0.0, 0.0)
    assert drive.coulomb == (0.1, 0.2) and not drive.is_zero
    assert Drive((0, 0), (0, 0), (0, 0)).is_zero and NO_DRIVE.is_zero


@pytest.mark.parametrize(
    ("kwargs", "field", "index"),
    [
        ({"inertia": (1e-3, -1e-3)}, "drive.inertia", 1),
        ({"viscous": (math.nan, 0.0)}, "drive.viscous", 0),
        ({"coulomb": (0.0, math.inf)}, "drive.coulomb", 1),
        ({"coulomb": (True, 0.0)}, "drive.coulomb", 0),
        ({"inertia": (1.0, 2.0, 3.0)}, "drive.inertia", None),
    ],
)
def test_bad_terms_name_the_field_and_actuator(
    kwargs: dict[str, object], field: str, index: int | None
) -> None:
    with pytest.raises(InvalidInput) as raised:
        Drive(**kwargs)  # type: ignore[arg-type]
    assert raised.value.field == field and raised.value.index == index
    if index is not None:
        assert f"{field}[{index}] (actuator {index + 1})" in raised.value.message


def test_torque_is_inertia_viscous_and_coulomb_with_no_friction_at_rest() -> None:
    theta_dot = np.array([[1.5, -2.0], [0.0, 0.0], [-0.5, 0.0]])
    theta_ddot = np.array([[10.0, 20.0], [-4.0, 3.0], [0.0, 0.0]])
    expected = np.array(
        [
            [2e-3 * 10 + 0.05 * 1.5 + 0.04, 1e-3 * 20 - 0.1 * 2.0 - 0.02],
            [2e-3 * -4, 1e-3 * 3],
            [-0.05 * 0.5 - 0.04, 0.0],
        ]
    )
    np.testing.assert_allclose(DRIVE.torque(theta_dot, theta_ddot), expected, rtol=1e-15)


PIECE = make_path(EQ30_WAYPOINTS, "spline").pieces[0]
APATH = ActuatorPath(PIECE, TABLE1, DEFAULT_WORKING_MODE, "rigid_body", True, DRIVE)
BARE = ActuatorPath(PIECE, TABLE1, DEFAULT_WORKING_MODE, "rigid_body", True)


@settings(max_examples=30, deadline=None)
@given(
    st.floats(0.02, 0.98),
    st.floats(0.05, 3.0),
    st.floats(-20.0, 20.0),
)
def test_path_coefficients_match_finite_differences_of_the_motion(
    where: float, s_dot: float, s_ddot: float
) -> None:
    """``tau = A u + B x + C + D s_dot`` against the torque of the motion s(t) = s0 + s_dot t +
    s_ddot t^2 / 2, its actuator rates from finite differences of the inverse kinematics."""
    s0 = where * PIECE.length
    coeff, dtheta, _, d = APATH.coefficients(np.array([s0]))
    path_tau = coeff.a * s_ddot + coeff.b * s_dot**2 + coeff.c + d * s_dot

    def theta(t: np.ndarray) -> np.ndarray:
        s = s0 + s_dot * t + 0.5 * s_ddot * t**2
        phi, _, _ = PIECE.evaluate(np.atleast_1d(s))
        return inverse_kinematics(phi, TABLE1, DEFAULT_WORKING_MODE)[0]

    def theta_dot(t: np.ndarray) -> np.ndarray:
        return derivative(theta, t, step=1e-4)[0][..., 0]

    zero = np.zeros(1)
    rate, rate_bound = derivative(theta, zero, step=1e-4)
    accel, accel_bound = derivative(theta_dot, zero, step=1e-3)
    rate, accel = rate[..., 0], accel[..., 0]
    np.testing.assert_array_less(np.abs(rate - dtheta[0] * s_dot), rate_bound[..., 0] + 1e-9)
    # at a reversal the Coulomb term's sign is that of a rate the differences cannot resolve
    assume(bool(np.all(np.abs(dtheta[0] * s_dot) > 10.0 * rate_bound[..., 0] + 1e-9)))
    phi, dphi, ddphi = PIECE.evaluate(np.array([s0]))
    mechanism = actuator_torque(
        phi,
        dphi * s_dot,
        dphi * s_ddot + ddphi * s_dot**2,
        "rigid_body",
        TABLE1,
        DEFAULT_WORKING_MODE,
    )
    direct = mechanism + DRIVE.torque(rate[None], accel[None])
    tol = 2e-3 * accel_bound[..., 0].max() + 1e-6
    np.testing.assert_allclose(path_tau, direct, atol=tol)
    # without a drive, the same path's coefficients are the mechanism's alone
    bare, _, _, d_bare = BARE.coefficients(np.array([s0]))
    np.testing.assert_allclose(bare.a * s_ddot + bare.b * s_dot**2 + bare.c, mechanism)
    assert not d_bare.any()


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(-30.0, 30.0), st.integers(0, 200))
def test_torque_rows_imply_the_limit_at_every_allowed_speed(
    fraction: float, u: float, point: int
) -> None:
    """Any (u, x) within the rows, x up to what the velocity limit allows, keeps |tau| within
    the torque limit, the viscous term at its true value d sqrt(x)."""
    limits = Limits(torque=(2.5, 2.5), velocity=(2.0, 2.0))
    data: GridData = grid_data(APATH, np.linspace(0.0, PIECE.length, 201))
    offset, bound = data.torque_rows(limits)
    x = fraction * data.max_x(limits)[point]
    row = data.a[point] * u + data.b[point] * x + data.c[point]
    assert data.d is not None
    true = row + data.d[point] * np.sqrt(x)
    within_rows = np.abs(row + offset[point]) <= bound[point]
    assert np.all(np.abs(true[within_rows]) <= 2.5 * (1 + 1e-12))
    # the rows lose half the viscous term's size at the fastest allowed speed and, beside a
    # reversal of the actuator (where its Coulomb term changes sign), that term's size
    width = np.abs(data.d[point]) * np.sqrt(data.max_x(limits)[point])
    reversal = 0.0 if data.reversing is None else np.abs(data.reversing[point])
    np.testing.assert_allclose(2.5 - bound[point], width / 2 + reversal, rtol=1e-12, atol=1e-15)
