"""``ruckig``: time-optimal jerk-limited motion in actuator space through the waypoints.

The waypoints' inverse-kinematic images ``theta_k`` (K, 2) [rad] are joined by K - 1 ruckig
segments. Ruckig (free edition) plans one segment at a time: from a current to a target state
(position, velocity, acceleration of each actuator) in minimum time under per-actuator velocity,
acceleration and jerk limits, both actuators synchronised to arrive together; each actuator's
motion is piecewise cubic, at most 7 phases of constant jerk. The platform follows by forward
kinematics: no path shape is imposed between the waypoints. Motion is rest-to-rest, so
``start_speed`` and ``end_speed`` must be 0.

Chaining (the ``chaining`` argument of ``plan_ruckig``)
-------------------------------------------------------
Each segment starts in the state the previous one ended in, so position, velocity and
acceleration are continuous. What is chosen is each actuator's velocity and acceleration at every
interior waypoint:

- ``"stop"``: rest at every waypoint. Always possible; slow on dense waypoints.
- ``"pass_through"``: the fastest states found, in three steps.
  1. A reference motion: a natural cubic spline through the theta_k in its chord length u,
     timed by a rest-to-rest 1-DoF ruckig motion u(t) slowed uniformly until the actuators'
     velocity, acceleration and jerk hold (``_reference_states``). Its velocity and acceleration
     at the waypoints are mutually consistent, which matters: with both prescribed at both ends
     of a short segment, ruckig's feasible durations for an actuator shrink to a narrow window
     (beyond it the segment needs a long detour), and the two actuators' windows must overlap.
  2. Dynamic programming over segments picks, at each waypoint, the reference's state slowed by
     one of DP_SLOWDOWNS (velocity times f, acceleration times f^2, with or without the
     acceleration); f = 0 is rest, so the chain found is never slower than ``"stop"``.
  3. A pattern search: a step up or down in one actuator's velocity or acceleration at one
     waypoint is kept when it shortens the two segments it touches; each step doubles after a
     success and halves after a failure, down to SEARCH_MIN_STEP of the limit, until
     SEARCH_WINDOW sweeps together gain less than SEARCH_RTOL (or SEARCH_MAX_SWEEPS, or
     SEARCH_BUDGET of the time budget). Only shortening steps are kept, so the result stays no
     slower than ``"stop"``. The search minimises the kinematic duration only: torque limits
     come after (below).
- ``"auto"`` (default): the pass-through chain, made torque-feasible (below), and the stop chain
  too unless, even unscaled, it is slower than that; the faster is returned (``"stop"`` on a
  tie, or where the other leaves the workspace). Under tight torque limits stopping can win: a
  fast chain may need much more slowing. With two waypoints both are the same motion.

What ruckig does with a pass-through state it cannot reach in time: it does not fail, it
overshoots the target and comes back (most random pass-through states make such a detour). A
segment is therefore accepted only if every actuator stays within its two waypoints' range
widened by OVERSHOOT times the segment's largest actuator move (a smooth motion's actuator may
turn a little after a waypoint, a detour may not; with no allowance an actuator must turn exactly
at a waypoint, which makes the paper's circle 30% slower), ends within POSITION_TOL of its target
(ruckig's own position precision, 1e-8 rad, is too coarse to pass a waypoint exactly), and needs
no brake pre-trajectory (a waypoint state obeys ``|v| + a^2 / (2 jerk) <= velocity``). Rest to
rest never overshoots. Every waypoint is passed exactly: a segment starts at its waypoint's
theta and ends within POSITION_TOL of the next.

Torque limits
-------------
Scaling the kinematic limits as (velocity sqrt(s), acceleration s, jerk s^1.5) and the waypoint
states as (velocity sqrt(s), acceleration s), 0 < s <= 1, gives ruckig's answer to the unscaled
problem played 1/sqrt(s) times slower: the same curve in actuator space, rates scaled by
sqrt(s), s and s^1.5. We apply that scaling exactly to the unscaled segments
(``RuckigSegment.time_scaled``) rather than re-solving, since re-solving a pass-through chain
can, by rounding, push a segment out of its narrow feasible window. The models have no friction,
so along the curve every torque is ``tau = s tau_dynamic + tau_static``. The unscaled trajectory
is verified; if a torque exceeds its limit, the first probe is the largest s that this linear
relation allows on the dense samples; then s is bracketed (from a passing probe up, from a
failing one down to its own samples' estimate, in steps growing from SCALE_RTOL) and
bisected, each probe verified densely (1 kHz and every knot), until the largest passing s is
known within SCALE_RTOL: typically two probes, at most MAX_SCALE_STEPS, under the time budget.
Slowing down never removes a static torque: if gravity alone exceeds a limit at a waypoint, or
anywhere on the curve, the problem is Infeasible.

``stats``: ``solve_time`` [s], ``gridpoints`` (segments), ``iterations`` (torque-scaling probes
of the returned trajectory), ``objective_value`` (its duration [s]), ``solver_status``,
``chaining`` (the strategy returned), ``chained_duration`` [s]; under the kinematic limits of
the returned trajectory (so that the ratios are the chaining's alone): ``stop_duration`` [s] of
the stop-at-every-waypoint chain, ``single_segment_duration`` [s] of one ruckig segment from the
first to the last waypoint ignoring the others, and ``chaining_cost``, chained over
single-segment duration (None when the first and last waypoints coincide);
``torque_feasible_durations`` [s] of each strategy planned to the end under the torque limits;
``limit_scale`` (s), ``torque_scaled``, ``kinematic_limits`` (given to ruckig, after scaling);
and when a pass-through chain was searched, ``reference_duration`` [s] (the dynamic-programming
chain, unscaled), ``search_sweeps`` and ``search_segments`` (ruckig segments planned).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from ruckig import InputParameter, Result, Ruckig, RuckigError
from ruckig import Trajectory as RuckigTrajectory
from scipy.interpolate import CubicSpline

from planner.dynamics import actuator_torque
from planner.errors import Infeasible, InvalidInput, SolverFailed, SolverTimeout, Unreachable
from planner.kinematics import (
    differential_kinematics,
    forward_kinematics,
    inverse_kinematics,
    platform_rates,
)
from planner.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.problem import Deadline, PlanProblem, validate_objective
from planner.trajectory import LIMIT_TOLERANCE, Limits, Trajectory

__all__ = [
    "CHAININGS",
    "OBJECTIVES",
    "ActuatorMotion",
    "Chaining",
    "KinematicLimits",
    "RuckigSegment",
    "WaypointStates",
    "actuator_jerk",
    "kinematic_limits",
    "plan_ruckig",
]

FloatArray = NDArray[np.float64]
Chaining = Literal["auto", "pass_through", "stop"]
CHAININGS: tuple[Chaining, ...] = ("auto", "pass_through", "stop")
OBJECTIVES = ("time",)

POSITION_TOL = 1e-12  # [rad] a segment ends this close to its target
OVERSHOOT = 0.05  # an actuator may pass its waypoints' range by this times the segment's move
BRANCH_TOL = 1e-9  # [rad] |IK(FK(theta)) - theta| beyond this: the motion left the working mode
REFERENCE_SAMPLES = 2001  # samples of the reference motion when fitting it to the limits
REFERENCE_SHAPES = (0.25, 0.5, 1.0)  # trial acceleration and jerk ratios of the reference's u(t)
DP_SLOWDOWNS = (1.0, 0.95, 0.85, 0.7, 0.5, 0.25, 0.0)  # slowed reference states tried
SEARCH_START_STEP = 0.5  # largest pattern-search step, as a fraction of each limit
SEARCH_MIN_STEP = 1e-6  # a variable's step below this fraction of its limit: it is done
SEARCH_RTOL = 1e-3  # the search stops when SEARCH_WINDOW sweeps shorten it by less than this
SEARCH_WINDOW = 10  # sweeps over which the search's progress is judged
SEARCH_MAX_SWEEPS = 200  # pattern-search sweeps over all waypoints at the most
SEARCH_BUDGET = 0.5  # fraction of the remaining time budget the pattern search may spend
SEARCH_GAIN = 1e-12  # [s] a step is kept when it shortens its two segments by more than this
MAX_SCALE_STEPS = 16  # torque-scaling probes at the most
SCALE_RTOL = 1e-4  # the bisection stops when the largest passing s is known this closely


@dataclass(frozen=True)
class KinematicLimits:
    """Per-actuator limits given to ruckig: velocity [rad/s], acceleration [rad/s^2] and jerk
    [rad/s^3], each (2,)."""

    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray

    def scaled(self, s: float) -> KinematicLimits:
        """The limits of the same motion played 1/sqrt(s) times slower."""
        return KinematicLimits(self.velocity * s**0.5, self.acceleration * s, self.jerk * s**1.5)

    def as_stats(self) -> dict[str, list[float]]:
        return {
            "velocity": self.velocity.tolist(),
            "acceleration": self.acceleration.tolist(),
            "jerk": self.jerk.tolist(),
        }


def kinematic_limits(limits: Limits) -> KinematicLimits:
    """The ruckig limits of ``limits``; acceleration and jerk are required (InvalidInput)."""
    for name in ("acceleration", "jerk"):
        if getattr(limits, name) is None:
            raise InvalidInput(
                f"method 'ruckig' needs limits.{name} (two values > 0, one per actuator)",
                field=f"limits.{name}",
            )
    assert limits.acceleration is not None and limits.jerk is not None
    return KinematicLimits(
        np.asarray(limits.velocity, dtype=float),
        np.asarray(limits.acceleration, dtype=float),
        np.asarray(limits.jerk, dtype=float),
    )


@dataclass(frozen=True)
class WaypointStates:
    """Actuator velocity [rad/s] and acceleration [rad/s^2] at each waypoint, each (K, 2)."""

    velocity: FloatArray
    acceleration: FloatArray

    @staticmethod
    def rest(count: int) -> WaypointStates:
        return WaypointStates(np.zeros((count, 2)), np.zeros((count, 2)))


Phases = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]


def _phase_arrays(trajectory: Any) -> Phases:
    """Phase start [s] (the 8th is the end), and position [rad], velocity [rad/s], acceleration
    [rad/s^2] at each phase start and jerk [rad/s^3] in each phase (the 8th, after the end, 0)
    of every DoF of a ruckig trajectory; each (D, 8)."""
    profiles = trajectory.profiles[0]
    return (
        np.array([np.concatenate([[0.0], np.cumsum(p.t)]) for p in profiles]),
        np.array([p.p for p in profiles], dtype=float),
        np.array([p.v for p in profiles], dtype=float),
        np.array([p.a for p in profiles], dtype=float),
        np.array([[*p.j, 0.0] for p in profiles], dtype=float),
    )


def _stack(parts: list[Phases]) -> Phases:
    """The phases of several trajectories (each (D, 8)) stacked, each (S, D, 8)."""
    start, position, velocity, acceleration, jerk = (
        np.stack([p[n] for p in parts]) for n in range(5)
    )
    return start, position, velocity, acceleration, jerk


def _select(phases: Phases, index: NDArray[np.intp]) -> Phases:
    """Rows ``index`` (N,) of stacked phases (each (S, D, 8)), each (N, D, 8)."""
    start, position, velocity, acceleration, jerk = phases
    return start[index], position[index], velocity[index], acceleration[index], jerk[index]


def _evaluate_phases(
    phases: Phases, local: FloatArray, left: bool
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Position, velocity, acceleration and jerk, each (N, D), at times ``local`` (N,) [s] into
    ``phases`` (each (N, D, 8)), integrated as ruckig's ``at_time`` does; at a switch the right
    (``left=False``) or left phase; past the end the final state goes on with zero jerk."""
    start, position, velocity, acceleration, jerk = phases
    t = local[:, None, None]
    ends = start[..., 1:]
    phase = np.sum(ends < t if left else ends <= t, axis=2)[..., None]  # (N, D, 1) in 0 .. 7

    def pick(values: FloatArray) -> FloatArray:
        return np.take_along_axis(values, phase, axis=2)[..., 0]

    dt = local[:, None] - pick(start)
    p, v, a, j = pick(position), pick(velocity), pick(acceleration), pick(jerk)
    return p + dt * (v + dt * (a / 2 + dt * j / 6)), v + dt * (a + dt * j / 2), a + dt * j, j


