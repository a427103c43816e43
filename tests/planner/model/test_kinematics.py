"""Kinematics against an independent numerical solution of the closures, and FD derivatives."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import example, given, settings
from scipy.optimize import brentq, fsolve

from planner import (
    InvalidInput,
    Mechanism,
    Unreachable,
    WorkingMode,
    actuator_path,
    condition_number,
    differential_kinematics,
    forward_kinematics,
    inverse_jacobian,
    inverse_kinematics,
    reachable,
)
from planner.model.kinematics import (
    actuator_rates,
    closure_residuals,
    linkage,
    platform_rates,
)
from tests.helpers.finite_differences import derivative
from tests.helpers.workspace import (
    EX,
    EY,
    INTERIOR_COND,
    INTERIOR_DEG,
    TABLE1,
    closure,
    interior_margin,
    interior_poses,
    poses,
    random_workspace_poses,
    rot_x,
    rot_y,
)

ROUND_TRIP_TOL = 1e-10  # [rad] FK(IK(phi)) = phi over the workspace
NUMERIC_TOL = 1e-10  # [rad] closed form vs a bracketing root finder
FD_STEPS = (1e-3, 1e-4, 1e-5)  # [rad] coarsest finite-difference steps, tried in order
MODES = [WorkingMode(1, 1), WorkingMode(-1, -1), WorkingMode(1, -1), WorkingMode(-1, 1)]


def numeric_leg_root(leg: int, phi: np.ndarray, sign: int) -> float:
    """The root of closure ``leg`` in theta on (-pi, pi] where the closure's slope has ``-sign``.

    Dense bracketing on the circle, then Brent's method: no closed form involved.
    """
    grid = np.linspace(-math.pi, math.pi, 721)
    values = np.array([closure(leg, th, phi) for th in grid])
    roots = []
    for k in np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:])):
        root = brentq(lambda th: closure(leg, th, phi), grid[k], grid[k + 1], xtol=1e-14)
        slope = (closure(leg, root + 1e-7, phi) - closure(leg, root - 1e-7, phi)) / 2e-7
        if -sign * slope > 0:
            roots.append(root)
    assert len(roots) == 1, roots
    return roots[0]


def wrap(angle: np.ndarray) -> np.ndarray:
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


def test_home_pose_hand_computation() -> None:
    # eq. 11 at phi = 0: cos(theta) = (cos a2 - cos a1 cos b) / (sin a1 sin b), both legs alike
    a1, a2, b = (math.radians(x) for x in (25.0, 30.0, 36.87))
    expected = math.acos((math.cos(a2) - math.cos(a1) * math.cos(b)) / (math.sin(a1) * math.sin(b)))
    theta = inverse_kinematics(np.zeros((1, 2)))
    np.testing.assert_allclose(theta, [[expected, expected]], rtol=1e-14)
    assert math.degrees(expected) == pytest.approx(56.2219139, abs=1e-7)
    np.testing.assert_allclose(
        inverse_kinematics(np.zeros(2), mode=WorkingMode(-1, -1)),
        [[-expected, -expected]],
        rtol=1e-14,
    )


@settings(max_examples=150, deadline=None)
@given(poses)
def test_ik_matches_numerical_closure_solution(phi: np.ndarray) -> None:
    for mode in (WorkingMode(1, 1), WorkingMode(-1, -1)):
        if not reachable(phi, TABLE1, mode)[0]:
            continue
        theta = inverse_kinematics(phi, TABLE1, mode)[0]
        for leg, sign in enumerate((mode.leg1, mode.leg2)):
            assert abs(closure(leg, theta[leg], phi)) < 1e-14
            assert abs(wrap(theta[leg] - numeric_leg_root(leg, phi, sign))) < NUMERIC_TOL


@settings(max_examples=300, deadline=None)
@given(poses)
def test_fk_inverts_ik_over_the_workspace(phi: np.ndarray) -> None:
    for mode in MODES:
        if reachable(phi, TABLE1, mode)[0]:
            theta = inverse_kinematics(phi, TABLE1, mode)
            back = forward_kinematics(theta, TABLE1)
            np.testing.assert_allclose(back[0], phi, rtol=0, atol=ROUND_TRIP_TOL)
            assert np.abs(closure_residuals(back, theta)).max() < 1e-13


def test_fk_round_trip_on_a_dense_seeded_sample() -> None:
    phi = random_workspace_poses(20000, seed=7)
    err = np.abs(forward_kinematics(inverse_kinematics(phi)) - phi).max()
    assert err < ROUND_TRIP_TOL


@settings(max_examples=100, deadline=None)
@given(interior_poses)
def test_fk_matches_newton_solution_of_the_closures(phi: np.ndarray) -> None:
    theta = inverse_kinematics(phi)[0]

    def residual(x: np.ndarray) -> list[float]:
        return [closure(0, theta[0], x), closure(1, theta[1], x)]

    numeric = fsolve(residual, phi + np.radians([0.5, -0.5]), xtol=1e-13)
    np.testing.assert_allclose(forward_kinematics(theta)[0], numeric, atol=1e-11)


def test_paper_eq11_gives_theta1() -> None:
    # ERRATA: eqs. 10-11 are right; theta1 = arccos of eq. 11 with alpha31 from eq. 10
    phi = random_workspace_poses(500, seed=3)
    a1, a2, b = TABLE1.alpha1, TABLE1.alpha2, TABLE1.beta
    alpha31 = np.arccos(np.cos(phi[:, 0]) * np.cos(b) + np.sin(phi[:, 0]) * np.sin(b))
    cos11 = (np.cos(a2) - np.cos(a1) * np.cos(alpha31)) / (np.sin(a1) * np.sin(alpha31))
    np.testing.assert_allclose(inverse_kinematics(phi)[:, 0], np.arccos(cos11), atol=1e-12)


def test_theta2_is_smooth_where_p2_crosses_the_oyz_plane() -> None:
    # ERRATA 1: an unsigned theta22 kinks theta2 on phi_x = 0 and phi_y = 0 (eq. 30 crosses them)
    t = np.linspace(0.0, 2.0, 4001)
    phi = np.radians(10.0) * np.stack([np.cos(np.pi * t), np.sin(np.pi * t)], axis=1)
    theta2 = inverse_kinematics(phi)[:, 1]
    second_difference = np.abs(np.diff(theta2, 2)) / (t[1] - t[0]) ** 2
    assert second_difference.max() < 5.0  # [rad/s^2]: a kink would give ~1e3 here


def test_interior_square_is_well_inside() -> None:
    # the premise of interior_poses: a 0.05 deg grid of the square, reachable and well
    # conditioned, with cond(J) far from INTERIOR_COND so that no pose between grid points
    # can exceed it (cond changes by < 0.01 per 0.05 deg there)
    grid = np.radians(np.linspace(-INTERIOR_DEG, INTERIOR_DEG, 601))
    phi = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    inside, worst_cond = interior_margin(phi)
    assert inside
    assert worst_cond < 0.8 * INTERIOR_COND


def fd_step(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> float:
    """The largest of FD_STEPS at which every probe of ``derivative`` is in f's domain."""
    for step in FD_STEPS:
        try:
            for probe in x + step * np.array([[1, 0], [-1, 0], [0, 1], [0, -1]]):
                f(probe)
        except Unreachable:
            continue
        return step
    raise AssertionError(f"{x} is within {FD_STEPS[-1]} of the workspace edge")


