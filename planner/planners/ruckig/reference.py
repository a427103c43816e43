"""The pass-through chain's starting states: a reference motion, and the fastest chain of its
slowed states (dynamic programming over segments); docs/ruckig.md, steps 1 and 2.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray
from ruckig import InputParameter, Ruckig
from ruckig import Trajectory as RuckigTrajectory

from planner.deadline import Deadline
from planner.errors import SolverFailed
from planner.planners.ruckig.motion import (
    evaluate_phases,
    phase_arrays,
)
from planner.planners.ruckig.segment import (
    LIMIT_MARGIN,
    REST,
    Candidate,
    KinematicLimits,
    SegmentPlanner,
    StateBounds,
    WaypointStates,
)
from planner.spline import PiecewiseCubic, cubic_spline

__all__ = [
    "DP_SLOWDOWNS",
    "DP_SLOWDOWNS_MANY",
    "FEW_WAYPOINTS",
    "REFERENCE_SAMPLES",
    "REFERENCE_SHAPES",
    "best_candidates",
    "candidates",
    "reference_states",
]

FloatArray = NDArray[np.float64]

REFERENCE_SAMPLES = 2001  # samples of the reference motion when fitting it to the limits
REFERENCE_SHAPES = (0.25, 0.5, 1.0)  # trial acceleration and jerk ratios of the reference's u(t)
DP_SLOWDOWNS = (1.0, 0.95, 0.85, 0.7, 0.5, 0.25, 0.0)  # slowed reference states tried
# ... on up to FEW_WAYPOINTS waypoints; on more, DP_SLOWDOWNS_MANY. The programme costs
# about K n^2 segments for n candidates: on eq. 30 (73 waypoints) 2,047 segments with 7, 425
# with 3, the chain chosen the same (the reference's own states); on few waypoints it is cheap
# and its choice matters (the tests' seeded 3-6 waypoint problems: up to 4% with 4 or 5);
# reference or rest alone (1.0, 0.0) left eq. 30's every 4th waypoint 11% slower
FEW_WAYPOINTS = 12  # up to this many waypoints are few (the search: a second walk)
DP_SLOWDOWNS_MANY = (1.0, 0.7, 0.0)
# ... each with its acceleration kept (1.0); dropping it too (0.0), at 4x the dynamic
# programme's cost, changed one duration of the tests' problems, by 0.05%, for the worse
DP_ACCELERATIONS = (1.0,)


def _reference_path(
    theta: FloatArray, first: Candidate
) -> tuple[FloatArray, PiecewiseCubic, float, float]:
    """The reference's path: knots u (K,) [rad] (chord lengths) and the cubic spline through
    theta (K, 2) [rad] in u, natural, or from a moving start (``first``: its velocity and
    acceleration) leaving along the start's velocity (its acceleration where it is at rest);
    and the start's path speed du/dt [rad/s] and path acceleration [rad/s^2] along it."""
    chords = np.linalg.norm(np.diff(theta, axis=0), axis=1)
    knots = np.concatenate([[0.0], np.cumsum(chords)])
    velocity, acceleration = (np.asarray(x, dtype=float) for x in first)
    lead = velocity if velocity.any() else acceleration
    if not lead.any():
        return knots, cubic_spline(knots, theta, "natural"), 0.0, 0.0
    tangent = lead / np.linalg.norm(lead)
    ends = ((1, tangent), (2, np.zeros(2)))
    spline = cubic_spline(knots, theta, ends)
    return knots, spline, float(tangent @ velocity), float(tangent @ acceleration)