@dataclass(frozen=True)
class RuckigSegment:
    """One ruckig segment as both actuators' constant-jerk phases.

    ``phases``: phase start [s] from the segment's start, and position [rad], velocity [rad/s],
    acceleration [rad/s^2] at each phase start and jerk [rad/s^3] in each phase, each (2, 8)
    (see ``_phase_arrays``). ``trajectory`` is the ``ruckig.Trajectory`` they come from, or None
    for a time-scaled copy; it cannot be pickled, so a pickled segment drops it.
    """

    duration: float  # [s]
    phases: Phases
    trajectory: Any = None

    def __reduce__(self) -> tuple[type[RuckigSegment], tuple[float, Phases]]:
        return RuckigSegment, (self.duration, self.phases)

    @staticmethod
    def from_ruckig(trajectory: Any) -> RuckigSegment:
        return RuckigSegment(float(trajectory.duration), _phase_arrays(trajectory), trajectory)

    def time_scaled(self, s: float) -> RuckigSegment:
        """This segment played 1/sqrt(s) times slower: ruckig's answer for the limits and
        boundary states scaled by s (module docstring)."""
        r = math.sqrt(s)
        start, position, velocity, acceleration, jerk = self.phases
        return RuckigSegment(
            self.duration / r, (start / r, position, velocity * r, acceleration * s, jerk * s * r)
        )


