"""Closed-form inverse and forward kinematics, Jacobians and second-order terms.

Conventions: platform orientation ``phi = (phi_y, phi_x)`` [rad], ``R = Ry(phi_y) Rx(phi_x)``;
actuator angles ``theta = (theta1, theta2)`` [rad]. Every function is vectorised over N poses:
``phi`` and ``theta`` have shape (N, 2).

Each leg's distal joint is linear in (cos, sin) of its actuator angle,
``T_i(theta_i) = u_i + v_i cos(theta_i) + w_i sin(theta_i)``, so closure i,
``T_i . P_i(phi) = cos(alpha2)``, reads ``a cos(theta_i) + b sin(theta_i) = c`` with
``a = v_i . P_i``, ``b = w_i . P_i``, ``c = cos(alpha2) - u_i . P_i`` and is solved by atan2
(paper eqs. 11-14 corrected: errata 1). Forward kinematics solves closure 1 for phi_y, then
closure 2 for phi_x, in the same way (paper eqs. 16 and 18, with atan2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput, Unreachable
from planner.jit import jit_enabled
from planner.model.closure_kernel import closures, forward_closures
from planner.model.closure_kernel import platform_rates as compiled_platform_rates
from planner.model.mechanism import DEFAULT_WORKING_MODE, Mechanism, WorkingMode
from planner.model.rotations import AXIS_X, AXIS_Y, axis_rotation

__all__ = [
    "KinematicState",
    "Linkage",
    "actuator_path",
    "actuator_rates",
    "as_poses",
    "closure_residuals",
    "condition_number",
    "differential_kinematics",
    "forward_kinematics",
    "home_closure_ratios",
    "inverse_jacobian",
    "inverse_kinematics",
    "jacobian",
    "linkage",
    "platform_axes",
    "platform_rates",
    "reachable",
]

FloatArray = NDArray[np.float64]

E_X = np.array([1.0, 0.0, 0.0])
E_Y = np.array([0.0, 1.0, 0.0])
E_Z = np.array([0.0, 0.0, 1.0])

SINGULAR_RHO = 1e-12  # below this |(a, b)| a closure no longer fixes its angle
CLOSURE_SLACK = 1e-12  # |c / rho| up to 1 + this is rounding and is clipped to 1
# forward kinematics' two closures, as its errors name them
PHI_Y_CLOSURE = "T1 . P1 = cos(alpha2) in phi_y"
PHI_X_CLOSURE = "T2 . P2 = cos(alpha2) in phi_x"


def as_poses(values: object, field: str) -> FloatArray:
    """``values`` as a finite float array of shape (N, 2), else InvalidInput naming ``field``."""
    array = np.asarray(values, dtype=float)
    if array.ndim == 1 and array.shape == (2,):
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != 2:
        raise InvalidInput(f"{field} must have shape (N, 2), got {array.shape}", field=field)
    finite = np.isfinite(array)
    if not finite.all():
        i = int(np.flatnonzero(~finite.all(axis=1))[0])
        raise InvalidInput(
            f"{field}[{i}] = {array[i].tolist()} is not finite", field=field, index=i
        )
    return array


def _legs(mech: Mechanism) -> tuple[tuple[FloatArray, int, float, FloatArray], ...]:
    """Each leg's ``T_i = A Rot(axis, sense theta_i) q``: (A, axis, sense, q), leg 1 first.

    A is the fixed rotation before the actuated one (the actuator's axis is ``A e_axis``) and
    q the lower link's far end before it turns (at angle alpha1 from ``e_axis``).
    """
    return (
        # T1 = Ry(beta) Rx(theta1) Ry(-alpha1) e_x
        (axis_rotation(AXIS_Y, mech.beta), AXIS_X, 1.0, axis_rotation(AXIS_Y, -mech.alpha1) @ E_X),
        # T2 = Rx(-beta) Ry(-theta2) Rx(alpha1) e_y: Ry(-theta) has K -> -K
        (axis_rotation(AXIS_X, -mech.beta), AXIS_Y, -1.0, axis_rotation(AXIS_X, mech.alpha1) @ E_Y),
    )


@lru_cache(maxsize=64)
def _leg_coefficients(mech: Mechanism) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``u, v, w`` of ``T_i = u_i + v_i cos(theta_i) + w_i sin(theta_i)``, each shape (2, 3).

    From ``Rot(theta) = I + sin K + (1 - cos) K^2``: ``u = A (I + K^2) q``, ``v = -A K^2 q``,
    ``w = A K q`` with A the fixed rotation before the actuated one and q the vector after it.
    """
    u, v, w = [], [], []
    for before, axis, sense, q in _legs(mech):
        k = axis_rotation(axis, 0.0, order=1)  # = K
        k2 = k @ k
        u.append(before @ (q + k2 @ q))
        v.append(-before @ (k2 @ q))
        w.append(sense * before @ (k @ q))
    return np.array(u), np.array(v), np.array(w)


def platform_axes(phi: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The platform's axes ``R e_x, R e_y, R e_z`` and their partial derivatives, in closed form.

    With ``R = Ry(phi_y) Rx(phi_x)``: ``R e_x = (cy, 0, -sy)``, ``R e_y = (sy sx, cx, cy sx)``,
    ``R e_z = (sy cx, -sx, cy cx)``. Returns axes (N, 3, 3) with ``axes[:, k]`` the k-th axis,
    first derivatives (N, 3, 2, 3) ``[:, k, j] = d axis_k / d phi_j`` and second derivatives
    (N, 3, 2, 2, 3) ``[:, k, j, l] = d2 axis_k / d phi_j d phi_l``.
    """
    n = len(phi)
    cy, sy = np.cos(phi[:, 0]), np.sin(phi[:, 0])
    cx, sx = np.cos(phi[:, 1]), np.sin(phi[:, 1])
    axes = np.zeros((n, 3, 3))
    axes[:, 0, 0], axes[:, 0, 2] = cy, -sy
    axes[:, 1, 0], axes[:, 1, 1], axes[:, 1, 2] = sy * sx, cx, cy * sx
    axes[:, 2, 0], axes[:, 2, 1], axes[:, 2, 2] = sy * cx, -sx, cy * cx
    first = np.zeros((n, 3, 2, 3))
    first[:, 0, 0, 0], first[:, 0, 0, 2] = -sy, -cy  # d/dphi_y
    first[:, 1, 0, 0], first[:, 1, 0, 2] = cy * sx, -sy * sx
    first[:, 2, 0, 0], first[:, 2, 0, 2] = cy * cx, -sy * cx
    first[:, 1, 1] = axes[:, 2]  # d/dphi_x of R e_y is R e_z ...
    first[:, 2, 1] = -axes[:, 1]  # ... and of R e_z is -R e_y
    second = np.zeros((n, 3, 2, 2, 3))
    second[:, :, 0, 0] = axes * np.array([-1.0, 0.0, -1.0])  # d2/dphi_y2
    second[:, :, 0, 1] = first[:, :, 1] * np.array([1.0, 0.0, 1.0])  # d2/dphi_y dphi_x ...
    second[:, :, 0, 1, 0] = first[:, :, 1, 2]  # ... = Ry' applied to d/dphi_x: (z, 0, -x)
    second[:, :, 0, 1, 2] = -first[:, :, 1, 0]
    second[:, :, 1, 0] = second[:, :, 0, 1]
    second[:, 1:, 1, 1] = -axes[:, 1:]  # d2/dphi_x2
    return axes, first, second


Components = tuple[FloatArray, ...]
"""A vector per leg: its x, y and z components, each (2, N), row i for leg i."""


def _point_partials(phi: FloatArray, second: bool = False) -> tuple[Components, ...]:
    """The closures' platform points ``P_1 = R e_x``, ``P_2 = R e_y`` and their partials.

    Returns ``P, dP/dphi_y, dP/dphi_x`` and, with ``second``, ``d2P/dphi_y2, d2P/dphi_y dphi_x,
    d2P/dphi_x2``, each as ``Components``: ``R e_x = (cy, 0, -sy)``, ``R e_y = (sy sx, cx, cy sx)``
    written out, leg-major, so that every later step is one array operation for both legs on
    contiguous (2, N) arrays (the hot path of every plan and of every dense check).
    """
    cy, sy = np.cos(phi[:, 0]), np.sin(phi[:, 0])
    cx, sx = np.cos(phi[:, 1]), np.sin(phi[:, 1])
    sysx, cysx, sycx, cycx = sy * sx, cy * sx, sy * cx, cy * cx
    zero = np.zeros_like(cy)
    p = (np.stack([cy, sysx]), np.stack([zero, cx]), np.stack([-sy, cysx]))
    zeros = np.zeros_like(p[0])
    p_y = (np.stack([-sy, cysx]), zeros, np.stack([-cy, -sysx]))
    p_x = (np.stack([zero, sycx]), np.stack([zero, -sx]), np.stack([zero, cycx]))  # P_1: none
    if not second:
        return p, p_y, p_x
    p_yy = (-p[0], zeros, -p[2])
    p_yx = (np.stack([zero, cycx]), zeros, np.stack([zero, -sycx]))
    p_xx = (np.stack([zero, -sysx]), np.stack([zero, -cx]), np.stack([zero, -cysx]))
    return p, p_y, p_x, p_yy, p_yx, p_xx


def _dot(x: Components, y: Components) -> FloatArray:
    """Each leg's dot product of two per-leg vectors, shape (2, N)."""
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


def _leg_vectors(coefficients: FloatArray) -> Components:
    """The per-leg constant vectors ``coefficients`` (2, 3) as ``Components`` of shape (2, 1)."""
    return coefficients[:, 0:1], coefficients[:, 1:2], coefficients[:, 2:3]


def _leg_frames(cos: FloatArray, sin: FloatArray, mech: Mechanism) -> tuple[Components, ...]:
    """``T_i = u + v cos + w sin`` and ``T_i' = w cos - v sin`` of the actuator angles' cos and
    sin, each (2, N), leg-major."""
    u, v, w = (_leg_vectors(k) for k in _leg_coefficients(mech))
    t = tuple(u[k] + v[k] * cos + w[k] * sin for k in range(3))
    return t, tuple(w[k] * cos - v[k] * sin for k in range(3))


@dataclass(frozen=True)
class _Closures:
    """Both closures ``F_i = T_i(theta_i) . P_i(phi) - cos(alpha2)`` at N poses, leg-major: every
    array (2, N), row i for leg i. ``theta`` is the working mode's root (clipped where a closure
    has no real one); ``f_*`` are F's partials, ``f_t`` in theta_i, ``f_y`` and ``f_x`` in phi;
    the second-order ones (None unless asked for) in theta twice, theta and phi, and phi twice."""

    ratio: FloatArray
    theta: FloatArray
    f_t: FloatArray
    f_y: FloatArray
    f_x: FloatArray
    f_tt: FloatArray | None = None
    f_ty: FloatArray | None = None
    f_tx: FloatArray | None = None
    f_yy: FloatArray | None = None
    f_yx: FloatArray | None = None
    f_xx: FloatArray | None = None

    @property
    def margins(self) -> FloatArray:
        """``(dF1/dphi_y, -dF2/dphi_x)``, shape (N, 2): forward kinematics takes, of each
        closure's two roots, the one where this is positive (the home pose's). Where one of them
        reaches zero, the platform meets a forward-kinematic (Type II) singularity: ``d phi / d
        theta`` is unbounded and the assembly mode can switch."""
        return np.stack([self.f_y[0], -self.f_x[1]], axis=1)


def _closures(
    phi: FloatArray, mech: Mechanism, mode: WorkingMode, second: bool = False
) -> _Closures:
    """The closures of poses phi (N, 2) [rad], solved for theta; with ``second`` also their
    second partials. Nothing is validated here (``_solve`` does)."""
    points = _point_partials(phi, second)
    p, p_y, p_x = points[:3]
    u, v, w = (_leg_vectors(k) for k in _leg_coefficients(mech))
    a, b = _dot(v, p), _dot(w, p)
    c = np.cos(mech.alpha2) - _dot(u, p)
    ratio = _closure_ratio(a, b, c)
    signs = mode.signs[:, None]
    theta = np.arctan2(b, a) + signs * np.arccos(np.clip(ratio, -1.0, 1.0))
    cos, sin = np.cos(theta), np.sin(theta)
    t, dt = _leg_frames(cos, sin, mech)
    terms = _Closures(ratio, theta, _dot(dt, p), _dot(t, p_y), _dot(t, p_x))
    if not second:
        return terms
    p_yy, p_yx, p_xx = points[3:]
    return replace(
        terms,
        f_tt=-(a * cos + b * sin),  # T'' . P = -(v cos + w sin) . P
        f_ty=_dot(dt, p_y),
        f_tx=_dot(dt, p_x),
        f_yy=_dot(t, p_yy),
        f_yx=_dot(t, p_yx),
        f_xx=_dot(t, p_xx),
    )


def home_closure_ratios(mech: Mechanism) -> FloatArray:
    """``c / rho`` of both closures at the home pose; |value| <= 1 where it is reachable."""
    return _closures(np.zeros((1, 2)), mech, DEFAULT_WORKING_MODE).ratio[:, 0]


def _closure_ratio(a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    rho = np.hypot(a, b)
    return np.where(rho > SINGULAR_RHO, c / np.maximum(rho, SINGULAR_RHO), np.inf)


def reachable(
    phi: FloatArray, mech: Mechanism = Mechanism(), mode: WorkingMode = DEFAULT_WORKING_MODE
) -> NDArray[np.bool_]:
    """Whether each pose (N, 2) [rad] lies in the workspace, shape (N,).

    In the workspace both closures have a real solution and the platform is in the assembly mode
    of the home pose (the one forward kinematics returns): see ``_Closures.margins``.
    """
    phi = np.atleast_2d(np.asarray(phi, dtype=float))
    if jit_enabled():  # the same closures, one pose at a time (closure_kernel)
        u, v, w = _leg_coefficients(mech)
        _, ratio, margins, *_ = closures(
            phi, u, v, w, float(np.cos(mech.alpha2)), _signs(mode), SINGULAR_RHO
        )
    else:
        terms = _closures(phi, mech, mode)
        ratio, margins = terms.ratio.T, terms.margins
    solvable = np.all(np.abs(ratio) <= 1.0 + CLOSURE_SLACK, axis=1)
    return solvable & np.all(margins > SINGULAR_RHO, axis=1)


def _actuator_points(theta: FloatArray, mech: Mechanism) -> FloatArray:
    """``T_i(theta_i)``, shape (N, 2, 3)."""
    u, v, w = _leg_coefficients(mech)
    cos, sin = np.cos(theta)[..., None], np.sin(theta)[..., None]
    return u[None] + v[None] * cos + w[None] * sin


@dataclass(frozen=True)
class Linkage:
    """Where the mechanism's links are at N poses: unit vectors from the spherical centre.

    actuator_axes: (2, 3) the actuators' axes ``A_i`` (fixed in the base); joints: (N, 2, 3)
    the joints ``T_i`` between each leg's lower link (``A_i . T_i = cos(alpha1)``) and upper
    link (``T_i . P_i = cos(alpha2)``, closure i); platform: (N, 3, 3) the platform's axes
    ``R e_x, R e_y, R e_z`` (``platform[:, k]`` the k-th; ``P_1 = R e_x``, ``P_2 = R e_y``);
    theta: (N, 2) [rad] the actuator angles that place the joints.
    """

    actuator_axes: FloatArray
    joints: FloatArray
    platform: FloatArray
    theta: FloatArray


def linkage(
    phi: FloatArray,
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    field: str = "orientations",
) -> Linkage:
    """The base, legs and platform of poses phi (N, 2) [rad] as unit vectors (``Linkage``): the
    working mode's inverse kinematics placed on the legs. Raises Unreachable as
    ``inverse_kinematics`` does."""
    phi = as_poses(phi, field)
    theta = np.ascontiguousarray(_solve(phi, mech, mode, field).theta.T)
    axes = np.array([before[:, axis] for before, axis, _, _ in _legs(mech)])  # A e_axis
    return Linkage(axes, _actuator_points(theta, mech), platform_axes(phi)[0], theta)


def _check_ratio(ratio: FloatArray, values: FloatArray, field: str, what: str) -> None:
    bad = ~(np.abs(ratio) <= 1.0 + CLOSURE_SLACK)
    if bad.any():
        i, leg = (int(k) for k in np.argwhere(bad)[0])
        raise Unreachable(
            f"{field}[{i}] = ({np.degrees(values[i, 0]):.6g}, {np.degrees(values[i, 1]):.6g}) deg "
            f"is unreachable: closure {leg + 1} ({what.format(leg=leg + 1)}) needs |c / rho| <= 1, "
            f"got {ratio[i, leg]:.9g}",
            field=field,
            index=i,
        )


def inverse_kinematics(
    phi: FloatArray,
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    field: str = "orientations",
) -> FloatArray:
    """Actuator angles theta (N, 2) [rad] of platform orientations phi (N, 2) [rad].

    Raises Unreachable naming the first pose index and the closure without a real solution.
    """
    phi = as_poses(phi, field)
    if jit_enabled():
        return _compiled_closures(phi, mech, mode, field, derivatives=False)[0]
    return np.ascontiguousarray(_solve(phi, mech, mode, field).theta.T)


def _solve(
    phi: FloatArray, mech: Mechanism, mode: WorkingMode, field: str, second: bool = False
) -> _Closures:
    """The closures of validated poses phi (N, 2) (``_closures``), else Unreachable naming the
    first pose without a real root or beyond a forward-kinematic singularity."""
    terms = _closures(phi, mech, mode, second)
    _check_closures(terms.ratio.T, terms.margins, phi, field)
    return terms


def _check_closures(ratio: FloatArray, margins: FloatArray, phi: FloatArray, field: str) -> None:
    """Unreachable naming the first of poses phi (N, 2) whose closure has no real root (its
    ``ratio`` (N, 2) beyond 1) or that lies beyond a forward-kinematic singularity (its
    ``margins`` (N, 2), ``_Closures.margins``, not positive)."""
    _check_ratio(ratio, phi, field, "T{leg} . P{leg} = cos(alpha2)")
    bad = ~(margins > SINGULAR_RHO)
    if bad.any():
        i, leg = (int(k) for k in np.argwhere(bad)[0])
        raise Unreachable(
            f"{field}[{i}] = ({np.degrees(phi[i, 0]):.6g}, {np.degrees(phi[i, 1]):.6g}) deg "
            f"is unreachable: it lies beyond the forward-kinematic singularity of closure "
            f"{leg + 1} (d F{leg + 1} / d phi_{'yx'[leg]} changes sign there, so the platform "
            f"would have to switch assembly mode)",
            field=field,
            index=i,
        )


def _compiled_closures(
    phi: FloatArray, mech: Mechanism, mode: WorkingMode, field: str, derivatives: bool = True
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """theta (N, 2), J (N, 2, 2) and H (N, 2, 2, 2) of validated poses phi (N, 2) by the
    compiled loop (``planner.model.closure_kernel``), checked as ``_solve`` checks theta and,
    for the ``derivatives``, as ``differential_kinematics`` checks its own."""
    u, v, w = _leg_coefficients(mech)
    theta, ratio, margins, f_theta, jac, hess = closures(
        phi, u, v, w, float(np.cos(mech.alpha2)), _signs(mode), SINGULAR_RHO
    )
    _check_closures(ratio, margins, phi, field)
    if derivatives:
        _check_singular(f_theta, phi, field)
    return theta, jac, hess


@lru_cache(maxsize=8)
def _signs(mode: WorkingMode) -> FloatArray:
    return np.asarray(mode.signs, dtype=float)


def forward_kinematics(
    theta: FloatArray, mech: Mechanism = Mechanism(), field: str = "actuators"
) -> FloatArray:
    """Platform orientations phi (N, 2) [rad] of actuator angles theta (N, 2) [rad].

    Closure 1 fixes phi_y: ``T1x cos(phi_y) - T1z sin(phi_y) = cos(alpha2)``; closure 2 then fixes
    phi_x: ``T2y cos(phi_x) + (T2x sin(phi_y) + T2z cos(phi_y)) sin(phi_x) = cos(alpha2)``. Of
    each pair of roots the one through the home pose is taken (the platform's assembly mode).
    Raises Unreachable naming the first index whose closure has no real solution.
    """
    theta = as_poses(theta, field)
    ca2 = np.cos(mech.alpha2)
    if jit_enabled():  # the same arithmetic, one pose at a time (closure_kernel)
        phi, ratio = forward_closures(theta, *_leg_coefficients(mech), float(ca2), SINGULAR_RHO)
        if not np.all(np.abs(ratio) <= 1.0 + CLOSURE_SLACK):  # named as below: phi_y's first
            zero = np.zeros(len(theta))
            _check_ratio(np.stack([ratio[:, 0], zero], axis=1), theta, field, PHI_Y_CLOSURE)
            _check_ratio(np.stack([zero, ratio[:, 1]], axis=1), theta, field, PHI_X_CLOSURE)
        return phi
    t = _actuator_points(theta, mech)
    t1, t2 = t[:, 0], t[:, 1]
    # phi_y = -atan2(T1z, T1x) - arccos(cos(alpha2) / rho1)
    ratio1 = _closure_ratio(t1[:, 0], -t1[:, 2], np.full(len(theta), ca2))
    ratio = np.stack([ratio1, np.zeros_like(ratio1)], axis=1)
    _check_ratio(ratio, theta, field, PHI_Y_CLOSURE)
    phi_y = -np.arctan2(t1[:, 2], t1[:, 0]) - np.arccos(np.clip(ratio1, -1.0, 1.0))
    a2 = t2[:, 0] * np.sin(phi_y) + t2[:, 2] * np.cos(phi_y)
    b2 = t2[:, 1]
    ratio2 = _closure_ratio(b2, a2, np.full(len(theta), ca2))
    ratio = np.stack([np.zeros_like(ratio2), ratio2], axis=1)
    _check_ratio(ratio, theta, field, PHI_X_CLOSURE)
    phi_x = np.arctan2(a2, b2) + np.arccos(np.clip(ratio2, -1.0, 1.0))
    return np.stack([phi_y, phi_x], axis=1)


def closure_residuals(
    phi: FloatArray, theta: FloatArray, mech: Mechanism = Mechanism()
) -> FloatArray:
    """``T_i(theta_i) . P_i(phi) - cos(alpha2)`` for N pose pairs, shape (N, 2)."""
    phi, theta = np.atleast_2d(phi), np.atleast_2d(theta)
    t, _ = _leg_frames(np.cos(theta.T), np.sin(theta.T), mech)
    return (_dot(t, _point_partials(phi)[0]) - np.cos(mech.alpha2)).T


@dataclass(frozen=True)
class KinematicState:
    """Actuator angles and the derivatives of the map phi -> theta at N poses.

    theta: (N, 2) [rad]; jacobian: (N, 2, 2), ``J[n, i, j] = d theta_i / d phi_j`` [-];
    hessian: (N, 2, 2, 2), ``H[n, i, j, k] = d2 theta_i / d phi_j d phi_k`` [1/rad].
    """

    theta: FloatArray
    jacobian: FloatArray
    hessian: FloatArray


def differential_kinematics(
    phi: FloatArray,
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    field: str = "orientations",
) -> KinematicState:
    """theta, J and H at poses phi (N, 2) [rad], by implicit differentiation of the closures.

    With ``F_i(theta_i, phi) = T_i . P_i - cos(alpha2)``: ``J_ij = -F_phi_j / F_theta`` and
    ``H_ijk = -(F_phi_j phi_k + F_theta phi_j J_ik + F_theta phi_k J_ij + F_theta theta J_ij J_ik)
    / F_theta``, every partial being a dot product of T_i's and P_i's derivatives.
    """
    phi = as_poses(phi, field)
    if jit_enabled():
        theta, jac, hess = _compiled_closures(phi, mech, mode, field)
        return KinematicState(theta=theta, jacobian=jac, hessian=hess)
    f = _solve(phi, mech, mode, field, second=True)
    f_tt = f.f_tt
    assert f_tt is not None and f.f_ty is not None and f.f_tx is not None
    assert f.f_yy is not None and f.f_yx is not None and f.f_xx is not None
    _check_singular(f.f_t.T, phi, field)
    j_y, j_x = -f.f_y / f.f_t, -f.f_x / f.f_t

    def second(f_jk: FloatArray, f_tj: FloatArray, f_tk: FloatArray, j_j: FloatArray,
               j_k: FloatArray) -> FloatArray:  # fmt: skip
        return -(f_jk + f_tj * j_k + f_tk * j_j + f_tt * j_j * j_k) / f.f_t

    n = len(phi)
    jac, hess = np.empty((n, 2, 2)), np.empty((n, 2, 2, 2))
    jac[:, :, 0], jac[:, :, 1] = j_y.T, j_x.T
    hess[:, :, 0, 0] = second(f.f_yy, f.f_ty, f.f_ty, j_y, j_y).T
    hess[:, :, 0, 1] = hess[:, :, 1, 0] = second(f.f_yx, f.f_ty, f.f_tx, j_y, j_x).T
    hess[:, :, 1, 1] = second(f.f_xx, f.f_tx, f.f_tx, j_x, j_x).T
    return KinematicState(theta=np.ascontiguousarray(f.theta.T), jacobian=jac, hessian=hess)


def _check_singular(f_theta: FloatArray, phi: FloatArray, field: str) -> None:
    bad = np.abs(f_theta) <= SINGULAR_RHO
    if bad.any():
        i, leg = (int(k) for k in np.argwhere(bad)[0])
        raise Unreachable(
            f"{field}[{i}] = ({np.degrees(phi[i, 0]):.6g}, {np.degrees(phi[i, 1]):.6g}) deg is on "
            f"the workspace boundary: leg {leg + 1} is singular (d closure / d theta = 0)",
            field=field,
            index=i,
        )


def jacobian(
    phi: FloatArray, mech: Mechanism = Mechanism(), mode: WorkingMode = DEFAULT_WORKING_MODE
) -> FloatArray:
    """``J = d theta / d phi`` at poses phi (N, 2) [rad], shape (N, 2, 2)."""
    return differential_kinematics(phi, mech, mode).jacobian


def inverse_jacobian(jac: FloatArray) -> FloatArray:
    """``G = J^-1 = d phi / d theta`` (the paper's G_phi, eq. 20), shape (N, 2, 2).

    The 2x2 inverse in closed form, ``[[d, -b], [-c, a]] / (a d - b c)``: about ten times
    faster than ``np.linalg.inv`` on a stack, the same to rounding (J is well conditioned in
    the workspace, cond < 10 in the interior, and singular only at its Type II boundary, where
    ``inverse_kinematics`` has refused the pose already)."""
    jac = np.asarray(jac, dtype=float)
    a, b, c, d = jac[..., 0, 0], jac[..., 0, 1], jac[..., 1, 0], jac[..., 1, 1]
    det = a * d - b * c
    inv = np.empty_like(jac)
    inv[..., 0, 0], inv[..., 0, 1] = d / det, -b / det
    inv[..., 1, 0], inv[..., 1, 1] = -c / det, a / det
    return inv


def condition_number(jac: FloatArray) -> FloatArray:
    """2-norm condition number of each Jacobian (N, 2, 2), shape (N,) (paper Fig. 18)."""
    return np.linalg.cond(jac)


def actuator_rates(
    state: KinematicState, phi_dot: FloatArray, phi_ddot: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """theta_dot (N, 2) [rad/s] and theta_ddot (N, 2) [rad/s^2] of platform rates.

    ``theta_dot = J phi_dot``, ``theta_ddot = J phi_ddot + H[phi_dot, phi_dot]`` (written out
    over the 2 x 2 entries: several times faster than ``einsum`` on these small axes; H is
    symmetric in its last two).
    """
    j, h = state.jacobian, state.hessian
    vy, vx = phi_dot[:, 0:1], phi_dot[:, 1:2]
    theta_dot = j[:, :, 0] * vy + j[:, :, 1] * vx
    quadratic = h[:, :, 0, 0] * vy**2 + 2.0 * h[:, :, 0, 1] * vy * vx + h[:, :, 1, 1] * vx**2
    theta_ddot = j[:, :, 0] * phi_ddot[:, 0:1] + j[:, :, 1] * phi_ddot[:, 1:2] + quadratic
    return theta_dot, theta_ddot


def platform_rates(
    state: KinematicState, theta_dot: FloatArray, theta_ddot: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """phi_dot (N, 2) [rad/s] and phi_ddot (N, 2) [rad/s^2] of actuator rates (paper eq. 22).

    ``phi_dot = G theta_dot``, ``phi_ddot = G (theta_ddot - H[phi_dot, phi_dot])``.
    """
    if jit_enabled():  # the same arithmetic, one pose at a time (closure_kernel)
        return compiled_platform_rates(state.jacobian, state.hessian, theta_dot, theta_ddot)
    g = inverse_jacobian(state.jacobian)
    phi_dot = np.einsum("nij,nj->ni", g, theta_dot)
    quadratic = np.einsum("nijk,nj,nk->ni", state.hessian, phi_dot, phi_dot)
    return phi_dot, np.einsum("nij,nj->ni", g, theta_ddot - quadratic)


def actuator_path(
    phi: FloatArray,
    dphi: FloatArray,
    ddphi: FloatArray,
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """theta(s), theta'(s), theta''(s), each (N, 2), of a path phi(s), phi'(s), phi''(s) (N, 2).

    The chain rule is the same as for time: ``theta' = J phi'`` and
    ``theta'' = J phi'' + H[phi', phi']``.
    """
    state = differential_kinematics(phi, mech, mode)
    dtheta, ddtheta = actuator_rates(state, np.asarray(dphi, float), np.asarray(ddphi, float))
    return state.theta, dtheta, ddtheta
