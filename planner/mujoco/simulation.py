"""The mechanism in MuJoCo: assembly, the rigid limit of its forward dynamics, and replay.

``mujoco`` is an optional dependency (``pip install 'spm-planner[sim]'``), imported when a
``Simulation`` is built. The model is ``planner.mujoco.mjcf``'s text.

Two properties of MuJoCo's constraint model matter for an exact comparison (MuJoCo docs,
Computation, "Soft constraints"): the constraint force is soft, ``a1 + d (b v + k r) =
(1 - d) a0``, so even at ``d = 0.9999`` the loops give way by 1e-4 of the unconstrained
acceleration; and the solver works with ``J qacc``, leaving out the constraints' bias
acceleration ``Jdot v`` (it "does not actually compute the acceleration term"), which the
position feedback of ``solref`` corrects over time instead. ``rigid_acceleration`` takes
MuJoCo's ``qacc`` to the rigid limit with MuJoCo's own quantities: with ``e = J qacc + Jdot v``
(``mj_jacSite``, ``mj_jacDot``) it subtracts ``M^-1 J^T (J M^-1 J^T)^+ e`` (``mj_solveM``), the
one correction in the span of the constraint forces that makes ``J qacc* = -Jdot v`` hold.
The result is exact rigid constrained dynamics of MuJoCo's multibody model (its mass matrix,
bias forces and gravity), affine in the actuator torques.

A drive (``MjcfOptions.drive``) keeps it affine except for its dry friction: MuJoCo's
``frictionloss`` is a constraint whose force ``f`` is clipped to ``|f| <= coulomb``, so
``inverse_dynamics`` solves the affine part with friction disabled and then finds the side
of each actuator's friction bound at which MuJoCo's forward dynamics reproduce the
accelerations (``FRICTION_SIDE_ITERATIONS``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import SolverFailed
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.mujoco.mjcf import (
    ACTUATOR_JOINTS,
    LINK_BODIES,
    LOOP_SITES,
    PASSIVE_JOINTS,
    PLATFORM_JOINTS,
    MjcfOptions,
    mjcf,
)

__all__ = [
    "ASSEMBLY_TOLERANCE",
    "Simulation",
    "import_mujoco",
    "orientation_error",
    "platform_angles",
    "stiffen_loops",
]

FloatArray = NDArray[np.float64]

ASSEMBLY_TOLERANCE = 1e-13  # [m] largest loop-closure residual an assembly must reach
ASSEMBLY_ITERATIONS = 50  # Gauss-Newton iterations before an assembly fails
PSEUDO_INVERSE_RCOND = 1e-10  # relative cut-off of J M^-1 J^T's redundant directions
FRICTION_SIDE_ITERATIONS = 4  # trials of the friction bound's side per inverse dynamics
FRICTION_AT_BOUND = 1e-9  # relative: |f| >= (1 - this) coulomb is a friction at its bound
FRICTION_AT_REST = 1e-6  # relative: |f| <= this coulomb holds a joint that needs no friction


def import_mujoco() -> Any:
    """The ``mujoco`` module, or ImportError saying how to install it."""
    try:
        import mujoco
    except ImportError as error:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the MuJoCo checks need the optional dependency mujoco: pip install 'spm-planner[sim]'"
        ) from error
    return mujoco


def stiffen_loops(model: Any) -> None:
    """Scale the loops' constraint regulariser by the platform's inertia, not the links'.

    MuJoCo regularises a constraint by ``R = (1 - d) / d * diagApprox`` with ``diagApprox`` of
    a connect the sum of its two bodies' ``body_invweight0`` (their mean inverse inertia at
    qpos0). Links of negligible mass have a huge inverse inertia, so ``R`` lets the loops give
    way by centimetres under the platform's load (the soft constraint leaks 1e-4 of the links'
    acceleration). Giving every link body the platform's ``body_invweight0`` (the body whose
    load the loops carry) keeps MuJoCo's soft model and makes it as stiff as the platform's
    scale asks. A drive's dry friction (``frictionloss``) is regularised in the same way by its
    joint's ``dof_invweight0``, which the links' make huge too: each actuator joint gets at most
    the platform's rotational one. Apply it to a model compiled from ``planner.mujoco.mjcf``
    text before making data.
    """
    platform = model.body("platform").id
    for name in LINK_BODIES:
        model.body_invweight0[model.body(name).id] = model.body_invweight0[platform]
    rotational = model.body_invweight0[platform][1]
    for name in ACTUATOR_JOINTS:
        dof = int(model.joint(name).dofadr[0])
        model.dof_invweight0[dof] = min(model.dof_invweight0[dof], rotational)


def platform_angles(rot: FloatArray) -> FloatArray:
    """``(phi_y, phi_x)`` [rad] of rotation matrices ``Ry(phi_y) Rx(phi_x)`` (N, 3, 3), (N, 2).

    ``R e_x = (cy, 0, -sy)`` and ``R e_y = (sy sx, cx, cy sx)``, ``R e_z = (sy cx, -sx, cy cx)``.
    """
    return np.stack(
        [np.arctan2(-rot[:, 2, 0], rot[:, 0, 0]), np.arctan2(-rot[:, 1, 2], rot[:, 1, 1])], axis=1
    )


def orientation_error(rot: FloatArray, phi: FloatArray) -> FloatArray:
    """Angle [rad] of the rotation between each ``rot`` (N, 3, 3) and ``Ry(phi_y) Rx(phi_x)``
    of ``phi`` (N, 2): ``2 asin(|R1 - R2|_F / (2 sqrt 2))``, accurate for small angles."""
    from planner.model.rotations import AXIS_X, AXIS_Y, axis_rotation

    ref = axis_rotation(AXIS_Y, phi[:, 0]) @ axis_rotation(AXIS_X, phi[:, 1])
    norm = np.linalg.norm(rot - ref, axis=(1, 2))
    return np.asarray(2.0 * np.arcsin(np.clip(norm / (2.0 * math.sqrt(2.0)), 0.0, 1.0)))


@dataclass(frozen=True)
class Dofs:
    """Indices into qpos and qvel (the model's joints are all hinges, so they coincide)."""

    platform: tuple[int, int]
    actuators: tuple[int, int]
    free: tuple[int, int, int, int]  # the coordinates an assembly solves for, theta held


class Simulation:
    """One MuJoCo model and data of the mechanism, and the operations the checks use.

    Angles [rad], rates [rad/s], accelerations [rad/s^2], torques and moments [N m]; a moment
    is in base coordinates and acts on the platform. ``coulomb`` (2,) [N m]: the actuator
    joints' dry friction (``frictionloss``, from ``MjcfOptions.drive``).
    """

    def __init__(
        self,
        mech: Mechanism = TABLE1,
        mode: WorkingMode = DEFAULT_WORKING_MODE,
        options: MjcfOptions = MjcfOptions(),
    ) -> None:
        self.mujoco = import_mujoco()
        self.mech, self.mode, self.options = mech, mode, options
        self.model = self.mujoco.MjModel.from_xml_string(mjcf(mech, mode, options))
        stiffen_loops(self.model)
        self.data = self.mujoco.MjData(self.model)
        adr = {self.model.joint(n).name: int(self.model.joint(n).qposadr[0]) for n in range(6)}
        plat = tuple(adr[n] for n in PLATFORM_JOINTS)
        act = tuple(adr[n] for n in ACTUATOR_JOINTS)
        passive = tuple(adr[n] for n in PASSIVE_JOINTS)
        self.dofs = Dofs((plat[0], plat[1]), (act[0], act[1]), (*plat, *passive))  # type: ignore[arg-type]
        self._sites = [(self.model.site(a).id, self.model.site(b).id) for a, b in LOOP_SITES]
        self._platform_body = self.model.body("platform").id
        self.nv = int(self.model.nv)
        self.coulomb = np.array([self.model.dof_frictionloss[i] for i in act], dtype=float)

    # --- positions and velocities -------------------------------------------------------

    def _position_stage(self) -> None:
        self.mujoco.mj_kinematics(self.model, self.data)
        self.mujoco.mj_comPos(self.model, self.data)

    def loop_residual(self) -> tuple[FloatArray, FloatArray]:
        """Loop-closure residual ``tip - axis point`` (6,) [m] and its Jacobian (6, nv) at the
        current qpos (after the position stage)."""
        residual = np.empty(6)
        jac = np.zeros((6, self.nv))
        jp_a, jp_b = np.zeros((3, self.nv)), np.zeros((3, self.nv))
        for k, (a, b) in enumerate(self._sites):
            residual[3 * k : 3 * k + 3] = self.data.site_xpos[a] - self.data.site_xpos[b]
            self.mujoco.mj_jacSite(self.model, self.data, jp_a, None, a)
            self.mujoco.mj_jacSite(self.model, self.data, jp_b, None, b)
            jac[3 * k : 3 * k + 3] = jp_a - jp_b
        return residual, jac

    def assemble(self, theta: FloatArray, guess: FloatArray | None = None) -> FloatArray:
        """Close the loops with the actuators at ``theta`` (2,): Gauss-Newton on MuJoCo's loop
        residual over (phi_y, phi_x, psi1, psi2) from ``guess`` (nq,) (default: qpos0).

        Leaves qpos set and returns the platform's ``(phi_y, phi_x)`` read from its frame.
        Raises SolverFailed if the residual does not fall below ASSEMBLY_TOLERANCE.
        """
        qpos = np.array(self.model.qpos0 if guess is None else guess, dtype=float)
        qpos[list(self.dofs.actuators)] = theta
        free = list(self.dofs.free)
        for _ in range(ASSEMBLY_ITERATIONS):
            self.data.qpos[:] = qpos
            self._position_stage()
            residual, jac = self.loop_residual()
            if np.abs(residual).max() <= ASSEMBLY_TOLERANCE:
                return self.platform_orientation()
            step = np.linalg.lstsq(jac[:, free], residual, rcond=None)[0]
            qpos[free] -= step
        raise SolverFailed(
            f"MuJoCo assembly at theta = {np.degrees(theta).tolist()} deg did not converge: "
            f"loop residual {np.abs(residual).max():.3g} m",
            field="theta",
        )

    def platform_orientation(self) -> FloatArray:
        """``(phi_y, phi_x)`` [rad] of the platform body's frame (``xmat``), shape (2,)."""
        rot = self.data.xmat[self._platform_body].reshape(1, 3, 3)
        return platform_angles(rot)[0]

    def platform_rotation(self) -> FloatArray:
        """The platform body's rotation matrix in base coordinates, shape (3, 3)."""
        return np.array(self.data.xmat[self._platform_body].reshape(3, 3))

    def set_state(
        self, theta: FloatArray, theta_dot: FloatArray, guess: FloatArray | None = None
    ) -> None:
        """qpos assembled at ``theta`` and qvel with ``J qvel = 0`` at ``theta_dot``, both (2,)."""
        self.assemble(theta, guess)
        _, jac = self.loop_residual()
        free, act = list(self.dofs.free), list(self.dofs.actuators)
        qvel = np.zeros(self.nv)
        qvel[act] = theta_dot
        qvel[free] = np.linalg.lstsq(jac[:, free], -jac[:, act] @ theta_dot, rcond=None)[0]
        self.data.qvel[:] = qvel
        self.data.qacc_warmstart[:] = 0.0

    # --- dynamics -----------------------------------------------------------------------

    def _loop_bias(self) -> FloatArray:
        """``Jdot v`` of the loop residual (6,) [m/s^2] (after mj_forward)."""
        bias = np.empty(6)
        jd_a, jd_b = np.zeros((3, self.nv)), np.zeros((3, self.nv))
        for k, (a, b) in enumerate(self._sites):
            for jd, site in ((jd_a, a), (jd_b, b)):
                body = int(self.model.site_bodyid[site])
                self.mujoco.mj_jacDot(
                    self.model, self.data, jd, None, self.data.site_xpos[site], body
                )
            bias[3 * k : 3 * k + 3] = (jd_a - jd_b) @ self.data.qvel
        return bias

    def _apply(self, torque: FloatArray, moment: FloatArray | None) -> None:
        self.data.ctrl[:] = torque
        self.data.xfrc_applied[:] = 0.0
        if moment is not None:
            self.data.xfrc_applied[self._platform_body, 3:] = moment

    def engine_acceleration(
        self, torque: FloatArray, moment: FloatArray | None = None
    ) -> FloatArray:
        """MuJoCo's ``qacc`` (nv,) as its integrator uses it (the soft constraints), at the
        current state with actuator ``torque`` (2,) [N m] and ``moment`` (3,) [N m]."""
        self._apply(torque, moment)
        self.mujoco.mj_forward(self.model, self.data)
        return np.array(self.data.qacc)

    def forward(
        self, torque: FloatArray, moment: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """MuJoCo's ``qacc`` (nv,) at the current state with actuator ``torque`` (2,) [N m] and an
        external ``moment`` (3,) [N m] on the platform, and its rigid limit (module docstring)."""
        soft = self.engine_acceleration(torque, moment)
        _, jac = self.loop_residual()
        violation = jac @ soft + self._loop_bias()
        minv_jt = np.zeros((6, self.nv))
        self.mujoco.mj_solveM(self.model, self.data, minv_jt, np.ascontiguousarray(jac))
        gram = jac @ minv_jt.T
        correction = np.linalg.pinv(gram, rcond=PSEUDO_INVERSE_RCOND, hermitian=True) @ violation
        return soft, soft - minv_jt.T @ correction

    def friction_torque(self) -> FloatArray:
        """MuJoCo's dry-friction torque (2,) [N m] on the actuator joints (its frictionloss
        constraints' forces, after a forward evaluation); zeros without a drive's friction."""
        out = np.zeros(self.nv)
        rows = np.flatnonzero(
            self.data.efc_type[: self.data.nefc] == self.mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF
        )
        out[self.data.efc_id[rows]] = self.data.efc_force[rows]
        return np.asarray(out[list(self.dofs.actuators)], dtype=float)

    def inverse_dynamics(
        self, theta_ddot: FloatArray, moment: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """The actuator torques (2,) [N m] for which MuJoCo's forward dynamics gives the actuator
        accelerations ``theta_ddot`` (2,) [rad/s^2] at the current state: rigid limit, and the
        soft engine as it is. Without dry friction, forward dynamics is affine in the torques,
        so three evaluations (torque 0 and the two unit torques) give them exactly. With it,
        the friction at the solution is at its bound ``-coulomb * side`` (the accelerations
        differ from those of a stuck joint): each trial adds ``coulomb * side`` to the
        frictionless torques and reads MuJoCo's friction; a friction at its bound gives the
        side, one below it (a joint held) the other side, and a joint at rest that needs no
        friction (its planned acceleration is MuJoCo's without it) side 0. Starts from
        ``sign(theta_dot)``."""
        if not self.coulomb.any():
            return self._affine_inverse(theta_ddot, moment)
        flags = self.model.opt.disableflags
        self.model.opt.disableflags = flags | self.mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
        try:
            rigid, soft = self._affine_inverse(theta_ddot, moment)
        finally:
            self.model.opt.disableflags = flags
        side = np.sign(self.data.qvel[list(self.dofs.actuators)])
        for _ in range(FRICTION_SIDE_ITERATIONS):
            self.engine_acceleration(soft + self.coulomb * side, moment)
            friction = self.friction_torque()
            held = np.abs(friction) < (1.0 - FRICTION_AT_BOUND) * self.coulomb
            found = np.where(held & (side != 0.0), -side, -np.sign(friction))
            idle = held & (side == 0.0) & (np.abs(friction) <= FRICTION_AT_REST * self.coulomb)
            found[idle | (self.coulomb == 0.0)] = 0.0
            if np.array_equal(found, side):
                break
            side = found
        return rigid + self.coulomb * side, soft + self.coulomb * side

    def _affine_inverse(
        self, theta_ddot: FloatArray, moment: FloatArray | None
    ) -> tuple[FloatArray, FloatArray]:
        """``inverse_dynamics`` of forward dynamics affine in the torques (no dry friction)."""
        act = list(self.dofs.actuators)
        base_soft, base_rigid = self.forward(np.zeros(2), moment)
        gain_soft, gain_rigid = np.empty((2, 2)), np.empty((2, 2))
        for j in range(2):
            soft, rigid = self.forward(np.eye(2)[j], moment)
            gain_soft[:, j] = (soft - base_soft)[act]
            gain_rigid[:, j] = (rigid - base_rigid)[act]
        rigid_tau = np.linalg.solve(gain_rigid, theta_ddot - base_rigid[act])
        soft_tau = np.linalg.solve(gain_soft, theta_ddot - base_soft[act])
        return np.asarray(rigid_tau, dtype=float), np.asarray(soft_tau, dtype=float)

    def step(self, torque: FloatArray, moment: FloatArray | None = None) -> None:
        """Advance one time step with ``torque`` (2,) [N m] and ``moment`` (3,) [N m] held."""
        self._apply(torque, moment)
        self.mujoco.mj_step(self.model, self.data)

    @property
    def actuator_state(self) -> tuple[FloatArray, FloatArray]:
        """theta (2,) [rad] and theta_dot (2,) [rad/s] now."""
        act = list(self.dofs.actuators)
        return np.array(self.data.qpos[act]), np.array(self.data.qvel[act])
