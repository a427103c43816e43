"""The SPM model as CasADi expressions, for the planners that build optimisation problems.

The same geometry and dynamics as ``kinematics`` and ``dynamics`` (whose closed forms they
reuse: the leg coefficients, the rotation convention, the two models' M, c and g), written with
CasADi symbols so that Jacobians, the actuator rates and jerk come by automatic differentiation.

The mechanism enters as numbers (``mechanism_parameters``: the legs' coefficients, cos(alpha2)
and the inertial parameters, MECHANISM_PARAMETERS of them), so one function serves every
mechanism: ``parametric_actuator_state_function`` and ``parametric_closure_ratio_function`` take
them as their last argument (an NLP that gets them as parameters is built once for all
mechanisms); ``actuator_state_function`` and ``closure_ratio_function`` are the same functions
with one mechanism's numbers in place.

The actuator rates come from the closures by implicit differentiation: closure i,
``F_i = a cos(theta_i) + b sin(theta_i) - c = 0`` (a, b, c trigonometric polynomials of phi),
differentiated n times along the motion is linear in the n-th rate of theta_i with coefficient
``dF_i/dtheta_i``, so each rate is the rest of that derivative divided by it, the lower rates
substituted. Only theta itself goes through the inverse kinematics (atan2, acos); the
derivatives of the rates, which the collocation NLP takes at every check point, are those of
trigonometric polynomials: the jerk's Jacobian costs 57% of the inverse kinematics'
differentiated three times. Functions are built once per (model, working mode, gravity) and
cached; CasADi symbols never leave this module and the collocation planner's NLP.
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.kinematics import _leg_coefficients
from planner.model.mechanism import Mechanism, WorkingMode

__all__ = [
    "MECHANISM_PARAMETERS",
    "actuator_state_function",
    "closure_ratio_function",
    "mechanism_parameters",
    "parametric_actuator_state_function",
    "parametric_closure_ratio_function",
]

FloatArray = NDArray[np.float64]

# the mechanism as numbers: u, v, w (each (2, 3), row by row), cos(alpha2), mass [kg],
# radius [m], cog_height [m], gravity [m/s^2]
MECHANISM_PARAMETERS = 3 * 6 + 1 + 4


def mechanism_parameters(mech: Mechanism) -> FloatArray:
    """The numbers (MECHANISM_PARAMETERS,) by which ``mech`` enters the parametric functions:
    the legs' coefficients ``u, v, w`` of ``T_i = u_i + v_i cos(theta_i) + w_i sin(theta_i)``
    (``kinematics._leg_coefficients``), cos(alpha2), then mass, radius, cog_height, gravity."""
    legs = np.concatenate([c.ravel() for c in _leg_coefficients(mech)])
    inertial = [mech.mass, mech.radius, mech.cog_height, mech.gravity]
    return np.concatenate([legs, [math.cos(mech.alpha2)], inertial])


def _rot_y(a: ca.SX) -> ca.SX:
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def _rot_x(a: ca.SX) -> ca.SX:
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


@lru_cache(maxsize=1)
def _leg_pattern() -> tuple[bool, ...]:
    """Which of the legs' 18 coefficients are not zero by the geometry (for every alpha1 and
    beta: their zeros are the axes'), so that the parametric functions leave the others out
    as the numeric ones fold them away."""
    probes = [Mechanism(alpha1=a, beta=b) for a, b in ((0.4, 0.6), (0.7, 0.5))]
    values = np.stack([mechanism_parameters(m)[:18] for m in probes])
    kept = np.asarray((np.abs(values) > 1e-12).any(axis=0), dtype=bool)
    return tuple(bool(x) for x in kept.tolist())


def _closure_terms(phi: ca.SX, mech: ca.SX) -> list[tuple[ca.SX, ca.SX, ca.SX]]:
    """``(a, b, c)`` of ``a cos(theta_i) + b sin(theta_i) = c`` for both legs, of the
    mechanism's numbers ``mech`` (``mechanism_parameters``)."""
    legs = ca.vertcat(*(mech[n] if kept else 0 for n, kept in enumerate(_leg_pattern())))
    u, v, w = (ca.reshape(legs[6 * k : 6 * k + 6], 3, 2).T for k in range(3))
    cos_alpha2 = mech[18]
    r = _rot_y(phi[0]) @ _rot_x(phi[1])
    points = [r[:, 0], r[:, 1]]  # P1 = R e_x, P2 = R e_y
    return [
        (
            ca.dot(v[i, :].T, points[i]),
            ca.dot(w[i, :].T, points[i]),
            cos_alpha2 - ca.dot(u[i, :].T, points[i]),
        )
        for i in range(2)
    ]


def _inverse_kinematics(phi: ca.SX, mech: ca.SX, mode: WorkingMode) -> ca.SX:
    thetas = []
    for (a, b, c), sign in zip(_closure_terms(phi, mech), (mode.leg1, mode.leg2), strict=True):
        # clipped so that a trial point of the optimiser outside the workspace stays finite; the
        # problem's closure constraints keep the solution inside, where the clip is inactive
        ratio = ca.fmin(ca.fmax(c / ca.sqrt(a**2 + b**2), -1.0), 1.0)
        thetas.append(ca.atan2(b, a) + sign * ca.acos(ratio))
    return ca.vertcat(*thetas)


