"""planner.model.sensing: orientation, rates, angular velocity and external moment from the
actuators."""

from __future__ import annotations

import numpy as np
import pytest

from planner import (
    InvalidInput,
    Unreachable,
    WorkingMode,
    actuator_torque,
    differential_kinematics,
    inverse_jacobian,
    inverse_kinematics,
    reachable,
)
from planner.model.kinematics import actuator_rates
from planner.model.rotations import AXIS_X, AXIS_Y, axis_rotation
from planner.model.sensing import joint_axes, sense

FD_STEP = 1e-6  # [s] of the central difference of R(t)


def _motion(seed: int, count: int = 30) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    phi = np.radians(rng.uniform(-15.0, 15.0, (count, 2)))
    phi = phi[reachable(phi)]
    return phi, rng.uniform(-1.0, 1.0, phi.shape), rng.uniform(-5.0, 5.0, phi.shape)


def _rotation(phi: np.ndarray) -> np.ndarray:
    return axis_rotation(AXIS_Y, phi[:, 0]) @ axis_rotation(AXIS_X, phi[:, 1])


def test_orientation_rates_and_angular_velocity_of_measured_actuators() -> None:
    phi, phi_dot, phi_ddot = _motion(1)
    state = differential_kinematics(phi)
    theta_dot, theta_ddot = actuator_rates(state, phi_dot, phi_ddot)
    s = sense(state.theta, theta_dot, theta_ddot)
    assert s.phi == pytest.approx(phi, abs=1e-12)
    assert s.phi_dot == pytest.approx(phi_dot, abs=1e-10)
    assert s.phi_ddot is not None and s.phi_ddot == pytest.approx(phi_ddot, abs=1e-9)
    assert s.moment_base is None and s.model_torque is None
    # omega from the rotation itself: skew(omega) = Rdot R^T in base, R^T Rdot in the body
    r_dot = (_rotation(phi + FD_STEP * phi_dot) - _rotation(phi - FD_STEP * phi_dot)) / (
        2 * FD_STEP
    )
    rot = _rotation(phi)
    base = r_dot @ np.swapaxes(rot, 1, 2)
    body = np.swapaxes(rot, 1, 2) @ r_dot
    for skew, omega in ((base, s.omega_base), (body, s.omega_body)):
        vee = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)
        assert omega == pytest.approx(vee, abs=1e-8)
    assert s.condition_number == pytest.approx(np.linalg.cond(state.jacobian))


def test_the_model_torques_read_no_moment_and_a_known_moment_is_recovered() -> None:
    phi, phi_dot, phi_ddot = _motion(2)
    state = differential_kinematics(phi)
    theta_dot, theta_ddot = actuator_rates(state, phi_dot, phi_ddot)
    tau = actuator_torque(phi, phi_dot, phi_ddot)
    quiet = sense(state.theta, theta_dot, theta_ddot, tau)
    assert quiet.model_torque == pytest.approx(tau, abs=1e-12)
    assert np.abs(quiet.moment_base).max() < 1e-10  # type: ignore[arg-type]
    # A moment M on the platform: J^T tau + E^T M = Q, so tau = tau_model - G^T E^T M.
    rng = np.random.default_rng(3)
    moment = rng.uniform(-4.0, 4.0, (len(phi), 3))
    e = joint_axes(phi)
    g = inverse_jacobian(state.jacobian)
    loaded = tau - np.einsum("nji,nkj,nk->ni", g, e, moment)
    s = sense(state.theta, theta_dot, theta_ddot, loaded)
    seen = np.einsum("nij,nkj,nk->ni", e, e, moment)  # the part the sensor can see
    assert s.moment_base == pytest.approx(seen, abs=1e-10)
    # in platform coordinates it is R^T of the same vector
    assert s.moment_platform == pytest.approx(
        np.einsum("nji,nj->ni", _rotation(phi), seen), abs=1e-10
    )
    # the unseen part is along Ry(phi_y) e_z, normal to both universal-joint axes
    normal = np.cross(e[:, :, 0], e[:, :, 1])
    assert np.abs(np.einsum("ni,ni->n", moment - seen, normal)) == pytest.approx(
        np.linalg.norm(moment - seen, axis=1)
    )


def test_input_errors_name_the_field_and_index() -> None:
    theta = inverse_kinematics(np.radians([[0.0, 0.0], [5.0, 5.0]]))
    with pytest.raises(InvalidInput) as info:
        sense(theta, np.zeros((2, 2)), torque=np.zeros((2, 2)))
    assert info.value.field == "accelerations"
    with pytest.raises(InvalidInput) as info:
        sense(theta, np.zeros((3, 2)))
    assert (info.value.field, info.value.index) == ("rates", 2)
    with pytest.raises(InvalidInput) as info:
        sense(theta, np.zeros((2, 2)), mode=WorkingMode(-1, -1))
    assert (info.value.field, info.value.index) == ("actuators", 0)
    with pytest.raises(Unreachable) as info:
        sense(np.vstack([theta[0], [-2.0, -2.0]]), np.zeros((2, 2)))
    assert (info.value.field, info.value.index) == ("actuators", 1)
    with pytest.raises(InvalidInput) as info:
        sense(theta, np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2)), model="lumped")
    assert info.value.field == "model"


def test_a_moment_applied_in_mujoco_is_recovered() -> None:
    pytest.importorskip("mujoco")
    from planner.mujoco.simulation import Simulation

    sim = Simulation()
    rng = np.random.default_rng(4)
    phi, phi_dot, _ = _motion(5, 8)
    theta = inverse_kinematics(phi)
    theta_dot = np.einsum("nij,nj->ni", differential_kinematics(phi).jacobian, phi_dot)
    for k in range(len(phi)):
        sim.set_state(theta[k], theta_dot[k])
        moment = rng.uniform(-3.0, 3.0, 3)
        tau = rng.uniform(-5.0, 5.0, 2)
        soft, rigid = sim.forward(tau, moment)
        act = list(sim.dofs.actuators)
        e = joint_axes(phi[k : k + 1])[0]
        for acc in (rigid, soft):
            s = sense(theta[k : k + 1], theta_dot[k : k + 1], acc[act][None], tau[None])
            assert s.moment_base[0] == pytest.approx(e @ e.T @ moment, abs=1e-4)  # type: ignore[index]
