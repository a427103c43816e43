"""A start the limits cannot hold: the motion brakes to rest first, then plans from there.

When (``unheld``): an actuator's start velocity is above its velocity limit; or, with an
acceleration limit, its start acceleration above it, or (with a jerk limit too) one that
carries the velocity above its limit before the jerk limit can bring the acceleration to 0.
And (``plan_collocation``) where the start is too fast for any plan from it: the toppra guide
finds no timing of the path, or the NLP none of the free path.

How (``brake_first``): both actuators brake to rest in actuator space, ruckig's velocity
interface, each as hard as its own limits allow (not synchronised): time-optimal under the
acceleration and jerk limits (without a jerk limit the acceleration may jump; without an
acceleration limit the largest deceleration the torque limits allow is searched), with its
acceleration limits scaled by the largest s <= 1 (halved, then bisected) that keeps the torque
limits along the braking, densely checked; the halving stops where a softer braking cannot
help (``_past_the_softest``: its torque ratio rises again, or it leaves the workspace).
From rest at the braked pose the rest of the plan is an ordinary
problem through the same waypoints (the same method, every fallback applies), played after
it; a duration asked for is the whole plan's.

Why not a relaxed NLP (the velocity bound raised on the first intervals): rest is a state every
limit holds (the static torque checked), so the plan after the braking needs nothing new, and
a braking bounded only by the limits has no objective to trade its hardness against. During
the braking an unheld actuator's velocity and acceleration are above their limits only as the
start makes them; the verification (``BrakingVerification``) excuses them there, and only
there, never its torque or jerk. ``stats["braking"]`` has the braking's ``duration`` [s], its
``reason``, the ``scale`` s of its acceleration limits and the ``pose`` it ends at [rad].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from ruckig import ControlInterface, InputParameter, Result, Ruckig, Synchronization
from ruckig import Trajectory as RuckigTrajectory

from planner.errors import Infeasible, Unreachable
from planner.planners.collocation.fallback import objective_value
from planner.problem import PlanProblem
from planner.start import StartState
from planner.trajectory import (
    LIMIT_TOLERANCE,
    JerkMotion,
    MotionSequence,
    Trajectory,
    Verification,
)
from planner.unique import unique

__all__ = ["BRAKE_SCALE_RTOL", "BRAKE_SCALE_STEPS", "BRAKE_SHORTEST", "brake_first", "unheld"]

FloatArray = NDArray[np.float64]

BRAKE_SCALE_STEPS = 40  # torque checks of the braking at the most (halvings, then bisection)
BRAKE_SCALE_RTOL = 1e-3  # the largest passing scale is known this closely (relative)
# [s] without an acceleration limit the search starts from the deceleration that would stop
# the start in this long (then halves it until the torque limits hold)
BRAKE_SHORTEST = 1e-3


def unheld(problem: PlanProblem) -> str | None:
    """Why the limits cannot hold ``problem``'s start (module docstring), or None."""
    start, limits = problem.start, problem.limits
    if start is None:
        return None
    bound = 1.0 + LIMIT_TOLERANCE
    reasons = []
    for i in range(2):
        v, a, vmax = start.velocity[i], start.acceleration[i], limits.velocity[i]
        if abs(v) > vmax * bound:
            reasons.append(f"start.velocity of actuator {i + 1} is {v:.6g} rad/s, above its limit")
        elif limits.acceleration is not None and abs(a) > limits.acceleration[i] * bound:
            reasons.append(
                f"start.acceleration of actuator {i + 1} is {a:.6g} rad/s^2, above its limit"
            )
        elif limits.jerk is not None and abs(v + a * abs(a) / (2 * limits.jerk[i])) > vmax * bound:
            reasons.append(
                f"start.acceleration {a:.6g} rad/s^2 of actuator {i + 1} carries its velocity "
                "above its limit before the jerk limit can stop it"
            )
    return "; ".join(reasons) or None


@dataclass(frozen=True)
class _BrakedMotion(MotionSequence):
    """The braking, then the plan from rest: a ``JerkMotion`` where both parts are."""

    def actuator_jerk(self, t: FloatArray, left: bool = False) -> FloatArray:
        t = np.asarray(t, dtype=float)
        part = np.clip(np.searchsorted(self.starts, t, side="left" if left else "right") - 1, 0, 1)
        out = np.empty((len(t), 2))
        for k in unique(part):
            mask = part == k
            part_k = self.parts[k]
            assert isinstance(part_k, JerkMotion)
            out[mask] = part_k.actuator_jerk(t[mask] - self.starts[k], left)
        return out