class ActuatorMotion:
    """A ``JerkMotion``: ruckig segments played one after the other.

    theta, its rates and jerk are evaluated exactly from the segments' phases (as ruckig's
    ``at_time`` does, vectorised over t); the platform state follows by forward kinematics and
    ``platform_rates``.
    """

    def __init__(
        self,
        segments: tuple[RuckigSegment, ...],
        mech: Mechanism = TABLE1,
        mode: WorkingMode = DEFAULT_WORKING_MODE,
    ) -> None:
        if not segments:
            raise ValueError("an ActuatorMotion needs at least one segment")
        self.segments = segments
        self.mech = mech
        self.mode = mode
        durations = np.array([s.duration for s in segments])
        self.starts: FloatArray = np.concatenate([[0.0], np.cumsum(durations)[:-1]])  # (S,) [s]
        self._duration = float(np.sum(durations))
        self._phases = _stack([s.phases for s in segments])  # each (S, 2, 8)

    @property
    def duration(self) -> float:
        return self._duration

    def time_scaled(self, s: float) -> ActuatorMotion:
        """This motion played 1/sqrt(s) times slower."""
        return ActuatorMotion(tuple(x.time_scaled(s) for x in self.segments), self.mech, self.mode)

    def boundaries(self) -> FloatArray:
        """Time [s] at each waypoint: the segment starts and the end, shape (S + 1,)."""
        return np.append(self.starts, self._duration)

    def knots(self) -> FloatArray:
        """The segment boundaries and every jerk switch of either actuator, shape (M,)."""
        switches = (self.starts[:, None, None] + self._phases[0]).ravel()
        times = np.concatenate([self.boundaries(), switches])
        return np.unique(np.clip(times, 0.0, self._duration))

    def actuator_state(
        self, t: ArrayLike, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """theta [rad], theta_dot [rad/s], theta_ddot [rad/s^2] and jerk [rad/s^3], each (N, 2),
        at times t (N,) [s] clipped to [0, duration]; one-sided like ``platform_state``."""
        times: FloatArray = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self._duration)
        side: Literal["left", "right"] = "left" if left else "right"
        segment = np.searchsorted(self.starts, times, side=side) - 1
        segment = np.clip(segment, 0, len(self.starts) - 1)
        phases = _select(self._phases, segment)
        return _evaluate_phases(phases, times - self.starts[segment], left)

    def actuator_jerk(self, t: FloatArray, left: bool = False) -> FloatArray:
        """d^3 theta / dt^3 [rad/s^3], shape (N, 2), at times t (N,) [s]."""
        return self.actuator_state(t, left)[3]

    def platform_state(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        theta, theta_dot, theta_ddot, _ = self.actuator_state(t, left)
        phi = forward_kinematics(theta, self.mech, field="trajectory")
        state = differential_kinematics(phi, self.mech, self.mode, field="trajectory")
        branch = np.abs(np.angle(np.exp(1j * (state.theta - theta)))).max(axis=1)
        if branch.max() > BRANCH_TOL:
            n = int(np.argmax(branch))
            raise Unreachable(
                f"trajectory[{n}]: theta = ({np.degrees(theta[n, 0]):.6g}, "
                f"{np.degrees(theta[n, 1]):.6g}) deg is outside the working mode (its inverse "
                f"kinematics differs by {branch[n]:.3g} rad)",
                field="trajectory",
                index=n,
            )
        phi_dot, phi_ddot = platform_rates(state, theta_dot, theta_ddot)
        return phi, phi_dot, phi_ddot


def actuator_jerk(
    source: Trajectory | ActuatorMotion, t: ArrayLike, left: bool = False
) -> FloatArray:
    """Exact actuator jerk [rad/s^3], shape (N, 2), of a ruckig trajectory at times t (N,) [s].

    Ruckig's profiles have constant jerk in each phase; at a switch the right-hand value is
    returned, the left-hand one with ``left=True``.
    """
    motion = source.motion if isinstance(source, Trajectory) else source
    if not isinstance(motion, ActuatorMotion):
        raise InvalidInput(
            f"actuator_jerk needs a ruckig trajectory, got a motion of type "
            f"{type(motion).__name__}",
            field="trajectory",
        )
    return motion.actuator_jerk(np.atleast_1d(np.asarray(t, dtype=float)), left)


State = tuple[list[float], list[float], list[float]]  # position, velocity, acceleration, each (2,)
Candidate = tuple[tuple[float, float], tuple[float, float]]  # (velocity, acceleration) pair


class _SegmentPlanner:
    """One ruckig instance planning segments under fixed kinematic limits."""

    def __init__(self, limits: KinematicLimits) -> None:
        self.otg = Ruckig(2)
        self.inp = InputParameter(2)
        self.inp.max_velocity = limits.velocity.tolist()
        self.inp.max_acceleration = limits.acceleration.tolist()
        self.inp.max_jerk = limits.jerk.tolist()
        self.scratch = RuckigTrajectory(2)
        self.calls = 0  # segments planned

    def plan(self, start: State, target: State, keep: bool = False) -> Any | None:
        """The ruckig trajectory from ``start`` to ``target``, or None if it is not admissible
        (it detours, misses its target or needs a brake pre-trajectory: module docstring)."""
        self.calls += 1
        inp = self.inp
        inp.current_position, inp.current_velocity, inp.current_acceleration = start
        inp.target_position, inp.target_velocity, inp.target_acceleration = target
        trajectory = RuckigTrajectory(2) if keep else self.scratch
        try:
            result = self.otg.calculate(inp, trajectory)
        except RuckigError:
            return None
        if result != Result.Working:
            return None
        p0, p1 = start[0], target[0]
        slack = POSITION_TOL + OVERSHOOT * max(abs(p1[0] - p0[0]), abs(p1[1] - p0[1]))
        for a, b, extrema in zip(p0, p1, trajectory.position_extrema, strict=True):
            if extrema.min < min(a, b) - slack or extrema.max > max(a, b) + slack:
                return None
        end = trajectory.at_time(trajectory.duration)[0]
        if abs(end[0] - p1[0]) > POSITION_TOL or abs(end[1] - p1[1]) > POSITION_TOL:
            return None
        for profile in trajectory.profiles[0]:
            extra = (profile.brake, getattr(profile, "accel", profile.brake))  # before, after
            if extra[0].duration > 0 or extra[1].duration > 0:
                return None
        return trajectory

    def duration(self, start: State, target: State) -> float:
        """The segment's duration [s], inf if it is not admissible."""
        trajectory = self.plan(start, target)
        return math.inf if trajectory is None else float(trajectory.duration)


class _Chain:
    """Waypoints and their states as plain lists (ruckig reads lists fastest)."""

    def __init__(self, theta: FloatArray, states: WaypointStates) -> None:
        self.theta: list[list[float]] = theta.tolist()
        self.velocity: list[list[float]] = states.velocity.tolist()
        self.acceleration: list[list[float]] = states.acceleration.tolist()

    def ends(self, k: int) -> tuple[State, State]:
        """Start and target state of segment k."""
        return (
            (self.theta[k], self.velocity[k], self.acceleration[k]),
            (self.theta[k + 1], self.velocity[k + 1], self.acceleration[k + 1]),
        )

    def states(self) -> WaypointStates:
        return WaypointStates(np.array(self.velocity), np.array(self.acceleration))


@dataclass(frozen=True)
class _StateBounds:
    """Admissible waypoint states: rest at both ends, within the limits in between, and
    ``|v| + a^2 / (2 jerk) <= velocity`` (else ruckig must brake first)."""

    limits: KinematicLimits
    count: int

    def project(self, k: int, i: int, v: float, a: float) -> tuple[float, float]:
        """The admissible (v, a) nearest to (v, a) at waypoint k for actuator i."""
        if k in (0, self.count - 1):
            return 0.0, 0.0
        vmax = float(self.limits.velocity[i])
        amax = float(self.limits.acceleration[i])
        v = min(max(v, -vmax), vmax)
        cap = min(amax, math.sqrt(max(0.0, 2.0 * float(self.limits.jerk[i]) * (vmax - abs(v)))))
        return float(v), float(min(max(a, -cap), cap))


def _reference_states(theta: FloatArray, limits: KinematicLimits) -> WaypointStates:
    """Waypoint states of a fast jerk-limited reference motion through theta (K, 2) [rad].

    The reference runs along a natural cubic spline through theta in its chord length u [rad],
    u(t) being a rest-to-rest 1-DoF ruckig motion. For each trial ratio of that motion's limits
    (REFERENCE_SHAPES) it is slowed uniformly until the actuators' velocity, acceleration and
    jerk hold on REFERENCE_SAMPLES points; the fastest is kept.
    """
    chords = np.linalg.norm(np.diff(theta, axis=0), axis=1)
    knots = np.concatenate([[0.0], np.cumsum(chords)])
    spline = CubicSpline(knots, theta, axis=0, bc_type="natural")
    speed = np.max(np.abs(spline(np.linspace(0.0, knots[-1], REFERENCE_SAMPLES), 1)), axis=0)
    actuator = (limits.velocity, limits.acceleration, limits.jerk)
    moving = speed > 0  # an actuator may keep still throughout
    base = [float(np.min(x[moving] / speed[moving])) for x in actuator]
    otg, inp, timing = Ruckig(1), InputParameter(1), RuckigTrajectory(1)
    inp.current_position, inp.target_position = [0.0], [float(knots[-1])]

    def path_state(t: FloatArray) -> tuple[FloatArray, ...]:
        """u [rad] and its first three time derivatives at t (N,) [s], each (N,)."""
        phases = _select(_stack([_phase_arrays(timing)]), np.zeros(len(t), dtype=np.intp))
        return tuple(x[:, 0] for x in _evaluate_phases(phases, t, left=False))

    def slowdown(u_limits: tuple[float, float, float]) -> float:
        """How many times slower the reference must run for the actuators' limits to hold."""
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = ([x] for x in u_limits)
        otg.calculate(inp, timing)
        u, ud, udd, uddd = path_state(np.linspace(0.0, timing.duration, REFERENCE_SAMPLES))
        d1, d2, d3 = (spline(u, n) for n in (1, 2, 3))
        rates = (
            d1 * ud[:, None],
            d1 * udd[:, None] + d2 * (ud**2)[:, None],
            d1 * uddd[:, None] + 3.0 * d2 * (ud * udd)[:, None] + d3 * (ud**3)[:, None],
        )
        return max(
            float(np.max(np.abs(x) / bound)) ** (1.0 / n)
            for n, (x, bound) in enumerate(zip(rates, actuator, strict=True), start=1)
        )

    best: tuple[float, tuple[float, float, float]] | None = None
    for shape_a, shape_j in itertools.product(REFERENCE_SHAPES, repeat=2):
        v, a, j = base[0], base[1] * shape_a, base[2] * shape_j
        r = slowdown((v, a, j))
        if best is None or timing.duration * r < best[0]:
            best = (timing.duration * r, (v / r, a / r**2, j / r**3))
    assert best is not None
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = ([x] for x in best[1])
    otg.calculate(inp, timing)
    t = np.linspace(0.0, timing.duration, REFERENCE_SAMPLES)
    _, ud, udd, _ = path_state(np.interp(knots, path_state(t)[0], t))
    velocity = spline(knots, 1) * ud[:, None]
    acceleration = spline(knots, 1) * udd[:, None] + spline(knots, 2) * (ud**2)[:, None]
    velocity[[0, -1]] = 0.0
    acceleration[[0, -1]] = 0.0
    return WaypointStates(velocity, acceleration)


def _candidates(reference: WaypointStates, bounds: _StateBounds) -> list[list[Candidate]]:
    """Admissible states at each waypoint: the reference's slowed by each of DP_SLOWDOWNS, with
    and without its acceleration; f = 0 is rest."""
    out: list[list[Candidate]] = []
    for k in range(bounds.count):
        seen: dict[Candidate, None] = {}  # an ordered set
        for f, keep in itertools.product(DP_SLOWDOWNS, (1.0, 0.0)):
            v = f * reference.velocity[k]
            a = keep * f**2 * reference.acceleration[k]
            (v0, a0), (v1, a1) = (bounds.project(k, i, float(v[i]), float(a[i])) for i in (0, 1))
            seen[((v0, v1), (a0, a1))] = None
        out.append(list(seen))
    return out


def _best_candidates(
    theta: FloatArray,
    candidates: list[list[Candidate]],
    planner: _SegmentPlanner,
    deadline: Deadline,
) -> tuple[WaypointStates, list[float]]:
    """The fastest chain of one candidate per waypoint (dynamic programming over segments),
    and its segment durations [s]."""
    points: list[list[float]] = theta.tolist()
    cost = [0.0]  # fastest time [s] to each candidate of the current waypoint
    choices: list[list[int]] = []  # best predecessor of each candidate, per waypoint from 1
    durations: list[list[list[float]]] = []  # [segment][candidate][predecessor] [s]
    for k in range(len(points) - 1):
        deadline.check("ruckig planner (choosing the pass-through states)")
        step_cost, step_choice, step_durations = [], [], []
        for v1, a1 in candidates[k + 1]:
            target = (points[k + 1], list(v1), list(a1))
            row = [
                planner.duration((points[k], list(v0), list(a0)), target)
                if math.isfinite(c0)
                else math.inf
                for (v0, a0), c0 in zip(candidates[k], cost, strict=True)
            ]
            totals = [c0 + d for c0, d in zip(cost, row, strict=True)]
            j = int(np.argmin(totals))
            step_cost.append(totals[j])
            step_choice.append(j)
            step_durations.append(row)
        cost = step_cost
        choices.append(step_choice)
        durations.append(step_durations)
    if not math.isfinite(cost[0]):
        raise SolverFailed(
            "ruckig planner: no admissible chain of segments through the waypoints, not even "
            "with rest at every waypoint",
            field="waypoints",
        )
    picks = [0]
    for k in range(len(points) - 2, -1, -1):
        picks.append(choices[k][picks[-1]])
    picks.reverse()
    chosen = [candidates[k][c] for k, c in enumerate(picks)]
    segment = [durations[k][picks[k + 1]][picks[k]] for k in range(len(points) - 1)]
    states = WaypointStates(np.array([c[0] for c in chosen]), np.array([c[1] for c in chosen]))
    return states, segment


@dataclass(frozen=True)
class _Search:
    states: WaypointStates
    reference_duration: float  # [s] of the dynamic-programming chain
    sweeps: int


def _pass_through_states(
    theta: FloatArray, limits: KinematicLimits, planner: _SegmentPlanner, deadline: Deadline
) -> _Search:
    """The fastest admissible waypoint states found (module docstring, steps 1 to 3)."""
    count = len(theta)
    bounds = _StateBounds(limits, count)
    candidates = _candidates(_reference_states(theta, limits), bounds)
    start, cost = _best_candidates(theta, candidates, planner, deadline)
    reference_duration = float(sum(cost))
    chain = _Chain(theta, start)
    velocity, acceleration = chain.velocity, chain.acceleration  # changed in place
    scale = (limits.velocity.tolist(), limits.acceleration.tolist())  # [variable][actuator]
    steps = [[[SEARCH_START_STEP] * 2 for _ in range(2)] for _ in range(count)]  # [k][i][var]
    budget_end = time.perf_counter() + SEARCH_BUDGET * max(deadline.remaining(), 0.0)
    sweeps = 0
    totals = [sum(cost)]  # after each sweep [s]
    while sweeps < SEARCH_MAX_SWEEPS and time.perf_counter() < budget_end:
        sweeps += 1
        active = False
        for k, i, var in itertools.product(range(1, count - 1), range(2), range(2)):
            step = steps[k][i][var]
            if step < SEARCH_MIN_STEP:
                continue
            active = True
            v0, a0 = velocity[k][i], acceleration[k][i]
            for sign in (1.0, -1.0):
                delta = sign * step * scale[var][i]
                v, a = bounds.project(k, i, v0 + delta * (var == 0), a0 + delta * (var == 1))
                if v == v0 and a == a0:
                    continue
                velocity[k][i], acceleration[k][i] = v, a
                before = planner.duration(*chain.ends(k - 1))
                after = planner.duration(*chain.ends(k))
                if before + after < cost[k - 1] + cost[k] - SEARCH_GAIN:
                    cost[k - 1], cost[k] = before, after
                    steps[k][i][var] = min(2.0 * step, SEARCH_START_STEP)
                    break
                velocity[k][i], acceleration[k][i] = v0, a0
            else:
                steps[k][i][var] = step / 2
        totals.append(sum(cost))
        if not active:
            break
        if sweeps >= SEARCH_WINDOW:
            window = totals[-SEARCH_WINDOW - 1]
            if window - totals[-1] < SEARCH_RTOL * window:
                break
    return _Search(chain.states(), reference_duration, sweeps)


def _chain_motion(
    problem: PlanProblem, theta: FloatArray, states: WaypointStates, limits: KinematicLimits
) -> ActuatorMotion:
    """The ruckig segments through theta with ``states`` at the waypoints."""
    planner, chain = _SegmentPlanner(limits), _Chain(theta, states)
    segments = []
    for k in range(len(theta) - 1):
        trajectory = planner.plan(*chain.ends(k), keep=True)
        if trajectory is None:
            raise SolverFailed(
                f"ruckig planner: segment {k} (waypoint {k} to {k + 1}) is not admissible",
                field="waypoints",
                index=k,
            )
        segments.append(RuckigSegment.from_ruckig(trajectory))
    return ActuatorMotion(tuple(segments), problem.mech, problem.mode)


def _trajectory(problem: PlanProblem, motion: ActuatorMotion) -> Trajectory:
    return Trajectory(
        motion=motion,
        method="ruckig",
        objective=problem.objective,
        model=problem.model,
        waypoint_times=motion.boundaries(),
        mech=problem.mech,
        mode=problem.mode,
        gravity=problem.gravity,
    )


def _segment_at(trajectory: Trajectory, t: float) -> int:
    """Index of the segment (= of its first waypoint) that holds time t [s]."""
    times = trajectory.waypoint_times
    return int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))