def assert_matches_finite_differences(
    exact: np.ndarray, f: Callable[[np.ndarray], np.ndarray], x: np.ndarray
) -> None:
    estimate, bound = derivative(f, x, fd_step(f, x))
    error = np.abs(exact - estimate)
    assert (error <= bound).all(), (exact, estimate, bound)


# a pose 0.1 deg from the edge, pinned: a fixed tolerance, not the finite differences' own error
# bound (``derivative``), misses it by 3e-7 relative
EDGE_POSE = np.array([-0.2094, -0.4320])


@settings(max_examples=150)
@given(interior_poses)
@example(EDGE_POSE)
def test_jacobian_matches_finite_differences_of_ik(phi: np.ndarray) -> None:
    assert_matches_finite_differences(
        differential_kinematics(phi).jacobian[0], lambda p: inverse_kinematics(p)[0], phi
    )


@settings(max_examples=100)
@given(interior_poses)
@example(EDGE_POSE)
def test_inverse_jacobian_matches_finite_differences_of_fk(phi: np.ndarray) -> None:
    state = differential_kinematics(phi)
    g = inverse_jacobian(state.jacobian)[0]
    assert_matches_finite_differences(g, lambda t: forward_kinematics(t)[0], state.theta[0])


def test_inverse_jacobian_is_the_inverse_on_a_stack() -> None:
    """The closed-form 2x2 inverse on a stack of poses: G J = J G = I to rounding."""
    phi = np.radians(np.stack(np.meshgrid(np.linspace(-15, 15, 31), np.linspace(-15, 15, 31)), -1))
    jac = differential_kinematics(phi.reshape(-1, 2)).jacobian
    g = inverse_jacobian(jac)
    eye = np.broadcast_to(np.eye(2), jac.shape)
    np.testing.assert_allclose(g @ jac, eye, atol=1e-12)
    np.testing.assert_allclose(jac @ g, eye, atol=1e-12)
    np.testing.assert_allclose(g, np.linalg.inv(jac), rtol=1e-12, atol=1e-13)