def brake_first(
    problem: PlanProblem, plan: Callable[[PlanProblem], Trajectory], reason: str
) -> Trajectory:
    """The braking to rest (module docstring) followed by ``plan`` of the same waypoints from
    the braked pose, as one verified trajectory with ``stats["braking"]``. Infeasible where no
    braking holds the torque limits, or it leaves the workspace."""
    start = problem.start
    assert start is not None
    braking, scale = _braking(problem, start)
    theta = braking.motion.actuator_state(np.array([braking.duration]))[0][0]  # type: ignore[attr-defined]
    rest = PlanProblem.of(replace(problem, start=StartState((float(theta[0]), float(theta[1])))))
    if problem.duration is not None:
        left = problem.duration - braking.duration
        if left <= 0.0:
            raise Infeasible(
                f"the requested duration of {problem.duration:.6g} s is shorter than the "
                f"braking the start needs first ({braking.duration:.6g} s): {reason}",
                field="duration",
            )
        rest = replace(rest, duration=left)
    after = plan(replace(rest, deadline=problem.deadline))
    motion = _BrakedMotion((braking.motion, after.motion))
    times = np.concatenate([[0.0], braking.duration + after.waypoint_times[1:]])
    excused = tuple(reason_i is not None for reason_i in _unheld_actuators(problem))
    check = _merged(braking, after.verification or after.verify(problem.limits), excused)
    stats = {
        **after.stats,
        "braking": {
            "duration": braking.duration,
            "reason": reason,
            "scale": scale,
            "pose": rest.geometry.waypoints[0].tolist(),
        },
    }
    braked = replace(after, motion=motion, waypoint_times=times, verification=check, stats=stats)
    braked.stats["objective_value"] = objective_value(braked, problem)  # braking included
    return braked


def _unheld_actuators(problem: PlanProblem) -> list[str | None]:
    """``unheld`` of each actuator alone (None where its start is held)."""
    start = problem.start
    assert start is not None
    out = []
    for i in range(2):
        keep = np.array([k == i for k in range(2)], dtype=float)
        v, a = np.asarray(start.velocity) * keep, np.asarray(start.acceleration) * keep
        alone = replace(start, velocity=(v[0], v[1]), acceleration=(a[0], a[1]))
        out.append(unheld(replace(problem, start=alone)))
    return out


def _braking(problem: PlanProblem, start: StartState) -> tuple[Trajectory, float]:
    """The hardest braking whose torques hold (module docstring), as a verified trajectory,
    and the scale of its acceleration limits."""
    limits = problem.limits
    if limits.acceleration is not None:
        acceleration = np.maximum(np.asarray(limits.acceleration), np.abs(start.acceleration))
    else:
        acceleration = np.maximum(np.abs(start.velocity) / BRAKE_SHORTEST, 1.0)
    jerk = np.full(2, math.inf) if limits.jerk is None else np.asarray(limits.jerk, dtype=float)
    excused = tuple(r is not None for r in _unheld_actuators(problem))
    low, high, best = 0.0, 1.0, None
    s = 1.0
    fewest = math.inf  # the lowest torque ratio of the halvings so far
    for _ in range(BRAKE_SCALE_STEPS):
        problem.deadline.check("collocation planner (braking)")
        candidate = _brake(problem, start, acceleration * s, jerk)
        held = candidate is not None and _holds(candidate[1], excused)
        if held:
            low, best = s, candidate
        else:
            high = s
        if best is not None and high - low <= BRAKE_SCALE_RTOL * high:
            break
        if best is None and _past_the_softest(candidate, fewest):
            break
        if best is None and candidate is not None:
            fewest = min(fewest, max(candidate[1].max_torque_ratio))
        s = s / 2 if best is None else (low + high) / 2
    if best is None:
        raise Infeasible(
            f"the start is too fast to stop within the torque limits {list(limits.torque)} N m "
            f"(start.velocity {list(start.velocity)} rad/s): a slower start is needed",
            field="start.velocity",
        )
    trajectory, check = best
    return replace(trajectory, verification=check), low


def _past_the_softest(candidate: tuple[Trajectory, Verification] | None, fewest: float) -> bool:
    """Whether halving the braking's acceleration again cannot help: a softer braking needs
    less torque to decelerate but drifts further (a quarter of the deceleration, twice the
    distance at the same start), so once the torque ratio of a failing braking rises above the
    lowest of the harder ones (``fewest``), or a braking finds no motion or leaves the
    workspace after harder ones did not, the drift's own torque (gravity along it) or the
    workspace's edge rules out the softer ones too. Each halving doubles the braking's
    duration and its dense check: a start of the fuzz took 40 halvings and 27 s to be
    refused, the last ones at hours of braking, where this stops after the 8th (80 ms)."""
    if candidate is None:
        return math.isfinite(fewest)
    return max(candidate[1].max_torque_ratio) > fewest