def _verify(trajectory: Trajectory, limits: Limits, name: str) -> bool:
    """Whether ``trajectory`` passes ``verify``; Unreachable, naming the segment, where the
    chain leaves the workspace."""
    try:
        return trajectory.verify(limits).ok
    except Unreachable as error:
        t = trajectory.dense_times()
        n = min(error.index or 0, len(t) - 1)
        k = _segment_at(trajectory, float(t[n]))
        raise Unreachable(
            f"the {name} chain of ruckig segments leaves the workspace between waypoints {k} "
            f"and {k + 1} (near t = {t[n]:.4g} s): {error.message}",
            field="waypoints",
            index=k,
        ) from error


def _check_static_torque(problem: PlanProblem) -> None:
    """Raise Infeasible if gravity alone exceeds a torque limit at a waypoint."""
    if not problem.gravity:
        return
    waypoints = problem.path.waypoints
    rest = np.zeros_like(waypoints)
    static = np.abs(
        actuator_torque(
            waypoints, rest, rest, problem.model, problem.mech, problem.mode, gravity=True
        )
    )
    limit = np.asarray(problem.limits.torque, dtype=float)
    excess = static / limit
    k, i = (int(x) for x in np.unravel_index(int(np.argmax(excess)), excess.shape))
    if excess[k, i] > 1.0 + LIMIT_TOLERANCE:
        raise Infeasible(
            f"the static gravity torque of actuator {i + 1} at waypoint {k} "
            f"({np.degrees(waypoints[k, 0]):.4g}, {np.degrees(waypoints[k, 1]):.4g}) deg is "
            f"{static[k, i]:.4g} N m, above its {limit[i]:.4g} N m limit: slowing the motion "
            "down cannot bring it under",
            field="limits.torque",
            index=i,
        )


