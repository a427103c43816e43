"""The mechanism as a sensor (paper Sections 1, 3.3, 5): orientation, angular velocity, moment.

From measured actuator angles theta [rad] and rates theta_dot [rad/s] (N, 2), optionally
accelerations theta_ddot [rad/s^2] and torques tau [N m] (N, 2):

- orientation: ``phi = FK(theta)`` (the home assembly mode);
- Euler-angle rates ``phi_dot = G theta_dot`` (``G = J^-1``) and, with accelerations,
  ``phi_ddot = G (theta_ddot - H[phi_dot, phi_dot])``;
- angular velocity of the platform, in base coordinates
  ``omega = phi_y_dot e_y + phi_x_dot Ry(phi_y) e_x`` and in platform (body) coordinates
  ``R^T omega = (phi_x_dot, cos(phi_x) phi_y_dot, -sin(phi_x) phi_y_dot)``;
- external moment on the platform (torque sensor): by virtual work, actuator torques tau and
  an external moment M (base coordinates) satisfy ``J^T tau + E^T M = Q(phi, phi_dot,
  phi_ddot)`` with ``E = [e_y, Ry(phi_y) e_x]`` (``omega = E phi_dot``) and Q the model's
  generalized forces, which the model's torques ``tau_model = G^T Q`` balance alone. So
  ``E^T M = -J^T (tau - tau_model)``. E's columns are orthonormal, so the moment seen is
  ``M = -E J^T (tau - tau_model)``; its component along ``Ry(phi_y) e_z``, normal to both
  joint axes of the centre's universal joint, is carried by that joint and is not observable.

The condition number of J comes with every sample: near a singularity (large values) the
rates and the moment are ill-determined and a caller should discard the sample.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.dynamics import actuator_forces, dynamics_model, generalized_forces
from planner.model.kinematics import (
    as_poses,
    condition_number,
    differential_kinematics,
    forward_kinematics,
    platform_rates,
)
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode

__all__ = [
    "BRANCH_TOLERANCE",
    "Sensed",
    "angular_velocity",
    "external_moment",
    "joint_axes",
    "sense",
]

FloatArray = NDArray[np.float64]

BRANCH_TOLERANCE = 1e-6  # [rad] |IK(FK(theta)) - theta| above this: theta is not of the mode


@dataclass(frozen=True)
class Sensed:
    """What the sensor reads from N samples (SI units; module docstring).

    phi, phi_dot: (N, 2) [rad], [rad/s]; omega_base, omega_body: (N, 3) [rad/s];
    condition_number: (N,) [-]; phi_ddot: (N, 2) [rad/s^2] with accelerations; model_torque
    (N, 2) [N m], moment_base and moment_platform (N, 3) [N m] with accelerations and torques.
    """

    phi: FloatArray
    phi_dot: FloatArray
    omega_base: FloatArray
    omega_body: FloatArray
    condition_number: FloatArray
    phi_ddot: FloatArray | None = None
    model_torque: FloatArray | None = None
    moment_base: FloatArray | None = None
    moment_platform: FloatArray | None = None


def joint_axes(phi: FloatArray) -> FloatArray:
    """``E = [e_y, Ry(phi_y) e_x]`` (N, 3, 2): the universal joint's axes in base coordinates,
    ``omega = E phi_dot``."""
    out = np.zeros((len(phi), 3, 2))
    out[:, 1, 0] = 1.0
    out[:, 0, 1], out[:, 2, 1] = np.cos(phi[:, 0]), -np.sin(phi[:, 0])
    return out


def angular_velocity(phi: FloatArray, phi_dot: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The platform's angular velocity (N, 3) [rad/s] in base and in platform coordinates, of
    orientations phi (N, 2) [rad] and Euler-angle rates phi_dot (N, 2) [rad/s]."""
    base = np.einsum("nij,nj->ni", joint_axes(phi), phi_dot)
    cx, sx = np.cos(phi[:, 1]), np.sin(phi[:, 1])
    body = np.stack([phi_dot[:, 1], cx * phi_dot[:, 0], -sx * phi_dot[:, 0]], axis=1)
    return base, body


