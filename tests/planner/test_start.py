"""planner.start: the platform state of a measured actuator state, checked against the closure
constraints (tests.helpers.workspace) and finite differences of the kinematics; the path that
leaves a start pose along its velocity."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planner import InvalidInput, Mechanism, Unreachable, WorkingMode, inverse_kinematics
from planner.path import Path, PathStart, make_path, start_paths
from planner.start import StartState, platform_start
from tests.helpers.workspace import TABLE1, closure, interior_poses

OTHER = Mechanism(alpha1=np.radians(35), alpha2=np.radians(40), beta=np.radians(45), mass=8.0)
rates = st.tuples(st.floats(-3, 3), st.floats(-3, 3)).map(np.array)  # [rad/s]


@given(phi=interior_poses, phi_dot=rates, phi_ddot=rates)
def test_the_start_pose_and_rates_are_those_of_the_measured_actuators(
    phi: np.ndarray, phi_dot: np.ndarray, phi_ddot: np.ndarray
) -> None:
    # the actuators' state of a known platform motion, by finite differences of IK along it
    h = 1e-5
    times = np.array([-h, 0.0, h])
    path = phi + phi_dot * times[:, None] + 0.5 * phi_ddot * times[:, None] ** 2
    theta = inverse_kinematics(path, TABLE1)
    velocity = (theta[2] - theta[0]) / (2 * h)
    acceleration = (theta[2] - 2 * theta[1] + theta[0]) / h**2
    start = StartState(tuple(theta[1]), tuple(velocity), tuple(acceleration))
    got = platform_start(start, TABLE1)
    # the closures hold at the measured angles to round-off
    for leg in (0, 1):
        assert abs(closure(leg, theta[1, leg], got.phi)) < 1e-13
    np.testing.assert_allclose(got.phi, phi, atol=1e-12)
    np.testing.assert_allclose(got.phi_dot, phi_dot, atol=1e-7 * (1 + np.abs(phi_dot).max()))
    np.testing.assert_allclose(got.phi_ddot, phi_ddot, atol=2e-3)  # h^2 error of the difference
    assert got.speed == pytest.approx(float(np.linalg.norm(got.phi_dot)))


def test_the_start_orientation_gives_the_measured_angles_back_to_1e_12() -> None:
    rng = np.random.default_rng(7)
    for mech in (TABLE1, OTHER):
        phi = np.radians(rng.uniform(-12, 12, (50, 2)))
        theta = inverse_kinematics(phi, mech)
        for row in theta:
            got = platform_start(StartState(tuple(row)), mech)
            back = inverse_kinematics(got.phi[None], mech)[0]
            assert np.abs(back - row).max() <= 1e-12


def test_a_start_of_the_other_working_mode_is_refused_by_name() -> None:
    theta = inverse_kinematics(np.radians([[5.0, -3.0]]), TABLE1, WorkingMode(-1, -1))[0]
    with pytest.raises(InvalidInput, match="not an assembly of working mode") as caught:
        platform_start(StartState(tuple(theta)), TABLE1)
    assert caught.value.field == "start.position"


def test_a_start_that_assembles_nothing_is_unreachable() -> None:
    with pytest.raises(Unreachable) as caught:
        platform_start(StartState((3.0, -3.0)), TABLE1)
    assert caught.value.field == "start.position"


@pytest.mark.parametrize("name", ["position", "velocity", "acceleration"])
def test_a_non_finite_start_is_refused_naming_the_member(name: str) -> None:
    values = {"position": (0.1, 0.2), name: (float("nan"), 0.0)}
    with pytest.raises(InvalidInput) as caught:
        StartState(**values)
    assert caught.value.field == f"start.{name}"


@pytest.mark.parametrize("kind", ["spline", "linear"])
@pytest.mark.parametrize("bend", [0.0, 3.0, -20.0])  # [1/rad] of the start's curvature
def test_the_path_leaves_the_start_with_its_tangent_and_curvature(kind: str, bend: float) -> None:
    start = np.radians([2.0, -3.0])
    targets = np.radians([[8.0, 4.0], [-6.0, 9.0], [-9.0, -2.0]])
    tangent = np.array([0.6, -0.8])
    curvature = bend * np.array([0.8, 0.6])
    paths = start_paths(targets, kind, TABLE1, start=PathStart(start, tangent, curvature))
    made = make_path(targets, kind, TABLE1, start=PathStart(start, tangent, curvature))
    np.testing.assert_array_equal(made.pieces[0].spline.c, paths[0].pieces[0].spline.c)
    # lead splines and three with a break, or the bent cubic; then the one without the curvature
    assert len(paths) >= (4 if kind == "spline" else 2)
    for path in paths[:-1]:
        _leaves_with(path, start, tangent, curvature, targets, bend)
    _leaves_with(paths[-1], start, tangent, None, targets, bend)


def _leaves_with(
    path: Path,
    start: np.ndarray,
    tangent: np.ndarray,
    curvature: np.ndarray | None,
    targets: np.ndarray,
    bend: float,
) -> None:
    first = path.pieces[0]
    phi, dphi, ddphi = first.evaluate(np.array([0.0]))
    np.testing.assert_allclose(phi[0], start, atol=1e-15)
    np.testing.assert_allclose(dphi[0], tangent, atol=1e-12)
    # the second derivative's normal part (its tangential part only shifts s_ddot)
    normal = ddphi[0] - float(ddphi[0] @ tangent) * tangent
    if curvature is not None:
        np.testing.assert_allclose(normal, curvature, atol=1e-9 * (1 + abs(bend)))
    # C2 everywhere inside the piece: the values from both sides of every breakpoint agree
    breaks = first.spline.x[1:-1]
    for order in (0, 1, 2):
        left = first.spline(breaks - 1e-12, order)
        right = first.spline(breaks + 1e-12, order)
        np.testing.assert_allclose(left, right, atol=1e-8)
    assert first.first_waypoint == -1
    np.testing.assert_allclose(path.waypoints[1:], targets, atol=0)
    last = path.pieces[-1]
    end, _, _ = last.evaluate(np.array([last.length]))
    np.testing.assert_allclose(end[0], targets[-1], atol=1e-12)


def test_a_first_target_at_the_start_pose_is_named() -> None:
    start = np.radians([2.0, -3.0])
    with pytest.raises(InvalidInput, match="start pose") as caught:
        make_path(np.array([start, [0.1, 0.1]]), "spline", TABLE1, start=PathStart(start))
    assert (caught.value.field, caught.value.index) == ("waypoints", 0)


def test_the_moving_start_reproduces_the_platform_rates() -> None:
    phi_dot, phi_ddot = np.array([0.4, -1.1]), np.array([2.0, 3.5])
    start = PathStart.moving(np.zeros(2), phi_dot, phi_ddot)
    assert start.tangent is not None and start.curvature is not None
    speed = float(np.linalg.norm(phi_dot))
    s_ddot = float(start.tangent @ phi_ddot)
    np.testing.assert_allclose(start.tangent * speed, phi_dot, atol=1e-15)
    np.testing.assert_allclose(
        start.tangent * s_ddot + start.curvature * speed**2, phi_ddot, atol=1e-14
    )
    assert abs(float(start.curvature @ start.tangent)) < 1e-15
    assert PathStart.moving(np.zeros(2), np.zeros(2), phi_ddot).tangent is None
