"""A motion replayed in MuJoCo: the three checks of planner.mujoco.simulation's model.

1. kinematics: MuJoCo assembles the loops with the actuators at our inverse-kinematics angles;
   the platform frame it reaches is compared with the requested orientation;
2. inverse dynamics: the actuator torques for which MuJoCo's forward dynamics (rigid limit)
   reproduces the planned actuator accelerations at the planned state, against the model's;
3. tracking: the motion executed by a PD controller on the actuator angles, with and without
   the model's torques as feedforward (same gains), and open loop (torques only).

A reference is a ``TrajectorySample`` on a uniform grid whose period is the simulation's time
step (``reference``, ``motion_reference``). Its torques are the actuators' own, the mechanism's
and the drive's (planner.model.drive); the model a plan is replayed in carries the same drive
(planner.mujoco.actuators.plan_options), and ``without_drive`` is the feedforward of a
controller that leaves the drive out. MuJoCo's dry friction takes the side of
``theta_ddot + b theta_dot`` (``friction_band``), not of ``theta_dot`` alone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.drive import NO_DRIVE, Drive
from planner.model.dynamics import actuator_torque
from planner.model.kinematics import actuator_rates, differential_kinematics
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.mujoco.mjcf import FRICTION_STEPS, IMPEDANCE
from planner.mujoco.simulation import Simulation, orientation_error
from planner.trajectory import Trajectory, TrajectorySample

__all__ = [
    "DEFAULT_GAINS",
    "InverseDynamicsCheck",
    "PdGains",
    "TrackingRun",
    "check_inverse_dynamics",
    "check_kinematics",
    "friction_band",
    "friction_rate",
    "motion_reference",
    "reference",
    "step_feedforward",
    "track",
    "without_drive",
]

FloatArray = NDArray[np.float64]
MotionFunction = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]

GRID_SLACK = 1e-9  # [s] a grid time this close past the duration is the duration


@dataclass(frozen=True)
class PdGains:
    """``tau = tau_ff + kp (theta_ref - theta) + kd (theta_dot_ref - theta_dot)`` per actuator:
    kp [N m/rad], kd [N m s/rad]."""

    kp: tuple[float, float] = (100.0, 100.0)
    kd: tuple[float, float] = (10.0, 10.0)


DEFAULT_GAINS = PdGains()  # about 10 rad/s and damping ratio 0.5 on the Table 1 platform


def reference(trajectory: Trajectory, period: float) -> TrajectorySample:
    """``trajectory`` sampled every ``period`` [s] from 0 up to its duration (the last sample at
    or before it), its own model's torques."""
    count = int(np.floor(trajectory.duration / period + GRID_SLACK)) + 1
    return trajectory.at(np.arange(count) * period)


def motion_reference(
    motion: MotionFunction,
    duration: float,
    period: float,
    model: str = "rigid_body",
    mech: Mechanism = TABLE1,
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    drive: Drive = NO_DRIVE,
) -> TrajectorySample:
    """An analytic motion ``phi, phi_dot, phi_ddot = motion(t)`` (paper_motions.eq29, eq30)
    sampled every ``period`` [s] on ``[0, duration]``, with the torques of ``model`` and of
    ``drive``."""
    t = np.arange(int(np.floor(duration / period + GRID_SLACK)) + 1, dtype=float) * period
    phi, phi_dot, phi_ddot = motion(t)
    state = differential_kinematics(phi, mech, mode, field="motion")
    theta_dot, theta_ddot = actuator_rates(state, phi_dot, phi_ddot)
    torque = actuator_torque(phi, phi_dot, phi_ddot, model, mech, mode)
    torque = torque + drive.torque(theta_dot, theta_ddot)
    return TrajectorySample(t, phi, phi_dot, phi_ddot, state.theta, theta_dot, theta_ddot, torque)


def without_drive(ref: TrajectorySample, drive: Drive) -> TrajectorySample:
    """``ref`` with the mechanism's torques alone: its torques less ``drive``'s."""
    return replace(ref, torque=ref.torque - drive.torque(ref.theta_dot, ref.theta_ddot))


def friction_rate(timestep: float) -> float:
    """``b`` [1/s] of MuJoCo's dry-friction reference acceleration ``-b theta_dot`` in a model of
    time step ``timestep`` [s]: ``2 / (d timeconst)`` (solreffriction, solimpfriction)."""
    return 2.0 / (IMPEDANCE * FRICTION_STEPS * timestep)


def friction_band(ref: TrajectorySample, timestep: float) -> NDArray[np.bool_]:
    """Per sample and actuator (N, 2): where MuJoCo's dry friction takes another side than
    ``sign(theta_dot)`` in a model of time step ``timestep`` [s] (planner.mujoco.mjcf).

    MuJoCo's friction is a constraint driving the joint's acceleration to the reference
    ``-b theta_dot``, ``b = 2 / (d timeconst)`` (solreffriction, standard format), clipped to
    ``|f| <= coulomb``; a planned acceleration other than the reference puts it at its bound,
    against ``theta_ddot + b theta_dot``. That is ``sign(theta_dot)`` except at rest
    (``sign(0) = 0``, where MuJoCo holds against the acceleration) and where the joint
    decelerates faster than ``b |theta_dot|``, in the last ``|theta_dot| < |theta_ddot| / b``
    before a stop or a reversal.
    """
    side = np.sign(ref.theta_ddot + friction_rate(timestep) * ref.theta_dot)
    return np.asarray(side != np.sign(ref.theta_dot))


