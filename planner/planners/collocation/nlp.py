"""The collocation NLP: its variables, constraints and objective, built once per structure.

Decision vector (``_Layout``), for K intervals over S segments: phi, phi_dot and the platform
acceleration u at the K + 1 knots, each (2, K + 1) [rad], [rad/s], [rad/s^2]; the segment
durations T (S,) [s]; and p, the peak torque ratio (``peak_torque``; held at 0 otherwise).
Parameters: the waypoints (2, S + 1) [rad], the limits (2, 4) (columns torque [N m], velocity
[rad/s], acceleration [rad/s^2], jerk [rad/s^3], each actuator a row) and the duration [s].

Constraints, in the order of the rows: continuity of phi and phi_dot where two intervals meet
(the state integrated exactly, ``motion._polynomial``); phi at the segment ends equal to the
waypoints; rest at both ends; the limits, each divided by its own so that every row reads
|value| / limit <= 1 (or <= p), at both ends and the midpoint of each interval, once where two
meet (the jerk, which jumps at a knot, on both sides of each); the closure ratio (c / rho)^2 at
the same points, within 1 - CLOSURE_MARGIN; and, but for ``time``, the sum of T equal to the
duration. The structure (``_Structure``) fixes the sizes and which rows exist; everything else
is a parameter, so one NLP serves every problem of a structure (``_build``, cached).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, cast

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.model.mechanism import Mechanism, WorkingMode
from planner.model.symbolic import actuator_state_function, closure_ratio_function
from planner.planners.collocation.motion import _polynomial
from planner.planners.collocation.options import _solver_options
from planner.problem import PlanProblem
from planner.trajectory import Limits

__all__ = [
    "CLOSURE_MARGIN",
    "MIN_INTERVALS",
    "MIN_PER_SEGMENT",
    "MIN_SEGMENT_TIME",
    "NLP_CACHE_SIZE",
    "bounds_and_parameters",
    "clear_nlp_cache",
]

FloatArray = NDArray[np.float64]

MIN_INTERVALS = 40  # collocation intervals over the whole trajectory, at the least
MIN_PER_SEGMENT = 2  # collocation intervals per waypoint-to-waypoint segment, at the least
MIN_SEGMENT_TIME = 1e-3  # [s] lower bound of a segment's duration
CLOSURE_MARGIN = 1e-6  # (c / rho)^2 <= 1 - this keeps the inverse kinematics real
# NLPs kept per process: four structures, cold and warm. Each costs memory: 65 MB for 3-5
# waypoints and ~500 MB for eq. 30's 73 (CasADi's expanded SX graphs and Ipopt's derivative
# functions); with 32 kept, a worker that plans many random problems grows to 4.6 GB.
NLP_CACHE_SIZE = 8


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
        """The decision vector (size,) of the numeric blocks ``unpack`` returns."""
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
    """A built NLP: its Ipopt solver, its variable layout and its constraint bounds (rows,)."""

    solver: ca.Function
    layout: _Layout
    lbg: FloatArray
    ubg: FloatArray


def _structure(problem: PlanProblem, objective: str, per_segment: int | None) -> _Structure:
    """The structure of ``problem``'s NLP for ``objective``, with ``per_segment`` intervals per
    segment (or enough for MIN_INTERVALS in all, at least MIN_PER_SEGMENT each)."""
    segments = len(problem.geometry.waypoints) - 1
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
    for frac in (0.0, 0.5, 1.0):  # each interval's start, midpoint and end
        tau = frac * h
        p = p0 + v0 * tau + a0 * tau**2 / 2 + a1 * tau**3 / 6
        vv = v0 + a0 * tau + a1 * tau**2 / 2
        points.append((p, vv, a0 + a1 * tau, a1))
        if frac == 1.0:  # the state integrated to the end meets the next knot's
            cont += [ca.vec(p - phi[:, 1:]), ca.vec(vv - dphi[:, 1:])]
    f = actuator_state_function(structure.model, structure.mech, structure.mode, structure.gravity)
    fm = f.map(3 * k)
    cat = [ca.horzcat(*(pt[i] for pt in points)) for i in range(4)]  # (2, 3K): starts, mids, ends
    _, theta_dot, theta_ddot, theta_dddot, tau_all = fm(*cat)
    once = [*range(2 * k), 3 * k - 1]  # one state where two intervals meet: one row (not jerk)
    ratio = closure_ratio_function(structure.mech).map(2 * k + 1)(cat[0][:, once])
    g = [*cont, ca.vec(phi[:, list(range(0, k + 1, n))] - waypoints), dphi[:, 0], dphi[:, -1]]
    lbg, ubg = [np.zeros(4 * k + 2 * (s + 1) + 4)], [np.zeros(4 * k + 2 * (s + 1) + 4)]

    def bounded(values: ca.MX, column: int, top: ca.MX | float) -> None:
        """Rows |values / limits[:, column]| <= top: one two-sided row each for a number, two
        one-sided rows each for a variable (p)."""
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
    objective = _objective(structure, tau_all, h, seg_t, peak)
    params = ca.vertcat(ca.vec(waypoints), ca.vec(limits), duration)
    problem: Any = {"x": x, "p": params, "f": objective, "g": ca.vertcat(*g)}
    options = _solver_options(structure.objective, structure.time_limit, warm)
    solver = ca.nlpsol("collocation", "ipopt", problem, cast(Any, options))
    return _Nlp(solver, layout, np.concatenate(lbg), np.concatenate(ubg))


def _objective(structure: _Structure, tau_all: ca.MX, h: ca.MX, seg_t: ca.MX, peak: ca.MX) -> ca.MX:
    """The NLP's objective: for ``effort`` the integral of |tau|^2 dt by Simpson's rule on each
    interval (``tau_all`` (2, 3K): the torques at the starts, midpoints and ends; ``h`` (2, K)
    the interval lengths), for ``time`` the sum of the segment durations, else the peak p."""
    k = structure.intervals
    if structure.objective == "effort":
        sq = [ca.sum1(tau_all[:, i * k : (i + 1) * k] ** 2) for i in range(3)]
        return ca.sum2(h[0, :] / 6 * (sq[0] + 4 * sq[1] + sq[2]))
    if structure.objective == "time":
        return ca.sum1(seg_t)
    return peak


def clear_nlp_cache() -> None:
    """Forget every NLP built in this process: the next plan of each structure builds its own
    (what a cold start costs, measured by ``benchmarks.perf.targets``)."""
    _build.cache_clear()


def bounds_and_parameters(
    problem: PlanProblem, structure: _Structure, limits: Limits, duration: float | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The NLP's variable bounds lbx, ubx (size,) and its parameter vector: the waypoints
    (S + 1, 2) [rad] row by row, the limits (2, 4) column by column, the duration [s] (0 for
    ``time``)."""
    layout = _Layout(structure.intervals, structure.segments)
    lbx, ubx = np.full(layout.size, -np.inf), np.full(layout.size, np.inf)
    lbx[layout.size - 1 - layout.s : layout.size - 1] = MIN_SEGMENT_TIME
    lbx[-1], ubx[-1] = (0.0, np.inf) if structure.objective == "peak_torque" else (0.0, 0.0)
    unit = (1.0, 1.0)  # a limit not asked for: its rows are not built
    table = np.column_stack(
        [limits.torque, limits.velocity, limits.acceleration or unit, limits.jerk or unit]
    )
    waypoints = problem.geometry.waypoints.ravel()
    return lbx, ubx, np.concatenate([waypoints, table.ravel(order="F"), [duration or 0.0]])