def external_moment(
    phi: FloatArray, jacobian: FloatArray, torque_excess: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The external moment on the platform (N, 3) [N m], in base and platform coordinates, of
    ``tau - tau_model`` (N, 2) [N m] at orientations phi (N, 2) with ``J`` (N, 2, 2)."""
    generalized = -np.einsum("nji,nj->ni", jacobian, torque_excess)  # -J^T (tau - tau_model)
    base = np.einsum("nij,nj->ni", joint_axes(phi), generalized)
    cy, sy = np.cos(phi[:, 0]), np.sin(phi[:, 0])
    cx, sx = np.cos(phi[:, 1]), np.sin(phi[:, 1])
    # R^T m with R = Ry(phi_y) Rx(phi_x): first Ry^T, then Rx^T.
    x = cy * base[:, 0] - sy * base[:, 2]
    z = sy * base[:, 0] + cy * base[:, 2]
    platform = np.stack([x, cx * base[:, 1] + sx * z, -sx * base[:, 1] + cx * z], axis=1)
    return base, platform


def _rows(values: object, field: str, count: int) -> FloatArray:
    array = as_poses(values, field)
    if len(array) != count:
        raise InvalidInput(
            f"{field} has {len(array)} items but actuators has {count}: they must have equal "
            "lengths",
            field=field,
            index=min(len(array), count),
        )
    return array


def _check_branch(theta: FloatArray, theta_ik: FloatArray, mode: WorkingMode) -> None:
    gap = np.abs(np.angle(np.exp(1j * (theta - theta_ik))))
    bad = np.flatnonzero(~(gap <= BRANCH_TOLERANCE).all(axis=1))
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(
            f"actuators[{i}] = ({np.degrees(theta[i, 0]):.6g}, {np.degrees(theta[i, 1]):.6g}) deg "
            f"is not an assembly of working mode ({mode.leg1:+d}, {mode.leg2:+d}): that mode "
            f"reaches its orientation at ({np.degrees(theta_ik[i, 0]):.6g}, "
            f"{np.degrees(theta_ik[i, 1]):.6g}) deg",
            field="actuators",
            index=i,
        )


def sense(
    theta: object,
    theta_dot: object,
    theta_ddot: object | None = None,
    torque: object | None = None,
    model: str = "rigid_body",
    mech: Mechanism = TABLE1,
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    gravity: bool = True,
) -> Sensed:
    """Orientation, rates, angular velocity and, with accelerations and torques, the external
    moment, of N measured samples (module docstring). Torques need accelerations (the model's
    torques for the motion depend on them): InvalidInput naming ``accelerations`` otherwise.
    Raises Unreachable where FK has no solution, InvalidInput where a sample is not of ``mode``.
    """
    angles = as_poses(theta, "actuators")
    n = len(angles)
    rates = _rows(theta_dot, "rates", n)
    accelerations = None if theta_ddot is None else _rows(theta_ddot, "accelerations", n)
    torques = None if torque is None else _rows(torque, "torques", n)
    if torques is not None and accelerations is None:
        raise InvalidInput(
            "torques need accelerations: the model's torques for the motion depend on theta_ddot "
            "(give zeros for a quasi-static reading)",
            field="accelerations",
        )
    model_of = dynamics_model(model, mech)
    phi = forward_kinematics(angles, mech, "actuators")
    state = differential_kinematics(phi, mech, mode, field="actuators")
    _check_branch(angles, state.theta, mode)
    phi_dot, phi_ddot = platform_rates(
        state, rates, np.zeros_like(rates) if accelerations is None else accelerations
    )
    omega_base, omega_body = angular_velocity(phi, phi_dot)
    sensed = Sensed(phi, phi_dot, omega_base, omega_body, condition_number(state.jacobian))
    if accelerations is None:
        return sensed
    if torques is None:
        return replace(sensed, phi_ddot=phi_ddot)
    q = generalized_forces(model_of, phi, phi_dot, phi_ddot, gravity)
    tau_model = actuator_forces(state, q)
    moment_base, moment_platform = external_moment(phi, state.jacobian, torques - tau_model)
    return Sensed(
        phi, phi_dot, omega_base, omega_body, sensed.condition_number,
        phi_ddot, tau_model, moment_base, moment_platform,
    )  # fmt: skip
