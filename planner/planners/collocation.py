"""``collocation``: CasADi direct collocation, with the shape between the waypoints free.

Transcription: each segment between two waypoints lasts a free time ``T_j`` and is split into
n equal intervals. The state is ``(phi, phi_dot, phi_ddot)`` at the knots and the control is the
platform jerk, constant on each interval (the "inverse dynamics with jerk as control" choice):
the platform acceleration is continuous and piecewise linear, phi is a C2 piecewise cubic, and
the state is integrated exactly, so the collocation defects vanish exactly and the trajectory
returned is exactly the one optimised. The acceleration cannot overshoot between knots (unlike
Hermite-Simpson's, which rings at a bang-bang optimum's switches), so the torques converge
smoothly. The limits
(|tau|, |theta_dot|, optional |theta_ddot| and |theta_dddot|) are imposed at both ends and the
midpoint of every interval, once where two meet, with the model restated in CasADi
(``planner.model.symbolic``); one still exceeded between those points is tightened and the problem
solved again from the previous solution (``problem.solve_verified``).

Objectives: ``effort`` (minimum integral of |tau|^2 dt in a given duration, by Simpson's rule on
each interval), ``time`` (minimum duration) and ``peak_torque`` (smallest largest |tau_i| /
torque_i in a given duration). Rest to rest; every waypoint is passed in order, at a free time.
Ipopt solves it with iteration and wall-time limits; the initial guess is the ``toppra``
solution on the spline through the waypoints. The NLP is built once per structure (model,
mechanism, segment and interval counts, objective, which limits, time budget) and cached: the
waypoints, limits and duration are its parameters.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any, TypeVar, cast

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.errors import (
    Infeasible,
    InvalidInput,
    PlannerError,
    SolverFailed,
    SolverTimeout,
    Unreachable,
)
from planner.model.mechanism import Mechanism, WorkingMode
from planner.model.symbolic import actuator_state_function, closure_ratio_function
from planner.planners.path_problem import assemble, stretched_to, timings_of
from planner.planners.toppra import plan_toppra
from planner.problem import Deadline, PlanProblem, solve_verified, validate_objective
from planner.trajectory import Limits, Trajectory

__all__ = ["CollocationMotion", "bounds_and_parameters", "clear_nlp_cache", "plan_collocation"]

FloatArray = NDArray[np.float64]
T = TypeVar("T", ca.MX, NDArray[np.float64])

MIN_INTERVALS = 40  # collocation intervals over the whole trajectory, at the least
MIN_PER_SEGMENT = 2  # collocation intervals per waypoint-to-waypoint segment, at the least
MIN_SEGMENT_TIME = 1e-3  # [s] lower bound of a segment's duration
CLOSURE_MARGIN = 1e-6  # (c / rho)^2 <= 1 - this keeps the inverse kinematics real
IPOPT_MAX_ITER = 3000
IPOPT_BUDGET_SHARE = 0.7  # of the time budget Ipopt may use (each solve); the rest: the fallback
FALLBACK_MIN_TIME = 2.0  # [s] the ruckig fallback's budget at least, though Ipopt spent it all
SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
TIMEOUT = ("Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded", "Maximum_Iterations_Exceeded")
INFEASIBLE = ("Infeasible_Problem_Detected",)


@dataclass(frozen=True)
class CollocationMotion:
    """Piecewise-cubic platform motion: on interval k, ``phi_ddot = a0 + a1 tau``.

    times: (K + 1,) [s]; phi (K + 1, 2) [rad], dphi (K + 1, 2) [rad/s] at the knots;
    a0 (K, 2) [rad/s^2] the acceleration at the interval's start, a1 (K, 2) [rad/s^3] its jerk.
    """

    times: FloatArray
    phi: FloatArray
    dphi: FloatArray
    a0: FloatArray
    a1: FloatArray
    model: str
    mech: Mechanism
    mode: WorkingMode
    gravity: bool

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def knots(self) -> FloatArray:
        return self.times

    def _interval(self, t: FloatArray, left: bool) -> tuple[NDArray[np.intp], FloatArray]:
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        side = np.searchsorted(self.times, t, side="left" if left else "right")
        k = np.clip(side - 1, 0, len(self.a0) - 1)
        return k, (t - self.times[k])[:, None]

    def platform_state(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        k, tau = self._interval(t, left)
        a0, a1 = self.a0[k], self.a1[k]
        phi = self.phi[k] + self.dphi[k] * tau + a0 * tau**2 / 2 + a1 * tau**3 / 6
        return phi, self.dphi[k] + a0 * tau + a1 * tau**2 / 2, a0 + a1 * tau

    def actuator_jerk(self, t: FloatArray, left: bool = False) -> FloatArray:
        """theta_dddot [rad/s^3] (N, 2), exactly, through the CasADi model."""
        k, _ = self._interval(t, left)
        phi, dphi, ddphi = self.platform_state(t, left)
        dddphi = self.a1[k]
        f = actuator_state_function(self.model, self.mech, self.mode, self.gravity)
        out = f.map(len(phi))(phi.T, dphi.T, ddphi.T, dddphi.T)
        return np.asarray(out[3]).T


@dataclass(frozen=True)
class _Structure:
    """What the cached NLP depends on; everything else is a parameter."""

    model: str
    mech: Mechanism
    mode: WorkingMode
    gravity: bool
    segments: int
    per_segment: int
    objective: str
    acceleration: bool
    jerk: bool
    time_limit: float

    @property
    def intervals(self) -> int:
        return self.segments * self.per_segment


@dataclass(frozen=True)
class _Layout:
    """Offsets of the variable blocks in the NLP's decision vector."""

    k: int  # intervals
    s: int  # segments

    @property
    def size(self) -> int:
        return 2 * (self.k + 1) * 3 + self.s + 1

    def split(self, x: ca.MX) -> dict[str, ca.MX]:
        """The symbolic blocks: phi, dphi, u (2, K + 1), T (S,), p (scalar)."""
        blocks, start = {}, 0
        for name, size in self._sizes():
            block = x[start : start + size]
            blocks[name] = block if name in ("T", "p") else ca.reshape(block, 2, size // 2)
            start += size
        return blocks

    def unpack(self, x: FloatArray) -> dict[str, FloatArray]:
        """The numeric blocks: phi, dphi, u (K + 1, 2), T (S,), p (1,)."""
        blocks, start = {}, 0
        for name, size in self._sizes():
            block = np.asarray(x[start : start + size], dtype=float)
            blocks[name] = block if name in ("T", "p") else block.reshape(size // 2, 2)
            start += size
        return blocks

    def pack(self, blocks: dict[str, FloatArray]) -> FloatArray:
        return np.concatenate([np.ravel(blocks[name]) for name, _ in self._sizes()])

    def _sizes(self) -> list[tuple[str, int]]:
        k, s = self.k, self.s
        return [
            ("phi", 2 * (k + 1)),
            ("dphi", 2 * (k + 1)),
            ("u", 2 * (k + 1)),
            ("T", s),
            ("p", 1),
        ]


@dataclass(frozen=True)
class _Nlp:
    solver: ca.Function
    layout: _Layout
    lbg: FloatArray
    ubg: FloatArray


def _polynomial(u0: T, u1: T, h: T) -> tuple[T, T]:
    """Acceleration and jerk of the line through u0, u1 at tau = 0, h (numpy or CasADi)."""
    return u0, (u1 - u0) / h


# NLPs kept per process (4 structures, cold and warm): 65 MB each for 3-5 waypoints, ~500 MB for
# eq. 30's 73; 32 of them let a long fuzz run's workers grow to 4.6 GB each.
NLP_CACHE_SIZE = 8


@lru_cache(maxsize=NLP_CACHE_SIZE)
def _build(structure: _Structure, warm: bool = False) -> _Nlp:
    """The Ipopt solver of ``structure`` and its variable layout (cached per process); with
    ``warm``, the solver that starts from a previous solution's multipliers (``_solve``)."""
    k, s, n = structure.intervals, structure.segments, structure.per_segment
    layout = _Layout(k, s)
    x = ca.MX.sym("x", layout.size)
    v = layout.split(x)
    phi, dphi, u, seg_t, peak = v["phi"], v["dphi"], v["u"], v["T"], v["p"]
    waypoints = ca.MX.sym("waypoints", 2, s + 1)
    limits = ca.MX.sym("limits", 2, 4)  # columns: torque, velocity, acceleration, jerk
    duration = ca.MX.sym("duration")
    seg_of = np.repeat(np.arange(s), n)
    h = ca.repmat(ca.reshape(seg_t[seg_of.tolist()] / n, 1, k), 2, 1)
    a0, a1 = _polynomial(u[:, :-1], u[:, 1:], h)
    p0, v0 = phi[:, :-1], dphi[:, :-1]
    cont = []
    points = []
    for frac in (0.0, 0.5, 1.0):
        tau = frac * h
        p = p0 + v0 * tau + a0 * tau**2 / 2 + a1 * tau**3 / 6
        vv = v0 + a0 * tau + a1 * tau**2 / 2
        points.append((p, vv, a0 + a1 * tau, a1))
        if frac == 1.0:
            cont += [ca.vec(p - phi[:, 1:]), ca.vec(vv - dphi[:, 1:])]
    f = actuator_state_function(structure.model, structure.mech, structure.mode, structure.gravity)
    fm = f.map(3 * k)
    cat = [ca.horzcat(*(pt[i] for pt in points)) for i in range(4)]
    _, theta_dot, theta_ddot, theta_dddot, tau_all = fm(*cat)
    once = [*range(2 * k), 3 * k - 1]  # one state where two intervals meet: one row (not jerk)
    ratio = closure_ratio_function(structure.mech).map(2 * k + 1)(cat[0][:, once])
    g = [*cont, ca.vec(phi[:, list(range(0, k + 1, n))] - waypoints), dphi[:, 0], dphi[:, -1]]
    lbg, ubg = [np.zeros(4 * k + 2 * (s + 1) + 4)], [np.zeros(4 * k + 2 * (s + 1) + 4)]

    def bounded(values: ca.MX, column: int, top: ca.MX | float) -> None:
        scaled = values / ca.repmat(limits[:, column], 1, values.shape[1])
        if isinstance(top, float):  # one two-sided row: half the rows of the KKT system
            g.append(ca.vec(scaled))
            lbg.append(-top * np.ones(values.numel()))
            ubg.append(top * np.ones(values.numel()))
            return
        g.extend([ca.vec(scaled - top), ca.vec(-scaled - top)])
        lbg.append(-np.inf * np.ones(2 * values.numel()))
        ubg.append(np.zeros(2 * values.numel()))

    bounded(tau_all[:, once], 0, peak if structure.objective == "peak_torque" else 1.0)
    bounded(theta_dot[:, once], 1, 1.0)
    if structure.acceleration:
        bounded(theta_ddot[:, once], 2, 1.0)
    if structure.jerk:  # it jumps at the knots: imposed on both sides of each
        bounded(theta_dddot, 3, 1.0)
    g.append(ca.vec(ratio))
    lbg.append(-np.inf * np.ones(2 * (2 * k + 1)))
    ubg.append((1.0 - CLOSURE_MARGIN) * np.ones(2 * (2 * k + 1)))
    if structure.objective != "time":
        g.append(ca.sum1(seg_t) - duration)
        lbg.append(np.zeros(1))
        ubg.append(np.zeros(1))
    if structure.objective == "effort":
        sq = [ca.sum1(tau_all[:, i * k : (i + 1) * k] ** 2) for i in range(3)]
        objective = ca.sum2(h[0, :] / 6 * (sq[0] + 4 * sq[1] + sq[2]))
    elif structure.objective == "time":
        objective = ca.sum1(seg_t)
    else:
        objective = peak
    params = ca.vertcat(ca.vec(waypoints), ca.vec(limits), duration)
    options = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.max_iter": IPOPT_MAX_ITER,
        "ipopt.max_wall_time": IPOPT_BUDGET_SHARE * structure.time_limit,
        "ipopt.tol": 1e-9,
        "ipopt.acceptable_tol": 1e-6,
        "error_on_fail": False,
        "expand": True,
        **_ipopt_options(structure.objective, warm),
    }
    problem: Any = {"x": x, "p": params, "f": objective, "g": ca.vertcat(*g)}
    solver = ca.nlpsol("collocation", "ipopt", problem, cast(Any, options))
    return _Nlp(solver, layout, np.concatenate(lbg), np.concatenate(ubg))


def clear_nlp_cache() -> None:
    """Forget the NLPs built in this process: the next plan of a structure starts cold."""
    _build.cache_clear()


def _guide(problem: PlanProblem, deadline: Deadline) -> Trajectory:
    """The toppra motion on the spline through the waypoints (jerk is not limited there)."""
    return plan_toppra(
        replace(
            problem,
            objective="time",
            limits=replace(problem.limits, jerk=None),
            time_limit=max(deadline.remaining(), 1e-3),
        )
    )


def _initial_guess(guide: Trajectory, structure: _Structure, duration: float | None) -> FloatArray:
    """``guide`` sampled at the collocation times (uniformly slowed or sped up to ``duration``
    when one is given)."""
    layout = _Layout(structure.intervals, structure.segments)
    n = structure.per_segment
    scale = 1.0 if duration is None else duration / guide.duration
    seg_t = np.diff(guide.waypoint_times) * scale
    knots = np.concatenate(
        [[0.0]]
        + [
            guide.waypoint_times[j] * scale + seg_t[j] * np.arange(1, n + 1) / n
            for j in range(len(seg_t))
        ]
    )
    at_knots = guide.at(knots / scale)
    blocks = {
        "phi": at_knots.phi,
        "dphi": at_knots.phi_dot / scale,
        "u": at_knots.phi_ddot / scale**2,
        "T": np.maximum(seg_t, 2 * MIN_SEGMENT_TIME),
        "p": np.array([1.0]),
    }
    blocks["dphi"][[0, -1]] = 0.0
    return layout.pack(blocks)


def _motion(
    problem: PlanProblem, layout: _Layout, per_segment: int, x: FloatArray
) -> CollocationMotion:
    v = layout.unpack(x)
    h = np.repeat(v["T"] / per_segment, per_segment)[:, None]
    a0, a1 = _polynomial(v["u"][:-1], v["u"][1:], h)
    return CollocationMotion(
        times=np.concatenate([[0.0], np.cumsum(h[:, 0])]),
        phi=v["phi"],
        dphi=v["dphi"],
        a0=a0,
        a1=a1,
        model=problem.model,
        mech=problem.mech,
        mode=problem.mode,
        gravity=problem.gravity,
    )


def _structure(problem: PlanProblem, objective: str, per_segment: int | None) -> _Structure:
    segments = len(problem.path.waypoints) - 1
    n = per_segment or max(MIN_PER_SEGMENT, math.ceil(MIN_INTERVALS / segments))
    return _Structure(
        model=problem.model,
        mech=problem.mech,
        mode=problem.mode,
        gravity=problem.gravity,
        segments=segments,
        per_segment=n,
        objective=objective,
        acceleration=problem.limits.acceleration is not None,
        jerk=problem.limits.jerk is not None,
        time_limit=float(problem.time_limit),
    )


def _ipopt_options(objective: str, warm: bool) -> dict[str, object]:
    """Ipopt's Hessian, barrier and start options for ``objective``, chosen by measurement.

    Minimum time: L-BFGS and the adaptive barrier. The exact Hessian of the torques costs more
    than all else of an iteration: without it issue 9's 4-waypoint problem takes 24 iterations
    instead of 39, seven problems 0.5-0.8 s instead of 0.8-1.2 s, the same optimum to 2e-6.
    Effort and peak torque: the exact Hessian (9 and 14 iterations on eq. 29 and 30, against 28
    and 26 with L-BFGS). Warm (the re-solve after a tightening): from the previous primal-dual
    point with small bound pushes, so the few changed constraints are repaired, not solved anew.
    """
    options: dict[str, object] = {}
    if objective == "time":
        options.update(
            {"ipopt.hessian_approximation": "limited-memory", "ipopt.mu_strategy": "adaptive"}
        )
    if warm:
        options.update(
            {
                "ipopt.warm_start_init_point": "yes",
                "ipopt.warm_start_bound_push": 1e-9,
                "ipopt.warm_start_mult_bound_push": 1e-9,
                "ipopt.mu_init": 1e-6,
            }
        )
    return options


def bounds_and_parameters(
    problem: PlanProblem, structure: _Structure, limits: Limits, duration: float | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The NLP's variable bounds lbx, ubx and its parameter vector (waypoints, limits, duration)."""
    layout = _Layout(structure.intervals, structure.segments)
    lbx, ubx = np.full(layout.size, -np.inf), np.full(layout.size, np.inf)
    lbx[layout.size - 1 - layout.s : layout.size - 1] = MIN_SEGMENT_TIME
    lbx[-1], ubx[-1] = (0.0, np.inf) if structure.objective == "peak_torque" else (0.0, 0.0)
    unit = (1.0, 1.0)  # a limit not asked for: its rows are not built
    table = np.column_stack(
        [limits.torque, limits.velocity, limits.acceleration or unit, limits.jerk or unit]
    )
    waypoints = problem.path.waypoints.ravel()
    return lbx, ubx, np.concatenate([waypoints, table.ravel(order="F"), [duration or 0.0]])


def _solve(
    problem: PlanProblem,
    structure: _Structure,
    limits: Limits,
    duration: float | None,
    x0: FloatArray,
    deadline: Deadline,
    multipliers: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, dict[str, object], tuple[FloatArray, FloatArray]]:
    """One Ipopt solve from ``x0`` (and, warm, the previous solve's ``multipliers`` of the
    bounds and constraints): the solution, its statistics and its multipliers."""
    deadline.check("collocation planner")
    nlp = _build(structure, warm=multipliers is not None)
    lbx, ubx, params = bounds_and_parameters(problem, structure, limits, duration)
    started = time.perf_counter()
    start = {} if multipliers is None else {"lam_x0": multipliers[0], "lam_g0": multipliers[1]}
    result = nlp.solver(x0=x0, p=params, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg, **start)
    stats = nlp.solver.stats()
    status = str(stats.get("return_status", "unknown"))
    info: dict[str, object] = {
        "iterations": int(stats.get("iter_count", 0)),
        "solver_status": status,
        "objective_value": float(result["f"]),
        "ipopt_time": time.perf_counter() - started,
    }
    if status in TIMEOUT:
        raise SolverTimeout(
            f"Ipopt stopped at its budget ({status}: {info['iterations']} iterations, "
            f"{structure.time_limit:g} s)",
            field="time_limit",
        )
    if status in INFEASIBLE:
        raise Infeasible(
            f"collocation: Ipopt found the problem locally infeasible ({status})", field="limits"
        )
    if status not in SUCCESS:
        raise SolverFailed(f"collocation: Ipopt ended with {status}", field="method")
    lam = (np.asarray(result["lam_x"]).ravel(), np.asarray(result["lam_g"]).ravel())
    return np.asarray(result["x"]).ravel(), info, lam


def plan_collocation(problem: PlanProblem, per_segment: int | None = None) -> Trajectory:
    """The ``collocation`` plan of ``problem`` (``per_segment`` intervals per segment, or auto).

    With objective ``time`` and no jerk limit the result is never slower than the ``toppra`` time
    on the spline path (a feasible free path): if the verified optimum were, the grid is refined
    once, and failing that (or its solve) the toppra motion is returned, ``stats["fallback"]``.
    """
    validate_objective(problem.objective, "collocation")
    if problem.objective != "time" and problem.duration is None:
        raise InvalidInput(
            f"objective {problem.objective!r} needs a duration [s]", field="duration"
        )
    deadline = Deadline(problem.time_limit)
    started = time.perf_counter()
    guide = _guide(problem, deadline)
    duration = None if problem.objective == "time" else problem.duration
    shortest: float | None = None
    if duration is not None and duration < guide.duration:
        shortest = _solve_verified(problem, guide, "time", None, per_segment, deadline).duration
        if duration < shortest * (1 - 1e-6):
            raise Infeasible(
                f"the requested duration of {duration:.6g} s is too short for these limits: "
                f"the shortest feasible duration found is {shortest:.6g} s",
                field="duration",
            )
    try:
        trajectory = _solve_verified(
            problem, guide, problem.objective, duration, per_segment, deadline
        )
    except SolverFailed as error:
        trajectory = _fallback(problem, guide, duration, error, deadline)
    comparable = problem.limits.jerk is None  # toppra's motion ignores jerk limits
    if problem.objective == "time" and comparable and trajectory.duration > guide.duration:
        finer = 2 * int(trajectory.stats["intervals_per_segment"])
        reason = "slower than toppra on the finer grid too"
        try:
            trajectory = _solve_verified(problem, guide, "time", None, finer, deadline)
        except SolverFailed as error:  # its budget, or the motion left the workspace (fuzz)
            reason, trajectory = f"the finer grid's solve failed: {error.message}", guide
        if trajectory is guide or trajectory.duration > guide.duration:
            stats = {**guide.stats, "fallback": "toppra", "fallback_reason": reason}
            trajectory = replace(guide, method="collocation", stats=stats)
    trajectory.stats.update(
        solve_time=time.perf_counter() - started,
        shortest_duration=shortest,
        toppra_duration=guide.duration,
    )
    if problem.objective == "peak_torque":
        trajectory.stats["peak_torque_ratio"] = max(
            trajectory.verify(problem.limits).max_torque_ratio
        )
    return trajectory


def _fallback(
    problem: PlanProblem,
    guide: Trajectory,
    duration: float | None,
    error: SolverFailed,
    deadline: Deadline,
) -> Trajectory:
    """What a feasible request gets when Ipopt fails, with ``stats["fallback"]`` and the reason:

    - without a jerk limit, the verified toppra motion along the path (time), or that motion
      slowed uniformly to ``duration`` (effort, peak torque: slowing a motion that keeps the
      torque limits keeps them, ``stretched_to``);
    - with a jerk limit (toppra's path acceleration jumps), the ruckig chain through the same
      waypoints (which needs an acceleration limit too), played slower to ``duration`` if one
      is asked for.

    A tightening's re-solve may spend Ipopt's budget: ruckig still gets FALLBACK_MIN_TIME.
    """
    stats = {"fallback_reason": error.message}
    if problem.limits.jerk is None:
        timings = timings_of(guide)
        if timings is None:
            raise error
        if duration is None:
            return replace(
                guide, method="collocation", stats={**guide.stats, **stats, "fallback": "toppra"}
            )
        slowed = assemble(
            problem,
            stretched_to(timings, duration),
            "collocation",
            {**guide.stats, **stats, "fallback": "toppra_slowed"},
        )
    else:
        if problem.limits.acceleration is None:
            raise error
        from planner.planners.ruckig import ActuatorMotion, plan_ruckig

        try:
            budget = max(deadline.remaining(), FALLBACK_MIN_TIME)
            chain = plan_ruckig(replace(problem, objective="time", time_limit=budget))
        except PlannerError:
            raise error from None
        stats = {**chain.stats, **stats, "fallback": "ruckig"}
        if duration is None:
            return replace(chain, method="collocation", objective=problem.objective, stats=stats)
        motion = chain.motion
        if not isinstance(motion, ActuatorMotion) or duration < motion.duration:
            raise error
        scaled = motion.time_scaled((motion.duration / duration) ** 2)
        slowed = replace(
            chain,
            motion=scaled,
            waypoint_times=scaled.boundaries(),
            method="collocation",
            objective=problem.objective,
            stats={**stats, "fallback": "ruckig_slowed"},
        )
    check = slowed.verify(problem.limits)
    if not check.ok:
        raise error
    return replace(slowed, verification=check)


def _solve_verified(
    problem: PlanProblem,
    guide: Trajectory,
    objective: str,
    duration: float | None,
    per_segment: int | None,
    deadline: Deadline,
) -> Trajectory:
    """Collocation for ``objective`` from ``guide``, tightened until it verifies."""
    structure = _structure(problem, objective, per_segment)
    layout = _build(structure).layout
    last: dict[str, Any] = {"x": _initial_guess(guide, structure, duration), "lam": None}

    def solve(limits: Limits) -> Trajectory:
        x, info, lam = _solve(
            problem, structure, limits, duration, last["x"], deadline, last["lam"]
        )
        last.update(x=x, lam=lam)
        info.update(gridpoints=structure.intervals + 1, intervals_per_segment=structure.per_segment)
        return Trajectory(
            motion=_motion(problem, layout, structure.per_segment, x),
            method="collocation",
            objective=objective,
            model=problem.model,
            waypoint_times=np.concatenate([[0.0], np.cumsum(layout.unpack(x)["T"])]),
            mech=problem.mech,
            mode=problem.mode,
            gravity=problem.gravity,
            stats=info,
        )

    try:
        return solve_verified(problem, solve, "collocation", deadline)
    except Unreachable as error:  # the optimiser's motion, not the user's input, left it
        raise SolverFailed(
            f"collocation: the optimised motion left the workspace: {error.message}",
            field="method",
        ) from error
