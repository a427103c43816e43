"""The ``collocation`` planner's NLP restated stage by stage, for Fatrop's and HPIPM's detection.

Stage k (knot k, k = 0..K) has the state ``x_k = (phi, phi_dot, phi_ddot, h_prev[, t])`` and the
control ``u_k = (phi_dddot, h)`` (the jerk and the length of interval k); the gap
``x_{k+1} = F(x_k, u_k)`` is the planner's exact cubic integration, ``h_prev`` carries the interval
length so that all intervals of one segment have one length (``h_k = h_prev_k`` inside a segment,
free at its first knot) and ``t`` the elapsed time for a fixed duration. The limits are imposed at
the planner's check points (both ends and the midpoint of every interval), once each: the end of
interval k and the start of k + 1 are one state, so torque, velocity, acceleration and closure
are imposed at the start and middle of each interval and at the last knot, the jerk (which
changes at the knots) at all three. Its optimum is the planner's (``benchmarks.nlp.solvers``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.model.symbolic import (
    MECHANISM_PARAMETERS,
    parametric_actuator_state_function,
    parametric_closure_ratio_function,
)
from planner.planners import collocation as col

__all__ = ["NU", "Stagewise", "stagewise"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Stagewise:
    """The stage-wise NLP of a structure: decision vector [x_0, u_0, ..., x_K], rows
    [gap_0, path_0, gap_1, path_1, ..., path_K] (what Fatrop's and HPIPM's detection need)."""

    nlp: dict[str, Any]
    lbg: FloatArray
    ubg: FloatArray
    equality: list[bool]
    nx: int
    nu: int
    limit_ratio: ca.Function  # (w, p) -> largest |value| / limit at the check points
    to_blocks: Callable[[FloatArray], FloatArray]
    from_blocks: Callable[[FloatArray], FloatArray]


NU = 3  # control of a stage: jerk (2) [rad/s^3], interval length h [s]


def stagewise(structure: Any, gap_sign: float = 1.0) -> Stagewise:
    """The stage-wise transcription of ``structure`` (module docstring); ``gap_sign`` -1 writes
    the gaps as ``F(x_k, u_k) - x_{k+1}``."""
    k_total, s, n = structure.intervals, structure.segments, structure.per_segment
    timed = structure.objective != "time"
    nx = 7 + int(timed)
    npar = col.parameter_count(s)  # the planner's: waypoints, limits, duration, mechanism, start
    stage, last, inner, final = _stage_functions(structure, timed, nx, npar)
    in_lo, in_hi = _bounds(inner)
    fin_lo, fin_hi = _bounds(final)
    in_lim, fin_lim = _limit_mask(inner), _limit_mask(final)

    X = [ca.MX.sym(f"x{k}", nx) for k in range(k_total + 1)]
    U = [ca.MX.sym(f"u{k}", NU) for k in range(k_total)]
    p = ca.MX.sym("p", npar)
    waypoints = ca.reshape(p[: 2 * (s + 1)], 2, s + 1)
    duration = p[2 * (s + 1) + 8]
    w: list[ca.MX] = []
    g: list[ca.MX] = []
    lbg: list[FloatArray] = []
    ubg: list[FloatArray] = []
    equality: list[bool] = []
    ratio_parts: list[ca.MX] = []
    objective: Any = 0

    def add(expr: ca.MX, lo: FloatArray | float, hi: FloatArray | float, eq: bool) -> None:
        size = expr.shape[0]
        g.append(expr)
        lbg.append(np.broadcast_to(lo, (size,)).astype(float))
        ubg.append(np.broadcast_to(hi, (size,)).astype(float))
        equality.extend([eq] * size)

    for k in range(k_total):
        w += [X[k], U[k]]
        x_next, rows, cost_k = stage(X[k], U[k], p)
        objective += cost_k
        add(gap_sign * (X[k + 1] - x_next), 0.0, 0.0, True)
        add(rows, in_lo, in_hi, False)
        ratio_parts.append(ca.fabs(rows[np.flatnonzero(in_lim).tolist()]))
        if k == 0:
            add(X[0][2:4], 0.0, 0.0, True)  # at rest
            add(X[0][6] - U[0][2], 0.0, 0.0, True)  # h_prev_0 = h_0
            if timed:
                add(X[0][7], 0.0, 0.0, True)
        if k % n == 0:
            add(X[k][0:2] - waypoints[:, k // n], 0.0, 0.0, True)
        else:
            add(U[k][2] - X[k][6], 0.0, 0.0, True)  # one interval length per segment
    w.append(X[-1])
    rows_last = last(X[-1], p)
    add(rows_last, fin_lo, fin_hi, False)
    ratio_parts.append(ca.fabs(rows_last[np.flatnonzero(fin_lim).tolist()]))
    add(X[-1][0:2] - waypoints[:, s], 0.0, 0.0, True)
    add(X[-1][2:4], 0.0, 0.0, True)
    if timed:
        add(X[-1][7] - duration, 0.0, 0.0, True)
    wv = ca.vertcat(*w)
    nlp = {"x": wv, "p": p, "f": objective, "g": ca.vertcat(*g)}
    ratio = ca.Function("limit_ratio", [wv, p], [ca.mmax(ca.vertcat(*ratio_parts))])
    to_blocks, from_blocks = _block_maps(structure, timed, nx)
    return Stagewise(
        nlp,
        np.concatenate(lbg),
        np.concatenate(ubg),
        equality,
        nx,
        NU,
        ratio,
        to_blocks,
        from_blocks,
    )


def _stage_functions(
    structure: Any, timed: bool, nx: int, npar: int
) -> tuple[ca.Function, ca.Function, list[Any], list[Any]]:
    """One stage, as CasADi functions: ``stage(x_k, u_k, p) -> (x_{k+1}, the limit rows at the
    start and middle of interval k, its cost)`` and ``last(x_K, p) -> the limit rows at the last
    knot``; with the rows of each, (expression, lower, upper, is_limit), for their bounds."""
    s = structure.segments
    xs, us, ps = ca.SX.sym("x", nx), ca.SX.sym("u", NU), ca.SX.sym("p", npar)
    phi, dphi, acc, jerk, h = xs[0:2], xs[2:4], xs[4:6], us[0:2], us[2]
    limits = ca.reshape(ps[2 * (s + 1) : 2 * (s + 1) + 8], 2, 4)
    mech = ps[2 * (s + 1) + 9 : 2 * (s + 1) + 9 + MECHANISM_PARAMETERS]
    model = parametric_actuator_state_function(structure.model, structure.mode, structure.gravity)
    ratio = parametric_closure_ratio_function()

    def f(*state: ca.SX) -> list[ca.SX]:
        return list(model(*state, mech))

    def closure(phi: ca.SX) -> ca.SX:
        return ratio(phi, mech)

    def at(frac: float) -> tuple[ca.SX, ca.SX, ca.SX]:
        tau = frac * h
        return (
            phi + dphi * tau + acc * tau**2 / 2 + jerk * tau**3 / 6,
            dphi + acc * tau + jerk * tau**2 / 2,
            acc + jerk * tau,
        )

    def limit_rows(points: list[tuple[ca.SX, ca.SX, ca.SX, ca.SX]], jerk_too: bool) -> list[Any]:
        """(expression, lower, upper, is_limit) of the limits at ``points``."""
        rows: list[Any] = []
        for p_, v_, a_, j_ in points:
            _, td, tdd, _, tau = f(p_, v_, a_, j_)
            quantities = [(tau, 0), (td, 1)]
            if structure.acceleration:
                quantities.append((tdd, 2))
            for value, col_ in quantities:
                rows.append((value / limits[:, col_], -1.0, 1.0, True))
            rows.append((closure(p_), -np.inf, 1.0 - col.CLOSURE_MARGIN, False))
        if jerk_too and structure.jerk:
            for frac in (0.0, 0.5, 1.0):
                p_, v_, a_ = at(frac)
                rows.append((f(p_, v_, a_, jerk)[3] / limits[:, 3], -1.0, 1.0, True))
        return rows

    mid = [(*at(frac), jerk) for frac in (0.0, 0.5)]
    inner = limit_rows(mid, True)
    final = limit_rows([(phi, dphi, acc, ca.SX.zeros(2))], False)
    nxt = ca.vertcat(*at(1.0), h, *([xs[7] + h] if timed else []))
    if structure.objective == "effort":
        sq = [ca.sumsqr(f(*at(frac), jerk)[4]) for frac in (0.0, 0.5, 1.0)]
        cost = h / 6 * (sq[0] + 4 * sq[1] + sq[2])
    else:
        cost = h
    stage = ca.Function("stage", [xs, us, ps], [nxt, ca.vertcat(*(r[0] for r in inner)), cost])
    last = ca.Function("last", [xs, ps], [ca.vertcat(*(r[0] for r in final))])
    return stage, last, inner, final


def _block_maps(
    structure: Any, timed: bool, nx: int
) -> tuple[Callable[[FloatArray], FloatArray], Callable[[FloatArray], FloatArray]]:
    """``to_blocks``: a point of the stage-wise NLP in the planner's block layout; ``from_blocks``:
    a point of the planner's NLP in the stage-wise order (the interval lengths and the elapsed
    time derived from its segment durations)."""
    k_total, s, n = structure.intervals, structure.segments, structure.per_segment
    layout = col._Layout(k_total, s)
    stride = nx + NU

    def from_blocks(xb: FloatArray) -> FloatArray:
        v = layout.unpack(xb)
        hk = np.repeat(v["T"] / n, n)
        out = np.zeros(k_total * stride + nx)
        states = np.zeros((k_total + 1, nx))
        states[:, 0:2], states[:, 2:4], states[:, 4:6] = v["phi"], v["dphi"], v["u"]
        states[:, 6] = np.concatenate([[hk[0]], hk])
        if timed:
            states[:, 7] = np.concatenate([[0.0], np.cumsum(hk)])
        controls = np.column_stack([np.diff(v["u"], axis=0) / hk[:, None], hk])
        for k in range(k_total):
            out[k * stride : k * stride + nx] = states[k]
            out[k * stride + nx : (k + 1) * stride] = controls[k]
        out[k_total * stride :] = states[-1]
        return out

    def to_blocks(ws: FloatArray) -> FloatArray:
        states = np.stack([ws[k * stride : k * stride + nx] for k in range(k_total + 1)])
        hk = np.array([ws[k * stride + nx + 2] for k in range(k_total)])
        return layout.pack(
            {
                "phi": states[:, 0:2],
                "dphi": states[:, 2:4],
                "u": states[:, 4:6],
                "T": hk.reshape(s, n).mean(axis=1) * n,
                "p": np.zeros(1),
            }
        )

    return to_blocks, from_blocks


def _bounds(rows: list[Any]) -> tuple[FloatArray, FloatArray]:
    lo = np.concatenate([np.full(r[0].shape[0], r[1]) for r in rows])
    hi = np.concatenate([np.full(r[0].shape[0], r[2]) for r in rows])
    return lo, hi


def _limit_mask(rows: list[Any]) -> FloatArray:
    return np.concatenate([np.full(r[0].shape[0], bool(r[3])) for r in rows])
