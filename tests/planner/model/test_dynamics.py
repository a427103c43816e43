"""Dynamics: energy balance, Lagrange's equations from an independent Lagrangian, statics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import cumulative_simpson

from planner import (
    InvalidInput,
    Mechanism,
    actuator_torque,
    differential_kinematics,
    dynamics_model,
    forward_kinematics,
    path_torque_coefficients,
)
from planner.model.dynamics import PaperModel, generalized_forces, potential_energy
from planner.model.kinematics import actuator_rates
from tests.helpers.workspace import (
    EX,
    EY,
    EZ,
    TABLE1,
    interior_poses,
    random_workspace_poses,
    rot_x,
    rot_y,
)

MODELS = ["rigid_body", "paper"]


def _stacked(rows: list[list[object]], a: np.ndarray) -> np.ndarray:
    """3x3 matrices of entries that are numbers or arrays like ``a`` (N,), as (N, 3, 3)."""
    return np.stack([np.stack([np.broadcast_to(v, a.shape) for v in row], -1) for row in rows], -2)


def rot_xs(a: np.ndarray) -> np.ndarray:
    """``rot_x`` of each angle of a (N,), (N, 3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return _stacked([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]], a)


def rot_ys(a: np.ndarray) -> np.ndarray:
    """``rot_y`` of each angle of a (N,), (N, 3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return _stacked([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]], a)


def d_rot(axis: str, a: np.ndarray) -> np.ndarray:
    """Derivative of the rotation about ``axis`` by each angle of a (N,), (N, 3, 3), by hand."""
    c, s = np.cos(a), np.sin(a)
    if axis == "x":
        return _stacked([[0.0, 0.0, 0.0], [0.0, -s, -c], [0.0, c, -s]], a)
    return _stacked([[-s, 0.0, c], [0.0, 0.0, 0.0], [-c, 0.0, -s]], a)


def disk_energies(phi: np.ndarray, dphi: np.ndarray, mech: Mechanism = TABLE1) -> np.ndarray:
    """Kinetic plus potential energy [J] of the thin disk at each state (N, 2), from rotation
    matrices alone, (N,)."""
    ry, rx = rot_ys(phi[:, 0]), rot_xs(phi[:, 1])
    r = ry @ rx
    r_dot = (
        d_rot("y", phi[:, 0]) @ rx * dphi[:, :1, None]
        + ry @ d_rot("x", phi[:, 1]) * (dphi[:, 1:, None])
    )
    w = r_dot @ np.swapaxes(r, 1, 2)  # world angular velocity, as a cross-product matrix
    omega = np.stack([w[:, 2, 1], w[:, 0, 2], w[:, 1, 0]], axis=1)
    m, rad, h = mech.mass, mech.radius, mech.cog_height
    body = np.diag([m * rad**2 / 4, m * rad**2 / 4, m * rad**2 / 2])
    inertia_cog = r @ body @ np.swapaxes(r, 1, 2)
    cog = h * r @ EZ
    v_cog = np.cross(omega, cog)
    kinetic = 0.5 * np.einsum("ni,nij,nj->n", omega, inertia_cog, omega)
    kinetic += 0.5 * m * np.sum(v_cog * v_cog, axis=1)
    return kinetic + m * mech.gravity * cog[:, 2]


def disk_energy(phi: np.ndarray, dphi: np.ndarray, mech: Mechanism = TABLE1) -> float:
    """``disk_energies`` of one state (2,)."""
    return float(disk_energies(phi[None], dphi[None], mech)[0])


def test_the_stacked_rotations_are_the_plain_ones() -> None:
    a = np.array([-0.3, 0.1, 0.7])
    for k, angle in enumerate(a):
        np.testing.assert_allclose(rot_xs(a)[k], rot_x(angle), atol=1e-15)
        np.testing.assert_allclose(rot_ys(a)[k], rot_y(angle), atol=1e-15)


def motion(
    t: np.ndarray, amp: np.ndarray, freq: np.ndarray, off: np.ndarray
) -> tuple[np.ndarray, ...]:
    """phi(t) = off + amp sin(freq t) with exact derivatives, each (N, 2)."""
    arg = np.outer(t, freq)
    return off + amp * np.sin(arg), amp * freq * np.cos(arg), -amp * freq**2 * np.sin(arg)


motions = st.tuples(
    st.tuples(st.floats(2.0, 9.0), st.floats(2.0, 9.0)),  # amplitude [deg]
    st.tuples(st.floats(0.5, 6.0), st.floats(0.5, 6.0)),  # angular frequency [rad/s]
    st.tuples(st.floats(-4.0, 4.0), st.floats(-4.0, 4.0)),  # offset [deg]
).map(lambda x: (np.radians(x[0]), np.array(x[1]), np.radians(x[2])))


def energy_residual(model: str, amp: np.ndarray, freq: np.ndarray, off: np.ndarray) -> float:
    """max |E(t) - E(0) - integral of tau . theta_dot| over 2 s, relative to max |E - E0|."""
    t = np.linspace(0.0, 2.0, 8001)
    phi, dphi, ddphi = motion(t, amp, freq, off)
    tau = actuator_torque(phi, dphi, ddphi, model)
    theta_dot, _ = actuator_rates(differential_kinematics(phi), dphi, ddphi)
    work = cumulative_simpson(np.sum(tau * theta_dot, axis=1), x=t, initial=0.0)
    energy = disk_energies(phi, dphi)
    change = energy - energy[0]
    return float(np.abs(work - change).max() / np.abs(change).max())


@settings(max_examples=25, deadline=None)
@given(motions)
def test_rigid_body_energy_balance(m: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    # d/dt (T + V) = tau . theta_dot; Simpson's rule on 8001 points is accurate to ~1e-10 here
    assert energy_residual("rigid_body", *m) < 1e-8


def test_paper_model_is_not_energy_consistent() -> None:
    # ERRATA: eq. 28 omits spin inertia and gyroscopic terms; a motion with phi_x != 0 shows it
    residual = energy_residual("paper", np.radians([8.0, 8.0]), np.array([5.0, 4.0]), np.zeros(2))
    assert residual > 1e-3


def lagrangian_forces(phi: np.ndarray, dphi: np.ndarray, ddphi: np.ndarray) -> np.ndarray:
    """Q = d/dt dL/dqdot - dL/dq by finite differences of the independent ``disk_energy``.

    T is quadratic in qdot, so with ``M`` its Hessian in qdot (exact by central differences)
    Q = M qddot + (dM/dq . qdot) qdot - dT/dq + dV/dq.
    """
    h = 1e-5

    def kinetic(q: np.ndarray, v: np.ndarray) -> float:
        return disk_energy(q, v) - disk_energy(q, np.zeros(2))

    def mass(q: np.ndarray) -> np.ndarray:
        m = np.empty((2, 2))
        for i in range(2):
            for j in range(2):
                e_i, e_j = np.eye(2)[i], np.eye(2)[j]
                m[i, j] = kinetic(q, e_i + e_j) - kinetic(q, e_i) - kinetic(q, e_j)
        return m

    q_force = mass(phi) @ ddphi
    for k in range(2):
        e = np.eye(2)[k] * h
        dm = (mass(phi + e) - mass(phi - e)) / (2 * h)
        q_force = q_force + dm @ dphi * dphi[k]
        q_force[k] -= (kinetic(phi + e, dphi) - kinetic(phi - e, dphi)) / (2 * h)
        q_force[k] += (disk_energy(phi + e, 0 * dphi) - disk_energy(phi - e, 0 * dphi)) / (2 * h)
    return q_force


@settings(max_examples=40, deadline=None)
@given(
    interior_poses,
    st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    st.tuples(st.floats(-9, 9), st.floats(-9, 9)),
)
def test_rigid_body_satisfies_lagranges_equations(
    phi: np.ndarray, dphi: tuple[float, float], ddphi: tuple[float, float]
) -> None:
    # catches gyroscopic terms too, which do no work and so escape the energy balance
    v, a = np.array(dphi), np.array(ddphi)
    model = dynamics_model("rigid_body")
    q = generalized_forces(model, phi[None], v[None], a[None])[0]
    np.testing.assert_allclose(q, lagrangian_forces(phi, v, a), atol=1e-6)


@pytest.mark.parametrize("model", MODELS)
def test_static_torque_is_the_gradient_of_the_potential_through_fk(model: str) -> None:
    # virtual work by hand: tau_i = dV(FK(theta))/dtheta_i, by central differences through FK
    phi = random_workspace_poses(40, seed=2)
    theta = differential_kinematics(phi).theta
    tau = actuator_torque(phi, 0 * phi, 0 * phi, model)
    h = 1e-6
    for i in range(2):
        e = np.eye(2)[i] * h
        grad = (
            potential_energy(forward_kinematics(theta + e), TABLE1)
            - potential_energy(forward_kinematics(theta - e), TABLE1)
        ) / (2 * h)
        np.testing.assert_allclose(tau[:, i], grad, atol=1e-7)


def test_static_torque_hand_computation_at_a_pure_pitch() -> None:
    # At phi = (10 deg, 0): Q = (-m g0 h sin 10 deg, 0), and by symmetry theta2 does not move
    # phi_y (paper: phi_y depends on actuator 1 only), so tau1 = Q_y dphi_y/dtheta1.
    phi = np.radians([[10.0, 0.0]])
    q_y = -27.0 * 9.8 * 0.026 * math.sin(math.radians(10.0))
    assert q_y == pytest.approx(-1.194630, abs=1e-6)
    g = np.linalg.inv(differential_kinematics(phi).jacobian[0])
    tau = actuator_torque(phi, 0 * phi, 0 * phi, "paper")[0]
    assert g[0, 1] == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(tau, [q_y * g[0, 0], 0.0], rtol=1e-12, atol=1e-15)


def test_no_torque_at_rest_at_home() -> None:
    for model in MODELS:
        assert (
            np.abs(
                actuator_torque(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)), model)
            ).max()
            < 1e-15
        )


def test_models_agree_exactly_without_roll() -> None:
    t = np.linspace(0, 2, 101)
    phi, dphi, ddphi = motion(t, np.radians([12.0, 0.0]), np.array([3.0, 1.0]), np.zeros(2))
    np.testing.assert_allclose(
        actuator_torque(phi, dphi, ddphi, "paper"),
        actuator_torque(phi, dphi, ddphi, "rigid_body"),
        atol=1e-13,
    )


def test_models_agree_on_slow_small_motions() -> None:
    t = np.linspace(0, 10, 201)
    phi, dphi, ddphi = motion(t, np.radians([3.0, 3.0]), np.array([0.1, 0.13]), np.radians([1, -1]))
    paper = actuator_torque(phi, dphi, ddphi, "paper")
    rigid = actuator_torque(phi, dphi, ddphi, "rigid_body")
    assert np.abs(paper - rigid).max() < 1e-5 * np.abs(rigid).max()
    # without gravity they still agree to second order in phi_x: the inertia differs by
    # m r^2/4 sin^2(phi_x) in M_yy
    paper0 = actuator_torque(phi, dphi, ddphi, "paper", gravity=False)
    rigid0 = actuator_torque(phi, dphi, ddphi, "rigid_body", gravity=False)
    assert np.abs(paper0 - rigid0).max() < 0.01 * np.abs(rigid0).max()


def test_paper_cog_jacobian_is_the_derivative_of_h_r_ez() -> None:
    # ERRATA 2-3: the centre of gravity is h R e_z; Gv must be its derivative
    model = PaperModel(TABLE1)
    phi = random_workspace_poses(20, seed=9)
    gv, dgv = model._cog_derivatives(phi)
    h = 1e-6

    def cog(q: np.ndarray) -> np.ndarray:
        return TABLE1.cog_height * np.array([rot_y(p[0]) @ rot_x(p[1]) @ EZ for p in q])

    for j in range(2):
        e = np.eye(2)[j] * h
        np.testing.assert_allclose(gv[:, :, j], (cog(phi + e) - cog(phi - e)) / (2 * h), atol=1e-10)
        np.testing.assert_allclose(
            dgv[:, :, :, j],
            (model._cog_derivatives(phi + e)[0] - model._cog_derivatives(phi - e)[0]) / (2 * h),
            atol=1e-9,
        )
    np.testing.assert_allclose(np.linalg.norm(cog(phi), axis=1), TABLE1.cog_height, rtol=1e-14)
    assert EX @ EY == 0.0


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(MODELS),
    st.booleans(),
    st.floats(-5, 5),
    st.floats(-20, 20),
    st.integers(0, 10_000),
)
def test_path_coefficients_reproduce_the_torque(
    model: str, gravity: bool, s_dot: float, s_ddot: float, seed: int
) -> None:
    phi = random_workspace_poses(8, seed=seed)
    rng = np.random.default_rng(seed)
    dphi, ddphi = rng.normal(size=(8, 2)), rng.normal(size=(8, 2))
    coeff = path_torque_coefficients(phi, dphi, ddphi, model, gravity=gravity)
    direct = actuator_torque(
        phi, dphi * s_dot, dphi * s_ddot + ddphi * s_dot**2, model, gravity=gravity
    )
    np.testing.assert_allclose(coeff.a * s_ddot + coeff.b * s_dot**2 + coeff.c, direct, atol=1e-10)


def test_unknown_model_is_rejected() -> None:
    with pytest.raises(InvalidInput, match="rigid_body, paper"):
        dynamics_model("lagrange")