def _largest_scale(problem: PlanProblem, trajectory: Trajectory, s: float) -> float:
    """The largest scale that ``tau = s tau_dynamic + tau_static`` allows on the dense samples
    of ``trajectory`` (planned at scale s); Infeasible where the static torque alone is over.
    A chain's acceleration is continuous, so one-sided samples suffice."""
    t = trajectory.dense_times()
    limit = np.asarray(problem.limits.torque, dtype=float)
    sample = trajectory.at(t)
    rest = np.zeros_like(sample.phi)
    static = (
        actuator_torque(sample.phi, rest, rest, problem.model, problem.mech, problem.mode)
        if problem.gravity
        else rest
    )
    over = np.abs(static) > limit * (1.0 + LIMIT_TOLERANCE)
    if over.any():
        n, i = (int(x) for x in np.argwhere(over)[0])
        k = _segment_at(trajectory, float(t[n]))
        raise Infeasible(
            f"the static gravity torque of actuator {i + 1} between waypoints {k} and {k + 1}, "
            f"at phi = ({np.degrees(sample.phi[n, 0]):.4g}, {np.degrees(sample.phi[n, 1]):.4g}) "
            f"deg, is {abs(static[n, i]):.4g} N m, above its {limit[i]:.4g} N m limit: slowing "
            "the motion down cannot bring it under",
            field="limits.torque",
            index=i,
        )
    dynamic = sample.torque - static
    headroom = np.where(dynamic > 0, limit - static, limit + static)
    ratio = np.divide(
        headroom, np.abs(dynamic), out=np.full_like(headroom, np.inf), where=dynamic != 0
    )
    return s * float(np.min(ratio))


