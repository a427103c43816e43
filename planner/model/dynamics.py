"""Inverse dynamics of the SPM: actuator torques of platform motions, two models.

Both models are written in the platform coordinates ``phi = (phi_y, phi_x)`` as
``Q = M(phi) phi_ddot + c(phi, phi_dot) + g(phi)`` (generalized forces [N m], ``c`` quadratic in
``phi_dot``), and mapped to actuator torques by virtual work, ``tau . theta_dot = Q . phi_dot``,
so ``tau = G^T Q`` with ``G = J^-1 = d phi / d theta`` (paper eq. 28). Links are massless.

- ``paper``: eq. 28, errata 2-4 of docs/model.md corrected: ``Ic = diag(m r^2/4, m r^2/4)``
  times the Euler-angle accelerations, plus a point mass m at the centre of gravity ``h R e_z``, and
  ``(a - g)``. It omits the disk's spin inertia and gyroscopic terms, so it is not
  energy-consistent.
- ``rigid_body``: the exact Lagrangian of a thin disk (mass m, radius r) whose centre of gravity
  is at ``h R e_z``. About the fixed pivot its inertia in body axes is
  ``diag(I1, I1, I3)``, ``I1 = m (r^2/4 + h^2)``, ``I3 = m r^2/2``; with body angular velocity
  ``(phi_x_dot, cos(phi_x) phi_y_dot, -sin(phi_x) phi_y_dot)`` the kinetic energy is
  ``(I1 cos^2(phi_x) + I3 sin^2(phi_x)) phi_y_dot^2 / 2 + I1 phi_x_dot^2 / 2``.
  The two models agree exactly where ``phi_x = 0``.

Potential energy (both): ``V = m g0 h cos(phi_y) cos(phi_x)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.jit import jit_enabled
from planner.model import dynamics_kernel
from planner.model.kinematics import (
    KinematicState,
    actuator_rates,
    as_poses,
    differential_kinematics,
    inverse_jacobian,
    platform_axes,
)
from planner.model.mechanism import DEFAULT_WORKING_MODE, Mechanism, WorkingMode

__all__ = [
    "MODEL_NAMES",
    "DynamicsModel",
    "MotionTerms",
    "PaperModel",
    "PathTorqueCoefficients",
    "RigidBodyModel",
    "actuator_forces",
    "actuator_torque",
    "dynamics_model",
    "generalized_forces",
    "motion_terms",
    "path_torque_coefficients",
    "potential_energy",
]

FloatArray = NDArray[np.float64]


class DynamicsModel(Protocol):
    """Platform dynamics in phi coordinates; every method is vectorised over N poses."""

    @property
    def mech(self) -> Mechanism:
        """The mechanism whose platform this models."""
        ...

    def mass_matrix(self, phi: FloatArray) -> FloatArray:
        """``M(phi)``, shape (N, 2, 2) [kg m^2]."""
        ...

    def velocity_terms(self, phi: FloatArray, phi_dot: FloatArray) -> FloatArray:
        """``c(phi, phi_dot)``, quadratic in phi_dot [rad/s], shape (N, 2) [N m]."""
        ...

    def gravity_terms(self, phi: FloatArray) -> FloatArray:
        """``g(phi) = dV/dphi``, shape (N, 2) [N m]."""
        ...


def potential_energy(phi: FloatArray, mech: Mechanism) -> FloatArray:
    """``V = m g0 h cos(phi_y) cos(phi_x)`` [J] of poses phi (N, 2), shape (N,)."""
    return mech.mass * mech.gravity * mech.cog_height * np.cos(phi[:, 0]) * np.cos(phi[:, 1])


def _gravity_terms(phi: FloatArray, mech: Mechanism) -> FloatArray:
    k = mech.mass * mech.gravity * mech.cog_height
    cy, sy, cx, sx = np.cos(phi[:, 0]), np.sin(phi[:, 0]), np.cos(phi[:, 1]), np.sin(phi[:, 1])
    return np.stack([-k * sy * cx, -k * cy * sx], axis=1)


@dataclass(frozen=True)
class PaperModel:
    """Paper eq. 28, corrected (docs/model.md, errata 2-4)."""

    mech: Mechanism

    def _cog_derivatives(self, phi: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``Gv = d(h R e_z)/dphi`` (N, 3, 2) and its derivatives (N, 3, 2, 2) [m]."""
        _, first, second = platform_axes(phi)  # the COG is h R e_z, the third axis
        h = self.mech.cog_height
        return h * np.swapaxes(first[:, 2], 1, 2), h * np.moveaxis(second[:, 2], -1, 1)

    def mass_matrix(self, phi: FloatArray) -> FloatArray:
        m, r = self.mech.mass, self.mech.radius
        gv, _ = self._cog_derivatives(phi)
        return m * r**2 / 4 * np.eye(2) + m * np.einsum("naj,nak->njk", gv, gv)

    def velocity_terms(self, phi: FloatArray, phi_dot: FloatArray) -> FloatArray:
        gv, dgv = self._cog_derivatives(phi)
        centripetal = np.einsum("najk,nj,nk->na", dgv, phi_dot, phi_dot)  # (dGv/dt) phi_dot
        return self.mech.mass * np.einsum("naj,na->nj", gv, centripetal)

    def gravity_terms(self, phi: FloatArray) -> FloatArray:
        return _gravity_terms(phi, self.mech)