@settings(max_examples=100)
@given(interior_poses)
@example(EDGE_POSE)
def test_hessian_matches_finite_differences_of_the_jacobian(phi: np.ndarray) -> None:
    hess = differential_kinematics(phi).hessian[0]
    assert_matches_finite_differences(hess, lambda p: differential_kinematics(p).jacobian[0], phi)
    np.testing.assert_allclose(hess, np.swapaxes(hess, 1, 2), atol=1e-12)


def test_finite_difference_bound_catches_a_small_error() -> None:
    # the bound is tight enough to see a 1e-8 relative error of the Jacobian in the interior
    phi = np.radians([7.0, -4.0])
    jac = differential_kinematics(phi).jacobian[0]
    estimate, bound = derivative(lambda p: inverse_kinematics(p)[0], phi)
    assert (np.abs(jac - estimate) <= bound).all()
    assert (np.abs(jac * (1 + 1e-8) - estimate) > bound).any()


def test_paper_eq19_gives_the_inverse_jacobian() -> None:
    # ERRATA: eq. 19's A and B are right, with -A^-1 B = G_phi
    phi = random_workspace_poses(300, seed=11)
    theta = inverse_kinematics(phi)
    a1, b = TABLE1.alpha1, TABLE1.beta
    sa, ca, sb, cb = np.sin(a1), np.cos(a1), np.sin(b), np.cos(b)
    cy, sy, cx, sx = np.cos(phi[:, 0]), np.sin(phi[:, 0]), np.cos(phi[:, 1]), np.sin(phi[:, 1])
    c1, s1, c2, s2 = (
        np.cos(theta[:, 0]),
        np.sin(theta[:, 0]),
        np.cos(theta[:, 1]),
        np.sin(theta[:, 1]),
    )
    f11 = (ca * sb - cb * c1 * sa) * cy - (ca * cb + c1 * sa * sb) * sy
    f21 = (ca * sb - cb * c2 * sa) * sy * sx - sa * s2 * cy * sx
    f22 = cx * (cy * (cb * c2 * sa - ca * sb) - sa * s2 * sy) - (ca * cb + c2 * sa * sb) * sx
    l11 = -cy * sa * sb * s1 + cb * sa * s1 * sy
    l22 = -cx * sa * sb * s2 - cb * cy * sa * s2 * sx - c2 * sa * sx * sy
    zero = np.zeros_like(f11)
    a_mat = np.stack([np.stack([f11, zero], -1), np.stack([f21, f22], -1)], -2)
    b_mat = np.stack([np.stack([l11, zero], -1), np.stack([zero, l22], -1)], -2)
    g_paper = -np.linalg.solve(a_mat, b_mat)
    g = inverse_jacobian(differential_kinematics(phi).jacobian)
    np.testing.assert_allclose(g, g_paper, atol=1e-12)


