"""The CasADi model agrees with the numpy model it restates."""

from __future__ import annotations

import numpy as np
import pytest

from planner import WorkingMode, actuator_torque, differential_kinematics, inverse_kinematics
from planner.model.kinematics import actuator_rates, home_closure_ratios
from planner.model.mechanism import TABLE1, Mechanism
from planner.model.symbolic import actuator_state_function, closure_ratio_function
from tests.helpers.workspace import random_workspace_poses


@pytest.mark.parametrize("model", ["rigid_body", "paper"])
@pytest.mark.parametrize("gravity", [True, False])
@pytest.mark.parametrize("mode", [WorkingMode(1, 1), WorkingMode(-1, -1)])
def test_symbolic_state_matches_the_numpy_model(
    model: str, gravity: bool, mode: WorkingMode
) -> None:
    rng = np.random.default_rng(3)
    phi = random_workspace_poses(25, seed=8, mode=mode, box_deg=15.0)
    dphi, ddphi, dddphi = rng.normal(size=(3, 25, 2))
    f = actuator_state_function(model, TABLE1, mode, gravity).map(25)
    theta, theta_dot, theta_ddot, theta_dddot, tau = (
        np.asarray(x).T for x in f(phi.T, dphi.T, ddphi.T, dddphi.T)
    )
    state = differential_kinematics(phi, TABLE1, mode)
    ref_dot, ref_ddot = actuator_rates(state, dphi, ddphi)
    np.testing.assert_allclose(theta, inverse_kinematics(phi, TABLE1, mode), atol=1e-12)
    np.testing.assert_allclose(theta_dot, ref_dot, atol=1e-10)
    np.testing.assert_allclose(theta_ddot, ref_ddot, atol=1e-9)
    np.testing.assert_allclose(
        tau, actuator_torque(phi, dphi, ddphi, model, TABLE1, mode, gravity), atol=1e-10
    )
    # jerk: d/dt of theta_ddot along phi(t) = phi + dphi t + ddphi t^2/2 + dddphi t^3/6
    dt = 1e-5

    def ddtheta(t: float) -> np.ndarray:
        p = phi + dphi * t + ddphi * t**2 / 2 + dddphi * t**3 / 6
        v = dphi + ddphi * t + dddphi * t**2 / 2
        a = ddphi + dddphi * t
        return actuator_rates(differential_kinematics(p, TABLE1, mode), v, a)[1]

    np.testing.assert_allclose(
        theta_dddot, (ddtheta(dt) - ddtheta(-dt)) / (2 * dt), rtol=1e-5, atol=1e-4
    )


def test_closure_ratio_is_one_on_the_boundary() -> None:
    f = closure_ratio_function(Mechanism())
    np.testing.assert_allclose(
        np.asarray(f(np.zeros(2))).ravel(), home_closure_ratios(TABLE1) ** 2, rtol=1e-12
    )
    assert float(np.max(np.asarray(f(np.radians([40.0, 0.0]))))) > 1.0
