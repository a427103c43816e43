"""The SPM model as CasADi expressions, for the planners that build optimisation problems.

The same geometry and dynamics as ``kinematics`` and ``dynamics`` (whose closed forms they
reuse: the leg coefficients, the rotation convention, the two models' M, c and g), written with
CasADi symbols so that Jacobians, the actuator rates and jerk come by automatic differentiation.
Functions are built once per (model, mechanism, working mode, gravity) and cached; CasADi
symbols never leave this module and ``planners/collocation.py``.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

from planner.errors import InvalidInput
from planner.model.kinematics import _leg_coefficients
from planner.model.mechanism import Mechanism, WorkingMode

__all__ = ["actuator_state_function", "closure_ratio_function"]


def _rot_y(a: ca.SX) -> ca.SX:
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def _rot_x(a: ca.SX) -> ca.SX:
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def _closure_terms(phi: ca.SX, mech: Mechanism) -> list[tuple[ca.SX, ca.SX, ca.SX]]:
    """``(a, b, c)`` of ``a cos(theta_i) + b sin(theta_i) = c`` for both legs."""
    u, v, w = _leg_coefficients(mech)
    r = _rot_y(phi[0]) @ _rot_x(phi[1])
    points = [r[:, 0], r[:, 1]]  # P1 = R e_x, P2 = R e_y
    return [
        (
            ca.dot(ca.DM(v[i]), points[i]),
            ca.dot(ca.DM(w[i]), points[i]),
            ca.cos(mech.alpha2) - ca.dot(ca.DM(u[i]), points[i]),
        )
        for i in range(2)
    ]


def _inverse_kinematics(phi: ca.SX, mech: Mechanism, mode: WorkingMode) -> ca.SX:
    thetas = []
    for (a, b, c), sign in zip(_closure_terms(phi, mech), (mode.leg1, mode.leg2), strict=True):
        # clipped so that a trial point of the optimiser outside the workspace stays finite; the
        # problem's closure constraints keep the solution inside, where the clip is inactive
        ratio = ca.fmin(ca.fmax(c / ca.sqrt(a**2 + b**2), -1.0), 1.0)
        thetas.append(ca.atan2(b, a) + sign * ca.acos(ratio))
    return ca.vertcat(*thetas)


def _generalized_forces(
    model: str, phi: ca.SX, dphi: ca.SX, ddphi: ca.SX, mech: Mechanism, gravity: bool
) -> ca.SX:
    """``Q = M phi_ddot + c + g`` of ``dynamics.RigidBodyModel`` / ``PaperModel``."""
    m, r, h, g0 = mech.mass, mech.radius, mech.cog_height, mech.gravity
    cy, sy, cx, sx = ca.cos(phi[0]), ca.sin(phi[0]), ca.cos(phi[1]), ca.sin(phi[1])
    grav = ca.vertcat(-m * g0 * h * sy * cx, -m * g0 * h * cy * sx) if gravity else ca.SX.zeros(2)
    if model == "rigid_body":
        i1, i3 = m * (r**2 / 4 + h**2), m * r**2 / 2
        k = (i3 - i1) * sx * cx
        mass = ca.diag(ca.vertcat(i1 * cx**2 + i3 * sx**2, i1))
        velocity = ca.vertcat(2 * k * dphi[1] * dphi[0], -k * dphi[0] ** 2)
    elif model == "paper":
        cog = h * (_rot_y(phi[0]) @ _rot_x(phi[1]))[:, 2]
        gv = ca.jacobian(cog, phi)
        mass = m * r**2 / 4 * ca.SX.eye(2) + m * gv.T @ gv
        velocity = m * gv.T @ (ca.jacobian(gv @ dphi, phi) @ dphi)
    else:
        raise InvalidInput(f"unknown dynamics model {model!r}", field="model")
    return mass @ ddphi + velocity + grav


@lru_cache(maxsize=32)
def actuator_state_function(
    model: str, mech: Mechanism, mode: WorkingMode, gravity: bool = True
) -> ca.Function:
    """``f(phi, phi_dot, phi_ddot, phi_dddot) -> (theta, theta_dot, theta_ddot, theta_dddot, tau)``.

    All arguments and results are 2-vectors: [rad], [rad/s], [rad/s^2], [rad/s^3], [N m].
    """
    phi, dphi, ddphi, dddphi = (ca.SX.sym(name, 2) for name in ("phi", "dphi", "ddphi", "dddphi"))
    theta = _inverse_kinematics(phi, mech, mode)
    jac = ca.jacobian(theta, phi)
    theta_dot = jac @ dphi
    theta_ddot = ca.jacobian(theta_dot, phi) @ dphi + jac @ ddphi
    state = ca.vertcat(phi, dphi, ddphi)
    theta_dddot = ca.jacobian(theta_ddot, state) @ ca.vertcat(dphi, ddphi, dddphi)
    q = _generalized_forces(model, phi, dphi, ddphi, mech, gravity)
    tau = ca.solve(jac.T, q)  # tau = G^T Q with G = J^-1
    return ca.Function(
        "actuator_state",
        [phi, dphi, ddphi, dddphi],
        [theta, theta_dot, theta_ddot, theta_dddot, tau],
        ["phi", "phi_dot", "phi_ddot", "phi_dddot"],
        ["theta", "theta_dot", "theta_ddot", "theta_dddot", "tau"],
    )


@lru_cache(maxsize=32)
def closure_ratio_function(mech: Mechanism) -> ca.Function:
    """``f(phi) -> (c / rho)^2`` of both closures; a pose is reachable where both are <= 1."""
    phi = ca.SX.sym("phi", 2)
    ratios = [c**2 / (a**2 + b**2) for a, b, c in _closure_terms(phi, mech)]
    return ca.Function("closure_ratio", [phi], [ca.vertcat(*ratios)])