def smooth_motion(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth platform motion inside the workspace, with its exact derivatives."""
    w = np.array([1.7, 2.3])
    amp = np.radians([9.0, 8.0])
    off = np.radians([2.0, -1.0])
    phi = off + amp * np.sin(np.outer(t, w))
    return phi, amp * w * np.cos(np.outer(t, w)), -amp * w**2 * np.sin(np.outer(t, w))


def test_actuator_rates_match_finite_differences_in_time() -> None:
    dt = 1e-4
    t = np.linspace(0.0, 3.0, 31)
    phi, dphi, ddphi = smooth_motion(t)
    theta_dot, theta_ddot = actuator_rates(differential_kinematics(phi), dphi, ddphi)
    before, after = (
        inverse_kinematics(smooth_motion(t - dt)[0]),
        inverse_kinematics(smooth_motion(t + dt)[0]),
    )
    now = inverse_kinematics(phi)
    np.testing.assert_allclose(theta_dot, (after - before) / (2 * dt), atol=1e-7)
    np.testing.assert_allclose(theta_ddot, (after - 2 * now + before) / dt**2, atol=1e-4)


def test_platform_rates_invert_actuator_rates() -> None:
    phi, dphi, ddphi = smooth_motion(np.linspace(0.0, 3.0, 50))
    state = differential_kinematics(phi)
    theta_dot, theta_ddot = actuator_rates(state, dphi, ddphi)
    back_dot, back_ddot = platform_rates(state, theta_dot, theta_ddot)
    np.testing.assert_allclose(back_dot, dphi, atol=1e-13)
    np.testing.assert_allclose(back_ddot, ddphi, atol=1e-12)


def test_actuator_path_is_the_chain_rule_in_s() -> None:
    s = np.linspace(0.0, 1.0, 40)
    phi, dphi, ddphi = smooth_motion(s)
    theta, dtheta, ddtheta = actuator_path(phi, dphi, ddphi)
    state = differential_kinematics(phi)
    np.testing.assert_array_equal(theta, state.theta)
    np.testing.assert_allclose(dtheta, np.einsum("nij,nj->ni", state.jacobian, dphi))
    expected_dd = np.einsum("nij,nj->ni", state.jacobian, ddphi) + np.einsum(
        "nijk,nj,nk->ni", state.hessian, dphi, dphi
    )
    np.testing.assert_allclose(ddtheta, expected_dd)


def test_condition_number_is_that_of_the_jacobian() -> None:
    phi = random_workspace_poses(200, seed=5)
    jac = differential_kinematics(phi).jacobian
    sv = np.linalg.svd(jac, compute_uv=False)
    np.testing.assert_allclose(condition_number(jac), sv[:, 0] / sv[:, 1], rtol=1e-12)
    assert condition_number(differential_kinematics(np.zeros((1, 2))).jacobian)[0] == (
        pytest.approx(1.0, abs=1e-12)
    )  # the home pose is isotropic by symmetry


@pytest.mark.parametrize(
    ("phi_deg", "index", "words"),
    [
        ([[0.0, 0.0], [40.0, 0.0]], 1, "closure 1"),
        ([[0.0, 0.0], [0.0, 0.0], [0.0, 45.0]], 2, "closure 2"),
        ([[-18.05, -20.04]], 0, "singularity"),
    ],
)
def test_unreachable_pose_names_its_index_and_closure(
    phi_deg: list[list[float]], index: int, words: str
) -> None:
    with pytest.raises(Unreachable) as caught:
        inverse_kinematics(np.radians(phi_deg))
    assert caught.value.index == index
    assert caught.value.field == "orientations"
    assert words in caught.value.message
    assert not reachable(np.radians(phi_deg))[index]


@pytest.mark.parametrize(
    "bad", [[[0.0, np.nan]], [[np.inf, 0.0]], [[0.0, 0.0, 0.0]], [1.0, 2.0, 3.0]]
)
def test_malformed_input_is_rejected(bad: list[object]) -> None:
    with pytest.raises(InvalidInput):
        inverse_kinematics(np.array(bad, dtype=float))
    with pytest.raises(InvalidInput):
        forward_kinematics(np.array(bad, dtype=float))


def test_fk_of_unreachable_actuator_angles() -> None:
    # |T1 x e_y|, the reach of closure 1 in phi_y, is at least cos(alpha1): with Table 1
    # (alpha2 > alpha1) every theta1 has a phi_y, with alpha2 < alpha1 not.
    mech = Mechanism(alpha1=math.radians(30.0), alpha2=math.radians(25.0))
    with pytest.raises(Unreachable) as caught:
        forward_kinematics(np.radians([[56.0, 56.0], [90.0, 0.0]]), mech)
    assert caught.value.index == 1
    assert caught.value.field == "actuators"
    assert "closure 1" in caught.value.message
    theta1 = np.radians(np.linspace(-180, 180, 73))
    theta = np.column_stack([theta1, np.full_like(theta1, inverse_kinematics(np.zeros(2))[0, 1])])
    assert np.isfinite(forward_kinematics(theta)).all()


def test_rotation_convention_is_ry_then_rx() -> None:
    # P1 = R e_x and P2 = R e_y with R = Ry(phi_y) Rx(phi_x): paper eqs. 4-5
    phi = np.radians([12.0, -7.0])
    r = rot_y(phi[0]) @ rot_x(phi[1])
    np.testing.assert_allclose(r[:, 0], [np.cos(phi[0]), 0.0, -np.sin(phi[0])], atol=1e-15)
    np.testing.assert_allclose(
        r[:, 1],
        [np.sin(phi[0]) * np.sin(phi[1]), np.cos(phi[1]), np.cos(phi[0]) * np.sin(phi[1])],
        atol=1e-15,
    )


@pytest.mark.parametrize("mode", MODES[:2])
def test_linkage_points_satisfy_the_closures(mode: WorkingMode) -> None:
    # the legs from the errata's rotations, written out again: A_i, T_i and P_i
    phi = random_workspace_poses(200, seed=7, mode=mode)
    mech = TABLE1
    links = linkage(phi, mech, mode)
    n = len(phi)
    assert links.actuator_axes.shape == (2, 3)
    assert links.joints.shape == (n, 2, 3) and links.platform.shape == (n, 3, 3)
    np.testing.assert_allclose(links.theta, inverse_kinematics(phi, mech, mode), atol=1e-15)
    np.testing.assert_allclose(links.actuator_axes[0], rot_y(mech.beta) @ EX, atol=1e-15)
    np.testing.assert_allclose(links.actuator_axes[1], rot_x(-mech.beta) @ EY, atol=1e-15)
    for k in range(n):
        r = rot_y(phi[k, 0]) @ rot_x(phi[k, 1])
        np.testing.assert_allclose(links.platform[k], r.T, atol=1e-15)  # rows R e_x, R e_y, R e_z
        theta1, theta2 = links.theta[k]
        t1 = rot_y(mech.beta) @ rot_x(theta1) @ rot_y(-mech.alpha1) @ EX
        t2 = rot_x(-mech.beta) @ rot_y(-theta2) @ rot_x(mech.alpha1) @ EY
        np.testing.assert_allclose(links.joints[k], [t1, t2], atol=1e-14)
    norms = np.linalg.norm(np.concatenate([links.joints, links.platform], axis=1), axis=2)
    np.testing.assert_allclose(norms, 1.0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(links.actuator_axes, axis=1), 1.0, atol=1e-15)
    # each lower link spans alpha1 from its axis, each upper link alpha2 to its platform point
    lower = np.einsum("nij,ij->ni", links.joints, links.actuator_axes)
    upper = np.einsum("nij,nij->ni", links.joints, links.platform[:, :2])
    np.testing.assert_allclose(lower, math.cos(mech.alpha1), atol=1e-14)
    np.testing.assert_allclose(upper, math.cos(mech.alpha2), atol=1e-12)
    np.testing.assert_allclose(closure_residuals(phi, links.theta, mech), 0.0, atol=1e-12)


def test_linkage_of_an_unreachable_pose_names_it() -> None:
    with pytest.raises(Unreachable) as caught:
        linkage(np.radians([[0.0, 0.0], [40.0, 0.0]]), field="poses")
    assert caught.value.index == 1 and caught.value.field == "poses"