def _generalized_forces(
    model: str, phi: ca.SX, dphi: ca.SX, ddphi: ca.SX, mech: ca.SX, gravity: bool
) -> ca.SX:
    """``Q = M phi_ddot + c + g`` of ``dynamics.RigidBodyModel`` / ``PaperModel``."""
    m, r, h, g0 = mech[19], mech[20], mech[21], mech[22]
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


def _implicit_rates(
    phi: ca.SX, platform: tuple[ca.SX, ca.SX, ca.SX], mech: ca.SX, theta: ca.SX
) -> list[ca.SX]:
    """theta_dot, theta_ddot, theta_dddot (each (2,)) of the platform's rates ``platform``
    (phi_dot, phi_ddot, phi_dddot) at phi, by implicit differentiation of the closures
    (module docstring) at the angles ``theta`` (the inverse kinematics of phi)."""
    th = [ca.SX.sym(f"theta_{n}", 2) for n in range(4)]  # theta and its first three rates
    terms = _closure_terms(phi, mech)
    closure = ca.vertcat(
        *(a * ca.cos(th[0][i]) + b * ca.sin(th[0][i]) - c for i, (a, b, c) in enumerate(terms))
    )
    slope = ca.vertcat(*(ca.jacobian(closure[i], th[0][i]) for i in range(2)))  # dF_i/dtheta_i
    state = ca.vertcat(th[0], th[1], th[2], phi, platform[0], platform[1])
    rates = ca.vertcat(th[1], th[2], th[3], *platform)
    derivative, found = closure, list[ca.SX]()
    for n in range(1, 4):
        derivative = ca.jtimes(derivative, state, rates)  # d^n F / dt^n
        rest = ca.substitute(derivative, th[n], ca.SX.zeros(2))  # without its theta^(n) term
        for k in range(n - 1, 0, -1):  # the lower rates, found already, in place
            rest = ca.substitute(rest, th[k], found[k - 1])
        found.append(-rest / slope)
    return [ca.substitute(rate, th[0], theta) for rate in found]


@lru_cache(maxsize=32)
def parametric_actuator_state_function(
    model: str, mode: WorkingMode, gravity: bool = True
) -> ca.Function:
    """``f(phi, phi_dot, phi_ddot, phi_dddot, mech) -> (theta, theta_dot, theta_ddot,
    theta_dddot, tau)`` for the mechanism of the numbers ``mech`` (MECHANISM_PARAMETERS,).

    All other arguments and results are 2-vectors: [rad], [rad/s], [rad/s^2], [rad/s^3], [N m].
    """
    phi, dphi, ddphi, dddphi = (ca.SX.sym(name, 2) for name in ("phi", "dphi", "ddphi", "dddphi"))
    mech = ca.SX.sym("mech", MECHANISM_PARAMETERS)
    theta = _inverse_kinematics(phi, mech, mode)
    jac = ca.jacobian(theta, phi)
    theta_dot, theta_ddot, theta_dddot = _implicit_rates(phi, (dphi, ddphi, dddphi), mech, theta)
    q = _generalized_forces(model, phi, dphi, ddphi, mech, gravity)
    tau = ca.solve(jac.T, q)  # tau = G^T Q with G = J^-1
    return ca.Function(
        "actuator_state",
        [phi, dphi, ddphi, dddphi, mech],
        [theta, theta_dot, theta_ddot, theta_dddot, tau],
        ["phi", "phi_dot", "phi_ddot", "phi_dddot", "mech"],
        ["theta", "theta_dot", "theta_ddot", "theta_dddot", "tau"],
    )


@lru_cache(maxsize=32)
def actuator_state_function(
    model: str, mech: Mechanism, mode: WorkingMode, gravity: bool = True
) -> ca.Function:
    """``f(phi, phi_dot, phi_ddot, phi_dddot) -> (theta, theta_dot, theta_ddot, theta_dddot, tau)``
    of ``mech``: ``parametric_actuator_state_function`` with its numbers in place.

    All arguments and results are 2-vectors: [rad], [rad/s], [rad/s^2], [rad/s^3], [N m].
    """
    f = parametric_actuator_state_function(model, mode, gravity)
    args = [ca.SX.sym(name, 2) for name in ("phi", "dphi", "ddphi", "dddphi")]
    out = f(*args, ca.DM(mechanism_parameters(mech)))
    return ca.Function(
        "actuator_state",
        args,
        list(out),
        ["phi", "phi_dot", "phi_ddot", "phi_dddot"],
        ["theta", "theta_dot", "theta_ddot", "theta_dddot", "tau"],
    )


@lru_cache(maxsize=1)
def parametric_closure_ratio_function() -> ca.Function:
    """``f(phi, mech) -> (c / rho)^2`` of both closures of the mechanism of the numbers
    ``mech``; a pose is reachable where both are <= 1."""
    phi = ca.SX.sym("phi", 2)
    mech = ca.SX.sym("mech", MECHANISM_PARAMETERS)
    ratios = [c**2 / (a**2 + b**2) for a, b, c in _closure_terms(phi, mech)]
    return ca.Function("closure_ratio", [phi, mech], [ca.vertcat(*ratios)])


@lru_cache(maxsize=32)
def closure_ratio_function(mech: Mechanism) -> ca.Function:
    """``f(phi) -> (c / rho)^2`` of both closures of ``mech``; a pose is reachable where both
    are <= 1."""
    phi = ca.SX.sym("phi", 2)
    ratio = parametric_closure_ratio_function()(phi, ca.DM(mechanism_parameters(mech)))
    return ca.Function("closure_ratio", [phi], [ratio])