@dataclass(frozen=True)
class RigidBodyModel:
    """Exact Lagrangian of the platform as a rigid thin disk (see the module docstring)."""

    mech: Mechanism

    def _inertias(self) -> tuple[float, float]:
        m, r, h = self.mech.mass, self.mech.radius, self.mech.cog_height
        return m * (r**2 / 4 + h**2), m * r**2 / 2

    def mass_matrix(self, phi: FloatArray) -> FloatArray:
        i1, i3 = self._inertias()
        cx, sx = np.cos(phi[:, 1]), np.sin(phi[:, 1])
        out = np.zeros((len(phi), 2, 2))
        out[:, 0, 0] = i1 * cx**2 + i3 * sx**2
        out[:, 1, 1] = i1
        return out

    def velocity_terms(self, phi: FloatArray, phi_dot: FloatArray) -> FloatArray:
        i1, i3 = self._inertias()
        k = (i3 - i1) * np.sin(phi[:, 1]) * np.cos(phi[:, 1])
        vy, vx = phi_dot[:, 0], phi_dot[:, 1]
        # d/dt(dT/dphi_y_dot) - dT/dphi_y and the same for phi_x
        return np.stack([2.0 * k * vx * vy, -k * vy**2], axis=1)

    def gravity_terms(self, phi: FloatArray) -> FloatArray:
        return _gravity_terms(phi, self.mech)


MODEL_NAMES = ("rigid_body", "paper")
_MODELS: dict[str, type[PaperModel] | type[RigidBodyModel]] = {
    "rigid_body": RigidBodyModel,
    "paper": PaperModel,
}


def dynamics_model(name: str, mech: Mechanism = Mechanism()) -> DynamicsModel:
    """The model called ``name`` (one of MODEL_NAMES) for mechanism ``mech``."""
    try:
        return _MODELS[name](mech)
    except KeyError:
        raise InvalidInput(
            f"unknown dynamics model {name!r}: choose one of {', '.join(MODEL_NAMES)}",
            field="model",
        ) from None


def generalized_forces(
    model: DynamicsModel,
    phi: FloatArray,
    phi_dot: FloatArray,
    phi_ddot: FloatArray,
    gravity: bool = True,
) -> FloatArray:
    """``Q = M phi_ddot + c + g`` [N m], shape (N, 2), for poses and rates of shape (N, 2)."""
    q = _times(model.mass_matrix(phi), phi_ddot) + model.velocity_terms(phi, phi_dot)
    if gravity:
        q = q + model.gravity_terms(phi)
    return q


def actuator_forces(state: KinematicState, q: FloatArray) -> FloatArray:
    """``tau = G^T Q`` [N m], shape (N, 2), for generalized forces Q (N, 2)."""
    g = inverse_jacobian(state.jacobian)
    return _times(np.swapaxes(g, 1, 2), q)


def _times(matrices: FloatArray, vectors: FloatArray) -> FloatArray:
    """Each 2 x 2 matrix (N, 2, 2) times its vector (N, 2), shape (N, 2): written out, several
    times faster than ``einsum`` on these small axes."""
    return matrices[:, :, 0] * vectors[:, 0:1] + matrices[:, :, 1] * vectors[:, 1:2]


def actuator_torque(
    phi: FloatArray,
    phi_dot: FloatArray,
    phi_ddot: FloatArray,
    model: str = "rigid_body",
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    gravity: bool = True,
) -> FloatArray:
    """Actuator torques tau (N, 2) [N m] of platform motion phi [rad], phi_dot [rad/s],
    phi_ddot [rad/s^2], each (N, 2)."""
    phi = as_poses(phi, "phi")
    rates = [
        as_poses(value, name) for value, name in ((phi_dot, "phi_dot"), (phi_ddot, "phi_ddot"))
    ]
    for value, name in zip(rates, ("phi_dot", "phi_ddot"), strict=True):
        if len(value) != len(phi):
            raise InvalidInput(
                f"{name} has {len(value)} rows, phi has {len(phi)}: they must match", field=name
            )
    state = differential_kinematics(phi, mech, mode, field="phi")
    q = generalized_forces(dynamics_model(model, mech), phi, rates[0], rates[1], gravity)
    return actuator_forces(state, q)