def _brake(
    problem: PlanProblem, start: StartState, acceleration: FloatArray, jerk: FloatArray
) -> tuple[Trajectory, Verification] | None:
    """The ruckig braking to rest under ``acceleration`` and ``jerk`` limits and its dense
    check, or None where ruckig finds none or it leaves the workspace."""
    from planner.planners.ruckig.motion import ActuatorMotion, RuckigSegment

    inp = InputParameter(2)
    inp.control_interface = ControlInterface.Velocity
    inp.synchronization = Synchronization.No
    inp.current_position = list(start.position)
    inp.current_velocity = list(start.velocity)
    inp.current_acceleration = list(start.acceleration)
    inp.target_velocity, inp.target_acceleration = [0.0, 0.0], [0.0, 0.0]
    inp.max_velocity = [max(abs(v), 1.0) * 2.0 for v in start.velocity]  # unused: velocity control
    inp.max_acceleration = acceleration.tolist()
    inp.max_jerk = jerk.tolist()
    out = RuckigTrajectory(2)
    try:
        if Ruckig(2).calculate(inp, out) != Result.Working or not out.duration > 0.0:
            return None
    except (RuntimeError, ValueError):  # ruckig's errors (some not even in its Result enum)
        return None
    motion = ActuatorMotion((RuckigSegment.from_ruckig(out),), problem.mech, problem.mode)
    trajectory = Trajectory(
        motion=motion,
        method="collocation",
        objective=problem.objective,
        model=problem.model,
        waypoint_times=np.array([0.0, motion.duration]),
        mech=problem.mech,
        mode=problem.mode,
        gravity=problem.gravity,
        drive=problem.drive,
        payload=problem.payload,
    )
    try:
        return trajectory, trajectory.verify(problem.limits)
    except Unreachable:
        return None


def _holds(check: Verification, excused: tuple[bool, ...]) -> bool:
    """Whether the braking's ``check`` holds every limit but the velocity and acceleration of
    the ``excused`` actuators."""
    bound = 1.0 + LIMIT_TOLERANCE
    ratios = [check.max_torque_ratio, check.max_jerk_ratio]
    kept: list[tuple[float, ...]] = [r for r in ratios if r is not None]
    for name in ("max_velocity_ratio", "max_acceleration_ratio", "max_envelope_ratio"):
        r = getattr(check, name)
        if r is not None:
            kept.append(tuple(0.0 if e else x for x, e in zip(r, excused, strict=True)))
    return all(max(r) <= bound for r in kept)


def _merged(braking: Trajectory, second: Verification, excused: tuple[bool, ...]) -> Verification:
    """One verification of the braking (its excused ratios left out) and ``second``, the
    plan's after it."""
    from planner.planners.ruckig.start import BrakingVerification  # ruckig's: the same excuse

    first = braking.verification
    assert first is not None

    def worst(name: str, excusable: bool) -> tuple[float, float] | None:
        a, b = getattr(first, name), getattr(second, name)
        if b is None:
            return None
        a = tuple(0.0 if excusable and e else x for x, e in zip(a, excused, strict=True))
        return float(max(a[0], b[0])), float(max(a[1], b[1]))

    torque = worst("max_torque_ratio", False)
    velocity = worst("max_velocity_ratio", True)
    acceleration = worst("max_acceleration_ratio", True)
    jerk = worst("max_jerk_ratio", False)
    envelope = worst("max_envelope_ratio", True)  # a speed-dependent limit, as the velocity
    assert torque is not None and velocity is not None
    largest = max(
        *torque, *velocity, *(acceleration or (0.0,)), *(jerk or (0.0,)), *(envelope or (0.0,))
    )
    efforts = (first.effort, second.effort)
    brake = tuple(braking.duration if e else 0.0 for e in excused)
    return BrakingVerification(
        ok=largest <= 1.0 + LIMIT_TOLERANCE,
        max_torque_ratio=torque,
        max_velocity_ratio=velocity,
        max_acceleration_ratio=acceleration,
        max_jerk_ratio=jerk,
        max_envelope_ratio=envelope,
        sample_period=first.sample_period,
        samples=first.samples + second.samples,
        effort=None if None in efforts else float(sum(e for e in efforts if e is not None)),
        brake=(brake[0], brake[1]),
    )
