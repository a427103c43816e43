"""The collocation NLP's starting point, the ``toppra`` guide, and the ``ruckig`` chain.

``_guide`` is the toppra motion on the spline through the waypoints (time-optimal along the
path, jerk not limited); it is the starting point, what the free path is measured against
(``plan``) and what a failed solve without a jerk limit falls back to (``fallback``).
``_initial_guess`` samples it at the collocation knots as a decision vector
(``structure._Layout``), with the start's rates where the motion leaves a moving start.

Under a jerk limit the guide's acceleration jumps, so its jerk at the knots is far above the
limit; ``_chain``, the ruckig chain through the same waypoints, keeps every limit, but started
from it Ipopt takes as many iterations as from the guide (on 10 seeded jerk-limited problems
of benchmarks.perf.collocation 626 against 603 for minimum time, 150 against 148 for peak
torque, 80 against 82 for effort: an interior-point method leaves a feasible start's
neighbourhood at once, and L-BFGS learns its curvature anew either way), at 40-130 ms more a
plan; so the chain is what a failed jerk-limited solve falls back to, not where it starts.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.errors import Infeasible, PlannerError, SolverTimeout
from planner.planners.collocation.structure import MIN_SEGMENT_TIME, _Layout, _Structure
from planner.planners.path_problem import check_rest_points
from planner.planners.toppra import plan_toppra
from planner.problem import PlanProblem
from planner.start import PlatformStart
from planner.torque_speed import FIELD as TORQUE_SPEED
from planner.trajectory import Trajectory

__all__: list[str] = []

FloatArray = NDArray[np.float64]

WARP_GRID = 2049  # points of the warp's inverse, interpolated
# [-] the torque limits' factors a guide may be timed under where the problem's own give the
# spline no timing (``_guide``), tried in turn
RELAXED_TORQUE = (2.0, 4.0, 8.0)
TORQUE_FIELDS = ("limits.torque", TORQUE_SPEED)  # the Infeasible of a spline the torque stops


def _guide(problem: PlanProblem, deadline: Deadline) -> Trajectory:
    """The toppra motion on the spline through the waypoints (jerk is not limited there). From
    a moving start too fast for the path, the motion along the same path from rest at the
    start pose: a starting point still, the free path may take the start (it then is no
    feasible motion of the problem: ``fallback.starts_in_the_start`` tells)."""
    return _on_the_spline(_path_problem(problem, deadline))


def _relaxed_guide(problem: PlanProblem, deadline: Deadline, error: Infeasible) -> Trajectory:
    """Where the spline has no timing within the torque limits (``error``, the guide's
    Infeasible naming them: gravity above them on the way, or the torque-speed envelope), the
    spline's timing under torque limits RELAXED_TORQUE times larger, the first that has one,
    marked ``stats["guide_relaxed"]`` (the factor). The free path may still pass where the
    spline cannot (a moving platform is carried through such poses), and this is where its
    solve starts: a starting point, never a motion of the problem (``plan`` neither compares
    with it nor falls back to it). Raises ``error`` where no relaxation times the spline, or
    where the platform must rest at a pose whose gravity alone is above a limit
    (``check_rest_points``: no motion can help there). Measured on the start-state fuzz
    (1,000 collocation re-plans, seed 2033): 4 such starts, taken from valid plans, were
    refused before."""
    if error.field not in TORQUE_FIELDS:
        raise error
    check_rest_points(problem)
    path_problem = _path_problem(problem, deadline)
    for factor in RELAXED_TORQUE:
        torque = (factor * problem.limits.torque[0], factor * problem.limits.torque[1])
        limits = replace(path_problem.limits, torque=torque, torque_speed=None)
        try:
            guide = _on_the_spline(replace(path_problem, limits=limits))
        except Infeasible:
            continue
        guide.stats["guide_relaxed"] = factor
        return guide
    raise error


def _path_problem(problem: PlanProblem, deadline: Deadline) -> PlanProblem:
    """``problem`` as the guide's toppra problem: minimum time, no duration, no jerk limit."""
    return replace(
        problem,
        method="toppra",
        objective="time",
        duration=None,
        limits=replace(problem.limits, jerk=None),
        deadline=deadline,
    )


def _on_the_spline(path_problem: PlanProblem) -> Trajectory:
    """The toppra plan of ``path_problem``, or from rest at its start pose where its start is
    too fast for the path (``_guide``)."""
    try:
        return plan_toppra(path_problem)
    except Infeasible as error:
        platform = path_problem.platform
        if error.field != "start.velocity" or platform is None:
            raise
        still = PlatformStart(platform.phi, np.zeros(2), np.zeros(2))
        return plan_toppra(replace(path_problem, platform=still))