@dataclass(frozen=True)
class PathTorqueCoefficients:
    """``tau(s) = A(s) s_ddot + B(s) s_dot^2 + C(s)`` on N path points; each (N, 2) [N m]."""

    a: FloatArray
    b: FloatArray
    c: FloatArray


def path_torque_coefficients(
    phi: FloatArray,
    dphi: FloatArray,
    ddphi: FloatArray,
    model: str = "rigid_body",
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    gravity: bool = True,
    state: KinematicState | None = None,
) -> PathTorqueCoefficients:
    """Torque coefficients along a path phi(s) [rad], phi'(s), phi''(s), each (N, 2).

    With ``phi_dot = phi' s_dot`` and ``phi_ddot = phi' s_ddot + phi'' s_dot^2``:
    ``A = G^T M phi'``, ``B = G^T (M phi'' + c(phi, phi'))``, ``C = G^T g``. ``state``: the
    kinematics at phi, when the caller has it already.
    """
    phi = np.atleast_2d(np.asarray(phi, dtype=float))
    dphi = np.atleast_2d(np.asarray(dphi, dtype=float))
    ddphi = np.atleast_2d(np.asarray(ddphi, dtype=float))
    if state is None:
        state = differential_kinematics(phi, mech, mode, field="path")
    dyn = dynamics_model(model, mech)
    mass = dyn.mass_matrix(phi)
    a = _times(mass, dphi)
    b = _times(mass, ddphi) + dyn.velocity_terms(phi, dphi)
    c = dyn.gravity_terms(phi) if gravity else np.zeros_like(phi)
    return PathTorqueCoefficients(
        a=actuator_forces(state, a), b=actuator_forces(state, b), c=actuator_forces(state, c)
    )


@dataclass(frozen=True)
class MotionTerms:
    """Actuator rates and torques of N platform motions ``phi`` with derivatives ``p1``,
    ``p2`` (in time: phi_dot, phi_ddot; along a path: phi', phi''), each (N, 2):

    - ``theta1 = J p1``, ``theta2 = J p2 + H[p1, p1]`` (theta_dot and theta_ddot, or theta' and
      theta'');
    - ``inertial = G^T M p1`` (a path's A), ``dynamic = G^T (M p2 + c(phi, p1))`` (a path's B,
      in time the torque without gravity), ``static = G^T g`` (C; 0 without gravity) and
      ``total = G^T (M p2 + c + g)`` (in time the mechanism's torque) [N m].
    """

    theta1: FloatArray
    theta2: FloatArray
    inertial: FloatArray
    dynamic: FloatArray
    static: FloatArray
    total: FloatArray


def motion_terms(
    state: KinematicState,
    phi: FloatArray,
    p1: FloatArray,
    p2: FloatArray,
    model: str = "rigid_body",
    mech: Mechanism = Mechanism(),
    gravity: bool = True,
) -> MotionTerms:
    """``MotionTerms`` of poses phi (N, 2) [rad] whose kinematics is ``state``: one compiled
    loop where numba runs compiled (``planner.model.dynamics_kernel``), else the numpy
    functions of this module and of ``kinematics``, the same arithmetic."""
    dyn = dynamics_model(model, mech)
    if jit_enabled():
        weight = mech.mass * mech.gravity * mech.cog_height if gravity else 0.0
        terms = dynamics_kernel.motion_terms(
            phi, p1, p2, state.jacobian, state.hessian, isinstance(dyn, PaperModel),
            mech.mass, mech.radius, mech.cog_height, weight,
        )  # fmt: skip
        return MotionTerms(*terms)
    theta1, theta2 = actuator_rates(state, p1, p2)
    mass = dyn.mass_matrix(phi)
    dynamic = _times(mass, p2) + dyn.velocity_terms(phi, p1)
    gravity_terms = dyn.gravity_terms(phi) if gravity else np.zeros_like(phi)
    return MotionTerms(
        theta1,
        theta2,
        inertial=actuator_forces(state, _times(mass, p1)),
        dynamic=actuator_forces(state, dynamic),
        static=actuator_forces(state, gravity_terms),
        total=actuator_forces(state, dynamic + gravity_terms),
    )
