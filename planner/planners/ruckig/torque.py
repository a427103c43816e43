"""Torque limits of a ruckig chain: the chain played slower, uniformly, until they hold.

Played 1/sqrt(s) times slower (0 < s <= 1) a chain keeps its curve in actuator space and every
torque becomes ``tau = s tau_dynamic + tau_static`` (the mechanism and the drive's inertia), so
the dense samples of the unscaled chain bound the largest s that can hold the limits; probes
near that bound are verified densely (docs/ruckig.md, "Torque limits"). A drive's friction
does not scale so: its Coulomb term stays and its viscous term scales by sqrt(s). Counted in
tau_dynamic, they make the bound an estimate, which the probes' verification and their own
estimates (each exact at its own scale) correct. The static part never scales away:
where gravity alone exceeds a limit the problem is Infeasible.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.errors import Infeasible, SolverFailed, Unreachable
from planner.model.dynamics import motion_terms
from planner.planners.path_problem import static_torque
from planner.planners.ruckig.motion import ActuatorMotion
from planner.problem import PlanProblem
from planner.segment_peaks import evaluation_times
from planner.trajectory import (
    LIMIT_TOLERANCE,
    Limits,
    Trajectory,
    Verification,
)
from planner.unique import unique

__all__ = [
    "BOUND_BAND",
    "BOUND_PERIOD",
    "MAX_SCALE_STEPS",
    "ONE_PASS_SAMPLES",
    "SCALE_RTOL",
    "Planned",
    "check_static_torque",
    "ruckig_trajectory",
    "torque_feasible",
    "verify_chain",
]

FloatArray = NDArray[np.float64]

MAX_SCALE_STEPS = 16  # torque-scaling probes at the most
SCALE_RTOL = 1e-4  # the largest passing s is known this closely (relative) when scaling stops
BOUND_PERIOD = 2e-3  # [s] largest spacing of the samples that bound s, between knots
BOUND_BAND = 1e-3  # ... and those within this (relative) of the smallest ratio are refined
# ... unless there are at most this many: then every midpoint is taken with them, in one
# evaluation, whose fixed cost (forward and differential kinematics, dynamics) is that of some
# 120 samples since they are compiled loops (0.13 ms, 1.1 us a sample; 0.46 ms and 2.6 us as
# numpy); measured on a re-plan's head of 72 samples, one evaluation of 143 against two of 72
# and 6: 0.29 against 0.34 ms (0.9 against 1.4 ms as numpy)
ONE_PASS_SAMPLES = 256


def ruckig_trajectory(problem: PlanProblem, motion: ActuatorMotion) -> Trajectory:
    """``motion`` as the Trajectory every planner returns."""
    return Trajectory(
        motion=motion,
        method="ruckig",
        objective=problem.objective,
        model=problem.model,
        waypoint_times=motion.boundaries(),
        mech=problem.mech,
        mode=problem.mode,
        gravity=problem.gravity,
        drive=problem.drive,
        payload=problem.payload,
    )


def _static_excess(problem: PlanProblem, static: FloatArray) -> tuple[int, int, FloatArray] | None:
    """The pose index and actuator (n, i) where the static gravity torques ``static`` (N, 2)
    [N m] exceed their limit the most, and those torques; None where none does. The one
    static-torque test of this planner, with the tolerance of ``Trajectory.verify``."""
    excess = np.abs(static) / np.asarray(problem.limits.stall_torque, dtype=float)
    n, i = (int(x) for x in np.unravel_index(int(np.argmax(excess)), excess.shape))
    return (n, i, static) if excess[n, i] > 1.0 + LIMIT_TOLERANCE else None


def _static_error(problem: PlanProblem, where: str, value: float, i: int) -> Infeasible:
    limit = float(problem.limits.torque[i])
    return Infeasible(
        f"the static gravity torque of actuator {i + 1} {where} is {abs(value):.4g} N m, "
        f"above its {limit:.4g} N m limit: slowing the motion down cannot bring it under",
        field="limits.torque",
        index=i,
    )


def check_static_torque(problem: PlanProblem) -> None:
    """Raise Infeasible if gravity alone exceeds a torque limit at a waypoint."""
    waypoints = problem.geometry.waypoints
    found = _static_excess(problem, static_torque(problem, waypoints))
    if found is not None:
        k, i, static = found
        phi = np.degrees(waypoints[k])
        where = f"at waypoint {k} ({phi[0]:.4g}, {phi[1]:.4g}) deg"
        raise _static_error(problem, where, float(static[k, i]), i)


def _segment_at(trajectory: Trajectory, t: float) -> int:
    """Index of the segment (= of its first waypoint) that holds time t [s]."""
    times = trajectory.waypoint_times
    return int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))


def verify_chain(
    trajectory: Trajectory, limits: Limits, name: str, offset: int = 0
) -> Verification:
    """``trajectory.verify(limits)``; Unreachable, naming the segment, where the chain leaves
    the workspace (``trajectory`` is the chain from waypoint ``offset`` on)."""
    try:
        return trajectory.verify(limits)
    except Unreachable as error:
        t = evaluation_times(trajectory.check_times()[0])  # the rows the error's index counts
        n = min(error.index or 0, len(t) - 1)
        k = _segment_at(trajectory, float(t[n])) + offset
        raise Unreachable(
            f"the {name} chain of ruckig segments leaves the workspace between waypoints {k} "
            f"and {k + 1} (near t = {t[n]:.4g} s): {error.message}",
            field="waypoints",
            index=k,
        ) from error


def _torques(
    problem: PlanProblem, trajectory: Trajectory, t: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Poses phi [rad], ``trajectory.at(t).torque`` and ``static_torque`` at phi [N m] and the
    actuator rates [rad/s], each (N, 2), at times t (N,) [s] within the motion, from one
    kinematic state, the one the motion solves for its poses (``Trajectory.platform``; ``at``
    and ``static_torque`` would each solve their own again), the numbers the same. Unreachable
    where the motion leaves the working mode."""
    phi, phi_dot, phi_ddot, state = trajectory.platform(t)
    terms = motion_terms(
        state, phi, phi_dot, phi_ddot, trajectory.model, trajectory.mech, trajectory.gravity
    )
    torque, drive = terms.total, trajectory.drive
    if not drive.is_zero:
        torque = torque + drive.torque(terms.theta1, terms.theta2)
    return phi, torque, terms.static, terms.theta1