@dataclass(frozen=True)
class _Planned:
    trajectory: Trajectory
    scale: float  # s of the kinematic limits
    steps: int  # torque-scaling probes

    @property
    def duration(self) -> float:
        return self.trajectory.duration


def _torque_feasible(
    problem: PlanProblem,
    theta: FloatArray,
    states: WaypointStates,
    limits: KinematicLimits,
    deadline: Deadline,
    name: str,
) -> _Planned:
    """The chain with ``states``, slowed (module docstring) until it passes ``verify``."""
    unit = _chain_motion(problem, theta, states, limits)
    trajectory = _trajectory(problem, unit)
    if _verify(trajectory, problem.limits, name):
        return _Planned(trajectory, 1.0, 0)
    low, high = 0.0, 1.0  # the largest passing s lies in [low, high)
    best: Trajectory | None = None
    probe = min(_largest_scale(problem, trajectory, 1.0), 1.0 - SCALE_RTOL)
    width = SCALE_RTOL  # relative step from the last probe while s is not bracketed
    steps = 0
    while steps < MAX_SCALE_STEPS:
        steps += 1
        deadline.check(f"ruckig planner (torque scaling of the {name} chain)")
        candidate = _trajectory(problem, unit.time_scaled(probe))
        if _verify(candidate, problem.limits, name):
            low, best = probe, candidate
        else:
            high = probe
        if best is not None and high - low <= SCALE_RTOL * high:
            break
        if best is None:  # down to the failing probe's own estimate, or in growing steps
            estimate = _largest_scale(problem, candidate, probe)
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
    return _Planned(best, low, steps)


