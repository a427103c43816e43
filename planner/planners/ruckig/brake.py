"""Braking a moving start to rest, then the chain from rest: the plan from a moving start that
always exists where braking itself can hold the torque limits.

The chain from the start (``planner.planners.ruckig.head``) passes waypoint 1 in a state the
start reaches directly, and where the chain is stiff (waypoints close together, every state
at a limit: eq. 30 under 2.5 N m) the next segment from it may have to turn round, so slowly
that no head holds the torque limits. Braking first always can, unless the start is too fast:
both actuators brake to rest in actuator space (ruckig's velocity interface, not
synchronised: each as hard as its own limits allow), their acceleration limits scaled by the
largest s <= 1 (bisected, BRAKE_STEPS) whose braking holds the torque limits, densely
checked; the jerk limit stays (a lower one would carry a start's acceleration further). From
rest at the braked pose the chain through the same targets is an ordinary plan from rest.
An actuator whose start the limits cannot hold is above its velocity or acceleration limit
while it brakes: the check excuses those there (``verify_excusing``), never torque or jerk;
one whose start acceleration needs more torque than its limit has its torque excused during
the torque window (``torque_windows``: the time the accelerations need at the jerk limit to
come down to the braking's acceleration limits), never after it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray
from ruckig import (
    ControlInterface,
    InputParameter,
    Result,
    Ruckig,
    RuckigError,
    Synchronization,
)
from ruckig import Trajectory as RuckigTrajectory

from planner.errors import (
    Infeasible,
    InvalidInput,
    PlannerError,
    SolverFailed,
    SolverTimeout,
    Unreachable,
)
from planner.planners.ruckig.motion import ActuatorMotion, RuckigSegment
from planner.planners.ruckig.segment import KinematicLimits
from planner.planners.ruckig.start import (
    BrakingVerification,
    MovingStart,
    combined,
    torque_windows,
    verify_excusing,
)
from planner.planners.ruckig.torque import ruckig_trajectory
from planner.problem import PlanProblem
from planner.start import StartState
from planner.trajectory import Trajectory

__all__ = ["BRAKE_MIN_SCALE", "BRAKE_RTOL", "BRAKE_STEPS", "brake_first", "braked_plan"]

FloatArray = NDArray[np.float64]

BRAKE_STEPS = 16  # torque-checked brakings at the most (halvings, then bisection)
BRAKE_RTOL = 1e-3  # the largest passing scale of the braking is known this closely (relative)
BRAKE_MIN_SCALE = 1.0 / 64  # halvings stop here: gentler braking travels too far to help


def brake_first(
    problem: PlanProblem, moving: MovingStart, plan: Callable[[PlanProblem], Trajectory]
) -> Trajectory:
    """The braking to rest (module docstring), then ``plan`` of the same targets from rest at
    the braked pose, as one verified trajectory with ``stats["braking"]`` (its ``duration``
    [s], each actuator's ``torque_durations`` [s] (``torque_windows``), ``reason``, ``scale``
    s and the ``pose`` [rad] it ends at). Infeasible naming
    ``start.velocity`` where no braking holds the torque limits."""
    braking, scale = _braking(problem, moving)
    motion = braking.motion
    assert isinstance(motion, ActuatorMotion)
    theta = motion.actuator_state(np.array([braking.duration]))[0][0]
    rest = PlanProblem.of(replace(problem, start=StartState((float(theta[0]), float(theta[1])))))
    after = plan(replace(rest, deadline=problem.deadline))
    second = after.motion
    assert isinstance(second, ActuatorMotion) and braking.verification is not None
    whole = ActuatorMotion((*motion.segments, *second.segments), problem.mech, problem.mode)
    times = np.concatenate([[0.0], braking.duration + after.waypoint_times[1:]])
    check = combined(braking.verification, after.verification or after.verify(problem.limits))
    stats = dict(after.stats)
    own = braking.verification
    torque = own.torque_brake if isinstance(own, BrakingVerification) else (0.0, 0.0)
    stats["braking"] = {
        "duration": braking.duration,
        "torque_durations": list(torque),
        "reason": moving.reason or "no chain from the start holds the limits",
        "scale": scale,
        "pose": rest.geometry.waypoints[0].tolist(),
    }
    stats["start_strategy"] = "brake_first"
    return replace(after, motion=whole, waypoint_times=times, verification=check, stats=stats)


def _braking(problem: PlanProblem, moving: MovingStart) -> tuple[Trajectory, float]:
    """The hardest braking whose torques hold, as a verified trajectory, and the scale of its
    acceleration limits (a start above them brakes from its own acceleration)."""
    acceleration = np.maximum(moving.limits.acceleration, np.abs(moving.state[2]))
    low, high = 0.0, 1.0
    best: Trajectory | None = None
    least: tuple[float, float] | None = None  # the torque ratios of the gentlest failing check
    s = 1.0
    for _ in range(BRAKE_STEPS):
        problem.deadline.check("ruckig planner (braking the start)")
        candidate = _brake(problem, moving, acceleration * s)
        check = None if candidate is None else candidate.verification
        if candidate is not None and check is not None and check.ok:
            low, best = s, candidate
        else:
            high = s
            least = least if check is None else check.max_torque_ratio
        if best is not None and high - low <= BRAKE_RTOL * high:
            break
        if best is None and s / 2 < BRAKE_MIN_SCALE:
            break
        s = s / 2 if best is None else (low + high) / 2
    if best is None:
        raise _too_fast(problem, moving, high, least)
    return best, low


def _too_fast(
    problem: PlanProblem, moving: MovingStart, smallest: float, least: tuple[float, float] | None
) -> Infeasible:
    """The error where no braking tried, down to acceleration limits scaled by ``smallest``,
    holds the torque limits; ``least``: the torque ratios of the last (gentlest) one checked."""
    velocity = ", ".join(f"{v:.6g}" for v in moving.state[1])
    torque = np.asarray(problem.limits.torque, dtype=float)
    message = (
        f"start.velocity ({velocity}) rad/s is too fast to stop within the torque limits "
        f"({torque[0]:.4g}, {torque[1]:.4g}) N m: no braking to rest with the acceleration "
        f"limits scaled down to {smallest:.3g} holds them"
    )
    if least is not None:
        need = np.asarray(least) * torque
        message += f" (the gentlest needs ({need[0]:.4g}, {need[1]:.4g}) N m)"
    return Infeasible(message, field="start.velocity")


def _brake(
    problem: PlanProblem, moving: MovingStart, acceleration: FloatArray
) -> Trajectory | None:
    """The ruckig braking to rest under the ``acceleration`` limits [rad/s^2] and the jerk
    limits, with its dense check (passing or not); None where ruckig finds none or it leaves
    the workspace."""
    inp = InputParameter(2)
    inp.control_interface = ControlInterface.Velocity
    inp.synchronization = Synchronization.No
    inp.current_position, inp.current_velocity, inp.current_acceleration = moving.state
    inp.target_velocity, inp.target_acceleration = [0.0, 0.0], [0.0, 0.0]
    inp.max_velocity = moving.limits.velocity.tolist()  # not used by the velocity interface
    inp.max_acceleration = acceleration.tolist()
    inp.max_jerk = moving.limits.jerk.tolist()
    out = RuckigTrajectory(2)
    try:
        if Ruckig(2).calculate(inp, out) != Result.Working or not out.duration > 0.0:
            return None
    except (RuckigError, ValueError):  # an error code the Python enum lacks: ValueError
        return None
    motion = ActuatorMotion((RuckigSegment.from_ruckig(out),), problem.mech, problem.mode)
    trajectory = ruckig_trajectory(problem, motion)
    excused = tuple(trajectory.duration if e else 0.0 for e in moving.excused)
    braked = KinematicLimits(moving.limits.velocity, acceleration, moving.limits.jerk)
    torque = torque_windows(moving, braked)
    if moving.torque_braking and not max(torque):
        return None  # its acceleration not braked: the start's torque, over a limit, stays
    try:
        check = verify_excusing(trajectory, problem.limits, (excused[0], excused[1]), torque)
    except Unreachable:
        return None
    return replace(trajectory, verification=check)


def braked_plan(
    problem: PlanProblem, moving: MovingStart, plan: Callable[[PlanProblem], Trajectory]
) -> Trajectory | PlannerError:
    """``brake_first``, or the error it raised where it cannot plan (the braked pose on a
    target, a chain from it that fails)."""
    try:
        return brake_first(problem, moving, plan)
    except (Infeasible, Unreachable, InvalidInput, SolverFailed) as error:
        if isinstance(error, SolverTimeout):
            raise
        return error