def _scale_ratios(
    problem: PlanProblem, torque: FloatArray, static: FloatArray, theta_dot: FloatArray
) -> FloatArray:
    """The largest factor (N,) on each sample's dynamic torque that keeps both actuators'
    ``tau = s tau_dynamic + tau_static`` within the torque limits (inf where it is 0) and,
    with a torque-speed envelope, each of its lines ``|tau| + b |theta_dot| <= a``, its rate
    term taken as scaling by s too (it scales by sqrt(s) >= s: the bound stays one from
    above, which the probes' verification corrects)."""
    limit = np.asarray(problem.limits.torque, dtype=float)
    dynamic = torque - static
    headroom = np.where(dynamic > 0, limit - static, limit + static)
    ratio = np.divide(
        headroom, np.abs(dynamic), out=np.full_like(headroom, np.inf), where=dynamic != 0
    )
    envelope = problem.limits.torque_speed
    if envelope is not None:
        a, b = envelope.lines()  # (K, 2)
        room = a[:, None, :] - np.where(dynamic > 0, static, -static)[None]
        moving = np.abs(dynamic)[None] + b[:, None, :] * np.abs(theta_dot)[None]
        lines = np.divide(room, moving, out=np.full_like(room, np.inf), where=moving != 0)
        ratio = np.minimum(ratio, lines.min(axis=0))
    return np.min(ratio, axis=1)


def _largest_scale(
    problem: PlanProblem, trajectory: Trajectory, s: float, name: str, offset: int = 0
) -> float:
    """The largest scale that ``tau = s tau_dynamic + tau_static`` allows on the samples of
    ``trajectory`` (planned at scale s): no larger one can hold the torque limits, since each
    sample is a point of the curve. Infeasible where the static torque alone is over. A chain's
    acceleration is continuous, so one-sided samples suffice.

    The samples: every knot and BOUND_PERIOD apart between, then the midpoints beside every
    sample within BOUND_BAND of the smallest ratio, so near the peak the spacing is verify's
    1 ms. (Plain 2 ms or 4 ms samples overestimate s: on 42 seeded problems, 4 and 14 more
    probes of ~30 ms each. Refined 2 ms samples cost 35% less than 1 ms ones with the same
    probes: one on each of the 42; on eq. 30 the same bound to 16 digits.) A motion of at most
    ONE_PASS_SAMPLES such samples (a re-plan's head) takes every midpoint at once: the 1 ms
    samples, a superset of the refined ones, so a bound no larger, from one evaluation."""
    t = trajectory.dense_times(BOUND_PERIOD)
    one_pass = len(t) <= ONE_PASS_SAMPLES
    if one_pass:
        t = evaluation_times(t)  # with every midpoint (1 ms apart at most)
    try:
        poses, torque, static, rates = _torques(problem, trajectory, t)
        ratio = _scale_ratios(problem, torque, static, rates)
        extra = t[:0] if one_pass else _beside_the_peak(t, ratio)  # one pass: none left
        if extra.size:
            more = _torques(problem, trajectory, extra)
            t = np.concatenate([t, extra])
            poses, torque, static, rates = (
                np.concatenate([x, y])
                for x, y in zip((poses, torque, static, rates), more, strict=True)
            )
            ratio = np.concatenate([ratio, _scale_ratios(problem, *more[1:])])
    except Unreachable:
        verify_chain(trajectory, problem.limits, name, offset)  # names the segment leaving it
        raise
    found = _static_excess(problem, static)
    if found is not None:
        n, i, static = found
        k = _segment_at(trajectory, float(t[n])) + offset
        phi = np.degrees(poses[n])
        where = f"between waypoints {k} and {k + 1}, at phi = ({phi[0]:.4g}, {phi[1]:.4g}) deg,"
        raise _static_error(problem, where, float(static[n, i]), i)
    return s * float(np.min(ratio))


