"""The closures of N poses solved and differentiated in one compiled loop over the poses.

``planner.model.kinematics`` writes inverse kinematics and its implicit derivatives as numpy
operations on whole arrays, about a hundred of them: at the few to few hundred poses a path
method's grid or a start's refinement evaluates, their fixed cost (about 0.2 ms a call) is most
of a re-plan's kinematics. ``closures`` is the same arithmetic, in the same order, one pose at a
time, compiled by numba (``planner.jit``); ``kinematics`` calls it where numba runs compiled and
keeps its numpy form otherwise (a one-shot command-line plan, where numba is not imported). The
tests hold the two to each other over the workspace.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.jit import compiled

__all__ = ["closures", "forward_closures", "platform_rates"]

FloatArray = NDArray[np.float64]


@compiled
def closures(
    phi: FloatArray,
    u: FloatArray,
    v: FloatArray,
    w: FloatArray,
    cos_alpha2: float,
    signs: FloatArray,
    singular_rho: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Of poses phi (N, 2) [rad], legs' ``u, v, w`` (2, 3), the working mode's ``signs`` (2,):
    theta (N, 2) [rad], the closures' ratios ``c / rho`` (N, 2) (inf where rho <=
    ``singular_rho``), the forward-kinematic margins (N, 2), ``dF / dtheta`` (N, 2), the
    Jacobian (N, 2, 2) and the Hessian (N, 2, 2, 2) of theta(phi); as
    ``kinematics._closures`` and ``differential_kinematics`` compute them."""
    n = phi.shape[0]
    theta, ratio = np.empty((n, 2)), np.empty((n, 2))
    margins, f_theta = np.empty((n, 2)), np.empty((n, 2))
    jac, hess = np.empty((n, 2, 2)), np.empty((n, 2, 2, 2))
    p, p_y, p_x = np.empty(3), np.empty(3), np.empty(3)
    p_yy, p_yx, p_xx = np.empty(3), np.empty(3), np.empty(3)
    t, dt = np.empty(3), np.empty(3)
    for k in range(n):
        cy, sy = math.cos(phi[k, 0]), math.sin(phi[k, 0])
        cx, sx = math.cos(phi[k, 1]), math.sin(phi[k, 1])
        sysx, cysx, sycx, cycx = sy * sx, cy * sx, sy * cx, cy * cx
        for i in range(2):
            if i == 0:  # P_1 = R e_x = (cy, 0, -sy) and its partials
                p[0], p[1], p[2] = cy, 0.0, -sy
                p_y[0], p_y[1], p_y[2] = -sy, 0.0, -cy
                p_x[0], p_x[1], p_x[2] = 0.0, 0.0, 0.0
                p_yy[0], p_yy[1], p_yy[2] = -cy, 0.0, sy
                p_yx[0], p_yx[1], p_yx[2] = 0.0, 0.0, 0.0
                p_xx[0], p_xx[1], p_xx[2] = 0.0, 0.0, 0.0
            else:  # P_2 = R e_y = (sy sx, cx, cy sx)
                p[0], p[1], p[2] = sysx, cx, cysx
                p_y[0], p_y[1], p_y[2] = cysx, 0.0, -sysx
                p_x[0], p_x[1], p_x[2] = sycx, -sx, cycx
                p_yy[0], p_yy[1], p_yy[2] = -sysx, 0.0, -cysx
                p_yx[0], p_yx[1], p_yx[2] = cycx, 0.0, -sycx
                p_xx[0], p_xx[1], p_xx[2] = -sysx, -cx, -cysx
            a = v[i, 0] * p[0] + v[i, 1] * p[1] + v[i, 2] * p[2]
            b = w[i, 0] * p[0] + w[i, 1] * p[1] + w[i, 2] * p[2]
            c = cos_alpha2 - (u[i, 0] * p[0] + u[i, 1] * p[1] + u[i, 2] * p[2])
            rho = math.hypot(a, b)
            r = c / max(rho, singular_rho) if rho > singular_rho else math.inf
            angle = math.atan2(b, a) + signs[i] * math.acos(min(max(r, -1.0), 1.0))
            cos, sin = math.cos(angle), math.sin(angle)
            for j in range(3):
                t[j] = u[i, j] + v[i, j] * cos + w[i, j] * sin
                dt[j] = w[i, j] * cos - v[i, j] * sin
            f_t = dt[0] * p[0] + dt[1] * p[1] + dt[2] * p[2]
            f_y = t[0] * p_y[0] + t[1] * p_y[1] + t[2] * p_y[2]
            f_x = t[0] * p_x[0] + t[1] * p_x[1] + t[2] * p_x[2]
            f_tt = -(a * cos + b * sin)
            f_ty = dt[0] * p_y[0] + dt[1] * p_y[1] + dt[2] * p_y[2]
            f_tx = dt[0] * p_x[0] + dt[1] * p_x[1] + dt[2] * p_x[2]
            f_yy = t[0] * p_yy[0] + t[1] * p_yy[1] + t[2] * p_yy[2]
            f_yx = t[0] * p_yx[0] + t[1] * p_yx[1] + t[2] * p_yx[2]
            f_xx = t[0] * p_xx[0] + t[1] * p_xx[1] + t[2] * p_xx[2]
            j_y, j_x = -f_y / f_t, -f_x / f_t
            theta[k, i], ratio[k, i], f_theta[k, i] = angle, r, f_t
            margins[k, i] = f_y if i == 0 else -f_x
            jac[k, i, 0], jac[k, i, 1] = j_y, j_x
            hess[k, i, 0, 0] = -(f_yy + f_ty * j_y + f_ty * j_y + f_tt * j_y * j_y) / f_t
            cross = -(f_yx + f_ty * j_x + f_tx * j_y + f_tt * j_y * j_x) / f_t
            hess[k, i, 0, 1] = hess[k, i, 1, 0] = cross
            hess[k, i, 1, 1] = -(f_xx + f_tx * j_x + f_tx * j_x + f_tt * j_x * j_x) / f_t
    return theta, ratio, margins, f_theta, jac, hess