def reference_states(
    theta: FloatArray, limits: KinematicLimits, first: Candidate = REST
) -> WaypointStates:
    """Waypoint states of a fast jerk-limited reference motion through theta (K, 2) [rad].

    The reference runs along a cubic spline through theta in its chord length u [rad]
    (``_reference_path``), u(t) being a 1-DoF ruckig motion to rest, from rest or from the
    start ``first``'s path speed and acceleration. For each trial ratio of that motion's
    limits (REFERENCE_SHAPES) it is slowed uniformly, from rest, until the actuators'
    velocity, acceleration and jerk hold on REFERENCE_SAMPLES points, LIMIT_MARGIN inside each
    limit; the fastest is kept. The margin matters: where u(t) cruises, the reference is one
    cubic in t between two waypoints, so on its binding segment an actuator's jerk would sit
    exactly on the limit, the one state pair where ruckig's shortest profile exists or not by
    the last bit.
    """
    knots, spline, start_speed, start_acceleration = _reference_path(theta, first)
    speed = np.max(np.abs(spline(np.linspace(0.0, knots[-1], REFERENCE_SAMPLES), 1)), axis=0)
    actuator = tuple(
        x * (1.0 - LIMIT_MARGIN) for x in (limits.velocity, limits.acceleration, limits.jerk)
    )
    moving = speed > 0  # an actuator may keep still throughout
    base = [float(np.min(x[moving] / speed[moving])) for x in actuator]
    otg, inp, timing = Ruckig(1), InputParameter(1), RuckigTrajectory(1)
    inp.current_position, inp.target_position = [0.0], [float(knots[-1])]

    def path_state(t: FloatArray) -> tuple[FloatArray, ...]:
        """u [rad] and its first three time derivatives at t (N,) [s], each (N,)."""
        # one trajectory's phases broadcast to every t (selecting copies cost 40% of this)
        start, position, velocity, acceleration, jerk = (
            np.broadcast_to(x, (len(t), *x.shape)) for x in phase_arrays(timing)
        )
        phases = (start, position, velocity, acceleration, jerk)
        return tuple(x[:, 0] for x in evaluate_phases(phases, t, left=False))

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
    inp.current_velocity, inp.current_acceleration = [start_speed], [start_acceleration]
    otg.calculate(inp, timing)
    t = np.linspace(0.0, timing.duration, REFERENCE_SAMPLES)
    u = np.maximum.accumulate(path_state(t)[0])  # from a start, u may first turn back
    _, ud, udd, _ = path_state(np.interp(knots, u, t))
    velocity = spline(knots, 1) * ud[:, None]
    acceleration = spline(knots, 1) * udd[:, None] + spline(knots, 2) * (ud**2)[:, None]
    velocity[[0, -1]] = 0.0
    acceleration[[0, -1]] = 0.0
    return WaypointStates(velocity, acceleration)


def candidates(reference: WaypointStates, bounds: StateBounds) -> list[list[Candidate]]:
    """Admissible states at each waypoint: the reference's slowed by each of DP_SLOWDOWNS (on
    more than FEW_WAYPOINTS waypoints, DP_SLOWDOWNS_MANY), its acceleration times each of
    DP_ACCELERATIONS; f = 0 is rest."""
    out: list[list[Candidate]] = []
    slowdowns = DP_SLOWDOWNS if bounds.count <= FEW_WAYPOINTS else DP_SLOWDOWNS_MANY
    velocity: list[list[float]] = reference.velocity.tolist()  # plain floats: 5x faster here
    acceleration: list[list[float]] = reference.acceleration.tolist()
    for k in range(bounds.count):
        seen: dict[Candidate, None] = {}  # an ordered set
        for f, keep in itertools.product(slowdowns, DP_ACCELERATIONS):
            v = [f * x for x in velocity[k]]
            a = [keep * f**2 * x for x in acceleration[k]]
            (v0, a0), (v1, a1) = (bounds.project(k, i, v[i], a[i]) for i in (0, 1))
            seen[((v0, v1), (a0, a1))] = None
        out.append(list(seen))
    return out


def best_candidates(
    theta: FloatArray,
    options: list[list[Candidate]],
    planner: SegmentPlanner,
    deadline: Deadline,
) -> tuple[WaypointStates, list[float]]:
    """The fastest chain of one candidate per waypoint (dynamic programming over segments),
    and its segment durations [s]."""
    points: list[list[float]] = theta.tolist()
    vmax = planner.limits.velocity.tolist()
    cost = [0.0]  # fastest time [s] to each candidate of the current waypoint
    choices: list[list[int]] = []  # best predecessor of each candidate, per waypoint from 1
    durations: list[list[list[float]]] = []  # [segment][candidate][predecessor] [s]
    for k in range(len(points) - 1):
        deadline.check("ruckig planner (choosing the pass-through states)")
        # Branch and bound: no segment is shorter than its largest actuator move at full
        # velocity, so predecessors (cheapest first) whose cost plus that bound cannot beat the
        # best found are not planned (on eq. 30 that skips 1,397 of 3,444 segments).
        moves = zip(points[k], points[k + 1], vmax, strict=True)
        shortest = max(abs(b - a) / v for a, b, v in moves)  # [s]
        order = sorted(range(len(cost)), key=cost.__getitem__)
        step_cost, step_choice, step_durations = [], [], []
        for v1, a1 in options[k + 1]:
            target = (points[k + 1], list(v1), list(a1))
            row = [math.inf] * len(cost)  # [s], inf where not admissible or not planned
            best, choice = math.inf, 0
            for j in order:
                if not math.isfinite(cost[j]) or cost[j] + shortest > best:
                    break
                v0, a0 = options[k][j]
                row[j] = planner.duration((points[k], list(v0), list(a0)), target, k == 0)
                if (cost[j] + row[j], j) < (best, choice):
                    best, choice = cost[j] + row[j], j
            step_cost.append(best)
            step_choice.append(choice)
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
    chosen = [options[k][c] for k, c in enumerate(picks)]
    segment = [durations[k][picks[k + 1]][picks[k]] for k in range(len(points) - 1)]
    states = WaypointStates(np.array([c[0] for c in chosen]), np.array([c[1] for c in chosen]))
    return states, segment