def _beside_the_peak(t: FloatArray, ratio: FloatArray) -> FloatArray:
    """The midpoints [s] beside every sample of times t (M,) whose ``ratio`` (M,) is within
    BOUND_BAND of the smallest."""
    near = np.flatnonzero(ratio <= np.min(ratio) * (1.0 + BOUND_BAND))
    before, after = near[near > 0], near[near < len(t) - 1]
    pairs = np.concatenate([t[before - 1] + t[before], t[after] + t[after + 1]])
    return unique(0.5 * pairs)


def scale_bound(problem: PlanProblem, trajectory: Trajectory, s: float, name: str) -> float:
    """The largest scale that the torques on the samples of ``trajectory`` (planned at scale
    s) allow if it were played slower (``_largest_scale``)."""
    return _largest_scale(problem, trajectory, s, name)


@dataclass(frozen=True)
class Planned:
    trajectory: Trajectory  # carries its passing verification
    scale: float  # s of the kinematic limits
    steps: int  # torque-scaling probes

    @property
    def duration(self) -> float:
        return self.trajectory.duration


def torque_feasible(
    problem: PlanProblem, unit: ActuatorMotion, deadline: Deadline, name: str, offset: int = 0
) -> Planned:
    """The chain ``unit`` (planned under the unscaled limits; from waypoint ``offset`` on, as
    errors name them) slowed until it passes ``verify``.

    The unscaled chain's samples bound s from above (``_largest_scale``); the first probe sits
    SCALE_RTOL / 2 below that bound, so one dense verification usually ends the search (on
    eq. 30 under 2.5 N m: 1 probe, where bracketing from the unscaled chain's own verification
    took 3 verifications of ~40 ms). A failing probe falls back to bracketing and bisection.
    """
    trajectory = ruckig_trajectory(problem, unit)
    bound = _largest_scale(problem, trajectory, 1.0, name, offset)
    low, high = 0.0, 1.0  # the largest passing s lies in [low, high]
    if bound >= 1.0:
        check = verify_chain(trajectory, problem.limits, name, offset)
        if check.ok:
            return Planned(replace(trajectory, verification=check), 1.0, 0)
        probe = 1.0 - SCALE_RTOL
    else:
        high = bound
        probe = bound * (1.0 - SCALE_RTOL / 2)
    best: Trajectory | None = None
    width = SCALE_RTOL  # relative step from the last probe while s is not bracketed
    steps = 0
    while steps < MAX_SCALE_STEPS:
        steps += 1
        deadline.check(f"ruckig planner (torque scaling of the {name} chain)")
        candidate = ruckig_trajectory(problem, unit.time_scaled(probe))
        check = verify_chain(candidate, problem.limits, name, offset)
        if check.ok:
            low, best = probe, replace(candidate, verification=check)
        else:
            high = probe
        if best is not None and high - low <= SCALE_RTOL * high:
            break
        if best is None:  # down to the failing probe's own estimate, or in growing steps
            estimate = _largest_scale(problem, candidate, probe, name, offset)
            probe = min(estimate, probe * (1.0 - min(width, 0.5)))
        else:  # up from the passing probe in growing steps, or bisect
            probe = min(low * (1.0 + width), (low + high) / 2)
        width *= 4
    if best is None:
        raise SolverFailed(
            f"ruckig planner: no slowing of the {name} chain met the torque limits "
            f"{list(problem.limits.torque)} N m in {MAX_SCALE_STEPS} steps (smallest scale "
            f"tried {high:.3g})",
            field="limits.torque",
        )
    return Planned(best, low, steps)