def _chain(problem: PlanProblem) -> Trajectory | None:
    """The ruckig chain through ``problem``'s waypoints, time-optimal (it needs acceleration
    and jerk limits: None without them, or where ruckig finds no chain). A timeout is raised."""
    if problem.limits.acceleration is None or problem.limits.jerk is None:
        return None
    from planner.planners.ruckig import plan_ruckig

    try:
        return plan_ruckig(replace(problem, method="ruckig", objective="time", duration=None))
    except SolverTimeout:
        raise
    except PlannerError:
        return None


def _initial_guess(
    guide: Trajectory, structure: _Structure, duration: float | None, problem: PlanProblem
) -> FloatArray:
    """``guide`` sampled at the collocation times, played in ``duration`` when one is given
    (``_time_map``): the decision vector (size,) of ``structure``'s layout, each segment
    split into its equal intervals, p = 1; the path speed zero at the end and, at the start,
    the start's platform rate (zero at rest) and, under a jerk limit, its acceleration."""
    layout = _Layout.of(structure)
    n = structure.per_segment
    to_guide, rate, curve, to_plan = _time_map(guide, duration, problem)
    ends = to_plan(guide.waypoint_times)  # [s] the waypoint times of the guess
    seg_t = np.diff(ends)
    knots = np.concatenate(
        [[0.0]] + [ends[j] + seg_t[j] * np.arange(1, n + 1) / n for j in range(len(seg_t))]
    )
    at_knots = guide.at(to_guide(knots))
    speed, bend = rate(knots)[:, None], curve(knots)[:, None]
    blocks = {
        "phi": at_knots.phi,
        "dphi": at_knots.phi_dot * speed,
        "u": at_knots.phi_ddot * speed**2 + at_knots.phi_dot * bend,
        "T": np.maximum(seg_t, 2 * MIN_SEGMENT_TIME),
        "p": np.array([1.0]),
    }
    if structure.rms:  # the guide's integral of tau^2 dt, by the trapezoid rule
        squares = at_knots.torque**2
        steps = 0.5 * np.diff(knots)[:, None] * (squares[:-1] + squares[1:])
        blocks["E"] = np.vstack([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    platform = problem.platform
    blocks["dphi"][0] = 0.0 if platform is None else platform.phi_dot
    blocks["dphi"][-1] = 0.0
    if platform is not None and structure.jerk:
        blocks["u"][0] = platform.phi_ddot
    return layout.pack(blocks)


Map = Callable[[FloatArray], FloatArray]


def _time_map(
    guide: Trajectory, duration: float | None, problem: PlanProblem
) -> tuple[Map, Map, Map, Map]:
    """How the guess plays ``guide`` in ``duration`` [s]: the guide's time s(t) at the guess's
    times t, ds/dt, d^2s/dt^2, and t(s). Uniformly (s = t D_g / D), but from a moving start
    the guide leaves at: there s = D_g w(t / D) with w' (0) = a = D / D_g, so that ds/dt = 1 at
    t = 0 (the guess leaves the start at its speed), and w monotone on [0, 1]:
    w(x) = 1 - (1 - x)^a slowing down (a > 1), w(x) = a x + (1 - a)(3x^2 - 2x^3) speeding up."""
    d_g = guide.duration
    d = d_g if duration is None else duration
    a = d / d_g
    platform = problem.platform
    moving = platform is not None and platform.speed > 0.0
    leaves = moving and bool(np.allclose(guide.at([0.0]).phi_dot[0], platform.phi_dot))  # type: ignore[union-attr]
    if duration is None or not leaves:
        return (
            lambda t: np.asarray(t) / a,
            lambda t: np.full(np.shape(t), 1.0 / a),
            lambda t: np.zeros(np.shape(t)),
            lambda s: np.asarray(s) * a,
        )
    w, dw, ddw = _warp(a)
    grid = np.linspace(0.0, 1.0, WARP_GRID)
    return (
        lambda t: d_g * w(np.asarray(t) / d),
        lambda t: (d_g / d) * dw(np.asarray(t) / d),
        lambda t: (d_g / d**2) * ddw(np.asarray(t) / d),
        lambda s: d * np.interp(np.asarray(s) / d_g, w(grid), grid),
    )


def _warp(a: float) -> tuple[Map, Map, Map]:
    """w, w' and w'' of ``_time_map``'s warp with w'(0) = a."""
    if a > 1.0:
        return (
            lambda x: 1.0 - (1.0 - x) ** a,
            lambda x: a * (1.0 - x) ** (a - 1.0),
            lambda x: -a * (a - 1.0) * (1.0 - x) ** (a - 2.0),
        )
    return (
        lambda x: a * x + (1 - a) * (3 * x**2 - 2 * x**3),
        lambda x: a + (1 - a) * 6 * x * (1 - x),
        lambda x: (1 - a) * (6 - 12 * x),
    )