def check_kinematics(sim: Simulation, ref: TrajectorySample) -> FloatArray:
    """|phi_MuJoCo - phi| [rad] per sample (N, 2): MuJoCo assembles at the reference's actuator
    angles, each assembly starting from the previous one (the first from the home pose)."""
    out = np.empty_like(ref.phi)
    guess = None
    for k in range(len(ref.time)):
        out[k] = np.abs(sim.assemble(ref.theta[k], guess) - ref.phi[k])
        guess = np.array(sim.data.qpos)
    return out


@dataclass(frozen=True)
class InverseDynamicsCheck:
    """MuJoCo's actuator torques (N, 2) [N m] for the reference's accelerations: ``rigid``, the
    rigid limit of its forward dynamics, and ``soft``, the soft engine as it steps."""

    rigid: FloatArray
    soft: FloatArray


def check_inverse_dynamics(sim: Simulation, ref: TrajectorySample) -> InverseDynamicsCheck:
    """The torques that make MuJoCo's forward dynamics reproduce ``ref.theta_ddot`` at each
    reference state (``Simulation.inverse_dynamics``)."""
    rigid, soft = np.empty_like(ref.theta), np.empty_like(ref.theta)
    guess = None
    for k in range(len(ref.time)):
        sim.set_state(ref.theta[k], ref.theta_dot[k], guess)
        guess = np.array(sim.data.qpos)
        rigid[k], soft[k] = sim.inverse_dynamics(ref.theta_ddot[k])
    return InverseDynamicsCheck(rigid, soft)


@dataclass(frozen=True)
class TrackingRun:
    """A simulated run, one row per reference sample: time (N,) [s]; orientation_error (N,)
    [rad], the angle between MuJoCo's platform frame and the reference's; theta, theta_dot,
    theta_ddot (N, 2) of the simulation [rad, rad/s, rad/s^2]; torque (N, 2) [N m] commanded
    from that sample on (the last row repeats the one before; a model with a force range
    clamps it, planner.mujoco.actuators.saturation counts where)."""

    time: FloatArray
    orientation_error: FloatArray
    theta: FloatArray
    theta_dot: FloatArray
    theta_ddot: FloatArray
    torque: FloatArray


def step_feedforward(ref: TrajectorySample, drive: Drive = NO_DRIVE) -> FloatArray:
    """The feedforward torque (N - 1, 2) [N m] held over each step of ``ref``, whose torques
    include ``drive``'s: the mean of the torques at the step's two ends, but for the drive's
    dry friction ``coulomb sign(theta_dot)`` its mean over the step with the rate linear in
    it, ``coulomb (v0 + v1) / (|v0| + |v1|)`` of the rates v0, v1 at its ends. The mean of
    the ends' signs would give half of the friction in a step that starts from rest, or
    the wrong side where ``v0`` is a rounding error's; the inertia and viscous terms are linear
    and their mean is the same."""
    tau = (ref.torque[:-1] + ref.torque[1:]) / 2
    if drive.is_zero:
        return np.asarray(tau, dtype=float)
    _, _, coulomb = drive.as_arrays()
    v0, v1 = ref.theta_dot[:-1], ref.theta_dot[1:]
    total = np.abs(v0) + np.abs(v1)
    mean_side = np.divide(v0 + v1, total, out=np.zeros_like(total), where=total > 0)
    sides = np.sign(ref.theta_dot)
    return np.asarray(tau + coulomb * (mean_side - (sides[:-1] + sides[1:]) / 2), dtype=float)


def track(
    sim: Simulation,
    ref: TrajectorySample,
    gains: PdGains = DEFAULT_GAINS,
    feedforward: bool = True,
    feedback: bool = True,
    moment: FloatArray | None = None,
    drive: Drive = NO_DRIVE,
) -> TrackingRun:
    """Run ``ref`` in MuJoCo from its first state: each step holds ``tau = tau_ff + PD`` with
    ``tau_ff`` the reference torques over the step (``step_feedforward`` of ``drive``, the
    drive ``ref.torque`` includes; when ``feedforward``) and the PD terms (when ``feedback``).
    ``moment`` (3,) [N m], constant in base coordinates, acts on the platform throughout.
    ``ref``'s period must be the simulation's time step."""
    dt = sim.options.timestep
    steps = np.diff(ref.time)
    if steps.size and not np.allclose(steps, dt, rtol=1e-9, atol=1e-12):
        raise InvalidInput(
            f"the reference's period must be the simulation time step {dt} s, got steps from "
            f"{steps.min():.6g} to {steps.max():.6g} s",
            field="reference",
        )
    n = len(ref.time)
    kp, kd = np.asarray(gains.kp), np.asarray(gains.kd)
    theta, theta_dot, theta_ddot = (np.empty((n, 2)) for _ in range(3))
    torque, rot = np.zeros((n, 2)), np.empty((n, 3, 3))
    held = step_feedforward(ref, drive)
    sim.set_state(ref.theta[0], ref.theta_dot[0])
    for k in range(n):
        theta[k], theta_dot[k] = sim.actuator_state
        sim.mujoco.mj_kinematics(sim.model, sim.data)
        rot[k] = sim.platform_rotation()
        if k == n - 1:
            torque[k] = torque[k - 1] if k else 0.0
            break
        tau = np.zeros(2)
        if feedforward:
            tau = tau + held[k]
        if feedback:
            tau = tau + kp * (ref.theta[k] - theta[k]) + kd * (ref.theta_dot[k] - theta_dot[k])
        torque[k] = tau
        theta_ddot[k] = sim.engine_acceleration(tau, moment)[list(sim.dofs.actuators)]
        sim.step(tau, moment)
    theta_ddot[-1] = theta_ddot[-2] if n > 1 else 0.0
    return TrackingRun(
        ref.time, orientation_error(rot, ref.phi), theta, theta_dot, theta_ddot, torque
    )
