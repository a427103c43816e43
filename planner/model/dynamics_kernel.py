"""Actuator rates and torques of N platform motions in one compiled loop over the poses.

``planner.model.dynamics`` writes the actuator rates (``actuator_rates``), the platform
dynamics (``mass_matrix``, ``velocity_terms``, ``gravity_terms``) and their map to the
actuators (``actuator_forces``) as numpy operations on whole arrays, some fifty of them: at the
tens to hundreds of poses a path method's grid, a dense check's segment or a re-plan's bound
evaluates, their fixed cost (about 0.2 ms a call) is most of the time. ``motion_terms`` is the
same arithmetic, one pose at a time, compiled by numba (``planner.jit``);
``dynamics.motion_terms`` calls it where numba runs compiled and composes the numpy functions
otherwise. The tests hold the two to each other over the workspace, for both models.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.jit import compiled

__all__ = ["motion_terms"]

FloatArray = NDArray[np.float64]


@compiled
def motion_terms(
    phi: FloatArray,
    p1: FloatArray,
    p2: FloatArray,
    jac: FloatArray,
    hess: FloatArray,
    paper: bool,
    mass: float,
    radius: float,
    cog_height: float,
    weight_moment: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Of poses phi (N, 2) [rad], their first and second derivatives p1, p2 (N, 2) (in time or
    along a path) and the Jacobian (N, 2, 2) and Hessian (N, 2, 2, 2) of theta(phi): ``J p1``,
    ``J p2 + H[p1, p1]``, ``G^T M p1``, ``G^T (M p2 + c(phi, p1))``, ``G^T g`` and
    ``G^T (M p2 + c + g)``, each (N, 2), with ``G = J^-1``. ``paper``: the paper's model, else
    the rigid body's; ``weight_moment`` = m g0 h [N m] (0 without gravity)."""
    n = phi.shape[0]
    theta1, theta2 = np.empty((n, 2)), np.empty((n, 2))
    inertial, dynamic = np.empty((n, 2)), np.empty((n, 2))
    static, total = np.empty((n, 2)), np.empty((n, 2))
    m, h = mass, cog_height
    rim = m * radius**2 / 4  # the paper's disk inertia; the rigid body's I1 and I3:
    i1, i3 = m * (radius**2 / 4 + h**2), m * radius**2 / 2
    for k in range(n):
        vy, vx, ay, ax = p1[k, 0], p1[k, 1], p2[k, 0], p2[k, 1]
        for i in range(2):
            theta1[k, i] = jac[k, i, 0] * vy + jac[k, i, 1] * vx
            h00, h01, h11 = hess[k, i, 0, 0], hess[k, i, 0, 1], hess[k, i, 1, 1]
            quadratic = h00 * vy**2 + 2.0 * h01 * vy * vx + h11 * vx**2
            theta2[k, i] = jac[k, i, 0] * ay + jac[k, i, 1] * ax + quadratic
        cy, sy = math.cos(phi[k, 0]), math.sin(phi[k, 0])
        cx, sx = math.cos(phi[k, 1]), math.sin(phi[k, 1])
        if paper:  # G_v = h d(R e_z)/dphi and its derivatives (dynamics.PaperModel)
            gy0, gy1, gy2 = h * (cy * cx), 0.0, h * (-sy * cx)
            gx0, gx1, gx2 = h * (-sy * sx), h * -cx, h * (-cy * sx)
            m00 = rim + m * (gy0 * gy0 + gy1 * gy1 + gy2 * gy2)
            m01 = m * (gy0 * gx0 + gy1 * gx1 + gy2 * gx2)
            m11 = rim + m * (gx0 * gx0 + gx1 * gx1 + gx2 * gx2)
            m10 = m01
            yy0, yy1, yy2 = h * (-sy * cx), 0.0, h * (-cy * cx)
            yx0, yx1, yx2 = h * (-cy * sx), 0.0, h * (sy * sx)
            xx0, xx1, xx2 = h * (-sy * cx), h * sx, h * (-cy * cx)
            vv, vw, ww = vy * vy, vy * vx, vx * vx
            a0 = yy0 * vv + yx0 * vw + yx0 * vw + xx0 * ww
            a1 = yy1 * vv + yx1 * vw + yx1 * vw + xx1 * ww
            a2 = yy2 * vv + yx2 * vw + yx2 * vw + xx2 * ww
            c0 = m * (gy0 * a0 + gy1 * a1 + gy2 * a2)
            c1 = m * (gx0 * a0 + gx1 * a1 + gx2 * a2)
        else:  # the rigid body's (dynamics.RigidBodyModel)
            m00, m01, m10, m11 = i1 * cx**2 + i3 * sx**2, 0.0, 0.0, i1
            spin = (i3 - i1) * sx * cx
            c0, c1 = 2.0 * spin * vx * vy, -spin * vy**2
        g0, g1 = -weight_moment * sy * cx, -weight_moment * cy * sx
        d0, d1 = m00 * ay + m01 * ax + c0, m10 * ay + m11 * ax + c1
        j00, j01, j10, j11 = jac[k, 0, 0], jac[k, 0, 1], jac[k, 1, 0], jac[k, 1, 1]
        det = j00 * j11 - j01 * j10
        t00, t01, t10, t11 = j11 / det, -j10 / det, -j01 / det, j00 / det  # G^T
        e0, e1 = m00 * vy + m01 * vx, m10 * vy + m11 * vx
        inertial[k, 0], inertial[k, 1] = t00 * e0 + t01 * e1, t10 * e0 + t11 * e1
        dynamic[k, 0], dynamic[k, 1] = t00 * d0 + t01 * d1, t10 * d0 + t11 * d1
        static[k, 0], static[k, 1] = t00 * g0 + t01 * g1, t10 * g0 + t11 * g1
        q0, q1 = d0 + g0, d1 + g1
        total[k, 0], total[k, 1] = t00 * q0 + t01 * q1, t10 * q0 + t11 * q1
    return theta1, theta2, inertial, dynamic, static, total