def _check_rest_to_rest(problem: PlanProblem) -> None:
    for name in ("start_speed", "end_speed"):
        value = getattr(problem, name)
        if value != 0.0:
            raise InvalidInput(
                f"method 'ruckig' plans rest to rest: {name} must be 0, got {value!r} rad/s",
                field=name,
            )


def plan_ruckig(problem: PlanProblem, chaining: Chaining = "auto") -> Trajectory:
    """The jerk-limited chain of time-optimal ruckig segments through ``problem``'s waypoints,
    chained as ``chaining`` says and slowed until the torque limits hold (module docstring).

    Raises InvalidInput (missing acceleration or jerk limit, nonzero start or end speed),
    Unreachable (the chain leaves the workspace), Infeasible (static torque over a limit),
    SolverFailed or SolverTimeout.
    """
    started = time.perf_counter()
    validate_objective(problem.objective, "ruckig")
    if chaining not in CHAININGS:
        raise InvalidInput(
            f"unknown chaining {chaining!r}: choose one of {', '.join(CHAININGS)}",
            field="chaining",
        )
    limits = kinematic_limits(problem.limits)
    _check_rest_to_rest(problem)
    deadline = Deadline(problem.time_limit)
    theta = inverse_kinematics(problem.path.waypoints, problem.mech, problem.mode, "waypoints")
    _check_static_torque(problem)
    rest = WaypointStates.rest(len(theta))
    stop_unit = _chain_motion(problem, theta, rest, limits)
    passing: _Planned | None = None
    extras: dict[str, Any] = {}
    if chaining != "stop" and len(theta) > 2:
        planner = _SegmentPlanner(limits)
        search = _pass_through_states(theta, limits, planner, deadline)
        extras.update(
            reference_duration=search.reference_duration,
            search_sweeps=search.sweeps,
            search_segments=planner.calls,
        )
        try:
            passing = _torque_feasible(
                problem, theta, search.states, limits, deadline, "pass_through"
            )
        except (Unreachable, SolverFailed) as error:
            # in "auto", a pass-through chain that cannot be made feasible leaves stopping
            if chaining == "pass_through" or isinstance(error, SolverTimeout):
                raise
            extras["pass_through_failure"] = error.message
    # Slowing never makes a chain faster: the stop chain needs planning to the end only if,
    # unscaled, it beats the pass-through chain's torque-feasible duration.
    stopping: _Planned | None = None
    if chaining == "stop" or passing is None or stop_unit.duration < passing.duration:
        try:
            stopping = _torque_feasible(problem, theta, rest, limits, deadline, "stop")
        except Unreachable:
            if chaining == "stop" or passing is None:
                raise
    candidates = {"pass_through": passing, "stop": stopping}
    planned = {name: p for name, p in candidates.items() if p is not None}
    if chaining == "auto":
        name = min(planned, key=lambda n: (planned[n].duration, n != "stop"))
    else:
        name = chaining if chaining in planned else "stop"  # two waypoints: the same motion
    chosen = planned[name]
    used = limits.scaled(chosen.scale)
    single = _SegmentPlanner(used).plan(
        (theta[0].tolist(), [0.0, 0.0], [0.0, 0.0]), (theta[-1].tolist(), [0.0, 0.0], [0.0, 0.0])
    )
    single_duration = None if single is None else float(single.duration)
    trajectory = chosen.trajectory
    duration = trajectory.duration
    trajectory.stats.update(
        solve_time=time.perf_counter() - started,
        gridpoints=len(theta) - 1,
        iterations=chosen.steps,
        objective_value=duration,
        solver_status="time_optimal_segments",
        chaining=name,
        chained_duration=duration,
        stop_duration=stop_unit.duration / math.sqrt(chosen.scale),
        single_segment_duration=single_duration,
        chaining_cost=duration / single_duration if single_duration else None,
        torque_feasible_durations={n: p.duration for n, p in planned.items()},
        limit_scale=chosen.scale,
        torque_scaled=chosen.scale < 1.0,
        kinematic_limits=used.as_stats(),
        **extras,
    )
    return trajectory