@compiled
def forward_closures(
    theta: FloatArray, u: FloatArray, v: FloatArray, w: FloatArray, cos_alpha2: float,
    singular_rho: float,
) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """Of actuator angles theta (N, 2) [rad] and the legs' ``u, v, w`` (2, 3): the poses phi
    (N, 2) [rad] and each closure's ratio ``c / rho`` (N, 2) (closure 1 in phi_y, closure 2
    in phi_x; inf where rho <= ``singular_rho``), as ``kinematics.forward_kinematics``
    computes them (it checks the ratios)."""
    n = theta.shape[0]
    phi, ratio = np.empty((n, 2)), np.empty((n, 2))
    for k in range(n):
        c1, s1 = math.cos(theta[k, 0]), math.sin(theta[k, 0])
        c2, s2 = math.cos(theta[k, 1]), math.sin(theta[k, 1])
        t1x = u[0, 0] + v[0, 0] * c1 + w[0, 0] * s1
        t1z = u[0, 2] + v[0, 2] * c1 + w[0, 2] * s1
        t2x = u[1, 0] + v[1, 0] * c2 + w[1, 0] * s2
        t2y = u[1, 1] + v[1, 1] * c2 + w[1, 1] * s2
        t2z = u[1, 2] + v[1, 2] * c2 + w[1, 2] * s2
        rho = math.hypot(t1x, -t1z)
        r1 = cos_alpha2 / max(rho, singular_rho) if rho > singular_rho else math.inf
        phi_y = -math.atan2(t1z, t1x) - math.acos(min(max(r1, -1.0), 1.0))
        a2 = t2x * math.sin(phi_y) + t2z * math.cos(phi_y)
        rho = math.hypot(t2y, a2)
        r2 = cos_alpha2 / max(rho, singular_rho) if rho > singular_rho else math.inf
        phi[k, 0] = phi_y
        phi[k, 1] = math.atan2(a2, t2y) + math.acos(min(max(r2, -1.0), 1.0))
        ratio[k, 0], ratio[k, 1] = r1, r2
    return phi, ratio


@compiled
def platform_rates(
    jac: FloatArray, hess: FloatArray, theta_dot: FloatArray, theta_ddot: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """phi_dot (N, 2) [rad/s] and phi_ddot (N, 2) [rad/s^2] of actuator rates theta_dot and
    theta_ddot (N, 2) at poses whose Jacobian is ``jac`` (N, 2, 2) and Hessian ``hess``
    (N, 2, 2, 2), as ``kinematics.platform_rates`` computes them."""
    n = jac.shape[0]
    phi_dot, phi_ddot = np.empty((n, 2)), np.empty((n, 2))
    for k in range(n):
        a, b, c, d = jac[k, 0, 0], jac[k, 0, 1], jac[k, 1, 0], jac[k, 1, 1]
        det = a * d - b * c
        g00, g01, g10, g11 = d / det, -b / det, -c / det, a / det
        vy = g00 * theta_dot[k, 0] + g01 * theta_dot[k, 1]
        vx = g10 * theta_dot[k, 0] + g11 * theta_dot[k, 1]
        h0, h1 = hess[k, 0], hess[k, 1]  # theta_ddot - H[phi_dot, phi_dot], per actuator:
        r0 = theta_ddot[k, 0] - (
            h0[0, 0] * vy * vy + h0[0, 1] * vy * vx + h0[1, 0] * vx * vy + h0[1, 1] * vx * vx
        )
        r1 = theta_ddot[k, 1] - (
            h1[0, 0] * vy * vy + h1[0, 1] * vy * vx + h1[1, 0] * vx * vy + h1[1, 1] * vx * vx
        )
        phi_dot[k, 0], phi_dot[k, 1] = vy, vx
        phi_ddot[k, 0] = g00 * r0 + g01 * r1
        phi_ddot[k, 1] = g10 * r0 + g11 * r1
    return phi_dot, phi_ddot
