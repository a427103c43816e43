"""TOPP-RA's two passes on one path piece: the controllable sets, then the greedy forward pass.

In toppra's interpolation discretisation, interval i has one control u_i (the path
acceleration) and the state x_i (the squared path speed) at its start, x_{i+1} = x_i + 2 delta_i
u_i, and every limited quantity is imposed at both ends of the interval. Each such row reads
``-limit <= alpha u + beta x + gamma <= limit`` (``limit_rows``), and the velocity limits bound x.

The controllable set K_i is the set of x_i from which some u_i keeps every row and lands in
K_{i+1}. TOPP-RA finds its two ends with two small LPs in (u, x) per gridpoint; toppra's
``compute_controllable_sets`` runs them with its seidel solver, from Python, about 15 us of
interpreter work per gridpoint (the circle's 1153 points: 20-25 ms). With a single control the
LP has an exact closed form: eliminate u (Fourier-Motzkin). Every row is a lower and an upper
bound on u linear in x; K_{i+1} adds one of each, ``(K_lo - x) / 2 delta <= u <= (K_hi - x) /
2 delta``. x is feasible iff every lower bound is below every upper bound, each pair a linear
inequality in x. The pairs among the rows do not depend on K_{i+1}: they are computed for the
whole grid at once (``stage_bounds``). What remains per gridpoint is one lower and one upper
bound per row (``controllable_sets``), equal to toppra's sets to rounding (1e-14 absolute,
shown by the tests against toppra's seidel solver on the same coefficients). The toppra package
stays the reference of both passes in the tests and the floor of the benchmarks.

Both scans run from one gridpoint to the next, so they cannot be vectorised; they are compiled
with numba (``cache=True``: compiled once per machine, about 0.8 s, then loaded in
milliseconds; the service's warm-up plan pays it at start). numba is imported at a scan's first
call, not with this module (``planner.jit.compiled``): with numba's own switch
``NUMBA_DISABLE_JIT`` set (as a one-shot ``spm-planner plan`` sets it) the scans run as the
Python they are written in,
which is what numba's dispatcher would run then, without the half second of numba's import.
Measured on the circle's final grid of 1153 points: the forward pass 2.2 ms as Python on lists
against 0.02 ms compiled, the backward scan about 2.6 ms against 0.03 ms, the results bitwise
the same (the same double operations in the same order, no fast-math); that is about a third of
a toppra plan of the circle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from planner.jit import NO_JIT, compiled, jit_enabled
from planner.planners.path_problem import GridData
from planner.trajectory import Limits

__all__ = [
    "NO_JIT",
    "compiled",
    "controllable_sets",
    "forward_pass",
    "limit_rows",
    "stage_bounds",
    "u_bound_rows",
]

FloatArray = NDArray[np.float64]
T = TypeVar("T")
URows = tuple[FloatArray, FloatArray, FloatArray]  # lo_p, q, up_p of ``u_bound_rows``

NO_BOUND = 1e300  # a row that does not bound u
PARALLEL = 1e-9  # |1 - 2 delta q| below this: a row parallel to K_{i+1}'s bounds on u
SET_TOL = 1e-9  # relative: an empty set by this much is a point set by rounding
# Relative disagreement of the bounds on u that counts as rounding in the forward pass: there u
# is the midpoint, an excess of that order, far inside LIMIT_TOLERANCE and caught by verify if not.
CROSSING_TOL = 1e-7
# The forward pass aims this far (relative) inside the upper boundary of the controllable sets,
# which rounding can place slightly outside the exact set: from outside, a fine grid needs
# decelerations beyond the limits to get back (a gap of dx needs du = dx / (2 delta)).
SET_SHRINK = 1e-7


def limit_rows(
    data: GridData, limits: Limits
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Every limit of interval i as ``-limit <= alpha u + beta x_i + gamma <= limit``: arrays
    alpha, beta, gamma, limit of shape (N, R); R = 4 (torque at both ends), 4 more per set of a
    payload box's torque rows (``GridData.box_rows``), the torque-speed envelope's rows
    (``GridData.envelope_rows``) and 4 more with acceleration. At the far end
    x = x_i + 2 delta_i u, so alpha there holds 2 delta b. Computed once per grid and limits
    (kept in ``data.derived``)."""
    return _derived(data, ("limit_rows", limits), lambda: _limit_rows(data, limits))


def _columns(*blocks: FloatArray) -> FloatArray:
    """The blocks (each (M, k)) side by side: ``np.hstack`` without its per-call checks."""
    return np.concatenate(blocks, axis=1)


def _limit_rows(
    data: GridData, limits: Limits
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    offset, bound = data.torque_rows(limits)  # (N + 1, 2) each: the drive's viscous term
    a, b, c = data.a, data.b, data.c + offset
    envelope = data.envelope_rows(limits)
    if envelope is not None:  # (N + 1, R) each: the torque-speed envelope's tangent rows
        act, e_offset, slope, e_bound = envelope
        a, b = _columns(a, data.a[:, act]), _columns(b, data.b[:, act] + slope)
        c, bound = _columns(c, data.c[:, act] + e_offset), _columns(bound, e_bound)
    box = data.box_rows(limits)  # a payload range's: more torque rows
    if box is not None:
        a, b, c, bound = (_columns(v, w) for v, w in zip((a, b, c, bound), box, strict=True))
    if limits.acceleration is not None:
        a, b = _columns(a, data.dtheta), _columns(b, data.ddtheta)
        c = _columns(c, np.zeros_like(data.c))
        accel = np.broadcast_to(np.asarray(limits.acceleration, dtype=float), data.c.shape)
        bound = _columns(bound, accel)
    delta = np.diff(data.grid)[:, None]
    alpha = _columns(a[:-1], a[1:] + 2.0 * delta * b[1:])
    beta = _columns(b[:-1], b[1:])
    gamma = _columns(c[:-1], c[1:])
    limit = _columns(bound[:-1], bound[1:])
    return alpha, beta, gamma, limit


def u_bound_rows(data: GridData, limits: Limits) -> URows:
    """Every limit of interval i as bounds on u linear in x_i: ``lo_p - q x <= u <= up_p - q x``;
    arrays (N, R). A row that does not bound u (alpha ~ 0: it bounds x alone, ``stage_bounds``)
    holds -/+NO_BOUND and q = 0. The passes take them as ``rows``, computed once per grid and
    limits (kept in ``data.derived``)."""
    return _derived(data, ("rows", limits), lambda: _u_bound_rows(data, limits))


def _derived(data: GridData, key: tuple[Any, ...], compute: Callable[[], T]) -> T:
    """``compute()``, kept in ``data.derived`` under ``key`` (computed each time where the
    key does not hash: limits with a torque-speed envelope's arrays)."""
    try:
        known = data.derived.get(key)
    except TypeError:
        return compute()
    if known is None:
        known = data.derived[key] = compute()
    value: T = known
    return value


def _u_bound_rows(data: GridData, limits: Limits) -> URows:
    alpha, beta, gamma, limit = limit_rows(data, limits)
    if jit_enabled():  # the same arithmetic in one compiled loop (``_u_bound_scan``)
        return _u_bound_scan(alpha, beta, gamma, limit, NO_BOUND)
    bounding = np.abs(alpha) > 1e-12 * (np.abs(beta) + np.abs(gamma) + limit)
    safe = np.where(bounding, alpha, 1.0)
    sign = np.sign(safe)
    up_p = np.where(bounding, (sign * limit - gamma) / safe, NO_BOUND)
    lo_p = np.where(bounding, (-sign * limit - gamma) / safe, -NO_BOUND)
    q = np.where(bounding, beta / safe, 0.0)
    return lo_p, q, up_p


@compiled
def _u_bound_scan(
    alpha: FloatArray, beta: FloatArray, gamma: FloatArray, limit: FloatArray, no_bound: float
) -> URows:
    """``_u_bound_rows``' arithmetic, one row at a time (N, R), compiled: the same divisions,
    so the same bounds."""
    n, rows = alpha.shape
    lo_p, q, up_p = np.empty((n, rows)), np.empty((n, rows)), np.empty((n, rows))
    for i in range(n):
        for r in range(rows):
            a, b, g, m = alpha[i, r], beta[i, r], gamma[i, r], limit[i, r]
            if abs(a) > 1e-12 * (abs(b) + abs(g) + m):
                sign = 1.0 if a > 0.0 else -1.0
                up_p[i, r] = (sign * m - g) / a
                lo_p[i, r] = (-sign * m - g) / a
                q[i, r] = b / a
            else:
                up_p[i, r], lo_p[i, r], q[i, r] = no_bound, -no_bound, 0.0
    return lo_p, q, up_p


def stage_bounds(data: GridData, limits: Limits, rows: URows | None = None) -> FloatArray:
    """The x_i that the limits of interval i alone allow, whatever K_{i+1}: (N, 2) [rad^2/s^2].

    The velocity limit at gridpoint i; each row that does not bound u, as a bound on x; and
    every pair of one row's lower and another's upper bound on u, ``(q_m - q_l) x <= up_m -
    lo_l``. An empty interval has lo > hi.
    """
    _, beta, gamma, limit = limit_rows(data, limits)
    lo_p, q, up_p = rows or u_bound_rows(data, limits)
    max_x = data.max_x(limits)[:-1]
    if jit_enabled():  # the same bounds in one compiled loop (``_stage_scan``)
        return _stage_scan(beta, gamma, limit, lo_p, q, up_p, max_x, NO_BOUND)
    free = (lo_p == -NO_BOUND) & (beta != 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # beta ~ 0: no bound
        ends = np.stack([(-limit - gamma) / beta, (limit - gamma) / beta])  # (2, N, R)
    ends.sort(axis=0)
    hi = np.minimum(max_x, np.where(free, ends[1], np.inf).min(axis=1))
    lo = np.maximum(0.0, np.where(free, ends[0], -np.inf).max(axis=1))
    unmet = (lo_p == -NO_BOUND) & (beta == 0.0) & (np.abs(gamma) > limit)
    dq = q[:, None, :] - q[:, :, None]  # [i, l, m] = q_m - q_l
    dp = up_p[:, None, :] - lo_p[:, :, None]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        pair = dp / dq
    hi = np.minimum(hi, np.where(dq > 0, pair, np.inf).min(axis=(1, 2)))
    lo = np.maximum(lo, np.where(dq < 0, pair, -np.inf).max(axis=(1, 2)))
    empty = unmet.any(axis=1) | ((dq == 0) & (dp < 0)).any(axis=(1, 2))
    hi[empty] = -np.inf
    return np.column_stack([lo, hi])


@compiled
def _stage_scan(
    beta: FloatArray,
    gamma: FloatArray,
    limit: FloatArray,
    lo_p: FloatArray,
    q: FloatArray,
    up_p: FloatArray,
    max_x: FloatArray,
    no_bound: float,
) -> FloatArray:
    """``stage_bounds``' arithmetic as one loop over the intervals and their rows (N, R),
    compiled: the same divisions, so the same bounds, without the (N, R, R) arrays of the pairs
    (where numpy's fixed cost per operation is most of a small grid's time)."""
    n, rows = beta.shape
    out = np.empty((n, 2))
    for i in range(n):
        lo, hi, empty = 0.0, max_x[i], False
        for r in range(rows):
            if lo_p[i, r] != -no_bound:
                continue
            if beta[i, r] != 0.0:  # a row bounding x alone
                a = (-limit[i, r] - gamma[i, r]) / beta[i, r]
                b = (limit[i, r] - gamma[i, r]) / beta[i, r]
                lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
            elif abs(gamma[i, r]) > limit[i, r]:
                empty = True
        for low in range(rows):
            for up in range(rows):
                dq = q[i, up] - q[i, low]
                dp = up_p[i, up] - lo_p[i, low]
                if dq > 0.0:
                    hi = min(hi, dp / dq)
                elif dq < 0.0:
                    lo = max(lo, dp / dq)
                elif dp < 0.0:
                    empty = True
        out[i, 0], out[i, 1] = lo, -math.inf if empty else hi
    return out


def controllable_sets(
    data: GridData, limits: Limits, x_end: float, rows: URows | None = None
) -> FloatArray | None:
    """K_i = [lo, hi] for every gridpoint, (N + 1, 2) [rad^2/s^2], K_N = [x_end, x_end]; None
    when some K_i is empty (no timing reaches x_end).

    Per gridpoint, each row r bounds x through K_{i+1}: with c = 1 - 2 delta q_r and
    A = 2 delta p_r, its lower bound on u against K_hi gives ``c x <= K_hi - A_lo`` and its upper
    bound against K_lo gives ``c x >= K_lo - A_up``. A row with c ~ 0 (parallel to K's own
    bounds) bounds x_{i+1} alone, which K_{i+1} already respects; checked, not divided by.
    Computed once per grid, limits and x_end (kept in ``data.derived``) where ``rows`` are
    the limits' own (``u_bound_rows``).
    """
    own = u_bound_rows(data, limits)
    if rows is not None and rows is not own:
        return _controllable_sets(data, limits, x_end, rows)
    return _derived(
        data, ("sets", limits, x_end), lambda: _controllable_sets(data, limits, x_end, own)
    )


def _controllable_sets(
    data: GridData, limits: Limits, x_end: float, rows: URows
) -> FloatArray | None:
    lo_p, q, up_p = rows
    two_delta = 2.0 * np.diff(data.grid)[:, None]
    c = 1.0 - two_delta * q
    parallel = np.abs(c) < PARALLEL
    inv = np.where(parallel, 0.0, 1.0 / np.where(parallel, 1.0, c))
    stage = stage_bounds(data, limits, rows)
    sets = _backward_scan(
        inv, two_delta * lo_p, two_delta * up_p, parallel, stage, float(x_end), SET_TOL
    )
    return sets if len(sets) else None


@compiled
def _backward_scan(
    inv: FloatArray,
    a_lo: FloatArray,
    a_up: FloatArray,
    parallel: NDArray[np.bool_],
    stage: FloatArray,
    x_end: float,
    set_tol: float,
) -> FloatArray:
    """``controllable_sets``' scan from the end, compiled: (N + 1, 2), or (0, 2) when a set is
    empty. Per interval i (rows r): ``inv`` = 1 / (1 - 2 delta q), ``a_lo``, ``a_up`` = 2 delta
    times the bounds' offsets, ``parallel`` the rows with inv ~ inf; ``stage`` (N, 2) the bounds
    of the interval alone."""
    n = len(stage)
    sets = np.empty((n + 1, 2))
    k_lo = k_hi = x_end
    sets[n, 0], sets[n, 1] = k_lo, k_hi
    for i in range(n - 1, -1, -1):
        lo, hi = stage[i, 0], stage[i, 1]
        for r in range(inv.shape[1]):
            if parallel[i, r]:
                scale = set_tol * (1.0 + abs(a_lo[i, r]) + abs(a_up[i, r]))
                if k_hi < a_lo[i, r] - scale or k_lo > a_up[i, r] + scale:
                    return np.empty((0, 2))
                continue
            first, second = (k_hi - a_lo[i, r]) * inv[i, r], (k_lo - a_up[i, r]) * inv[i, r]
            if inv[i, r] < 0.0:
                first, second = second, first
            if first < hi:
                hi = first
            if second > lo:
                lo = second
        if lo > hi:  # empty, unless by rounding (then the point hi)
            if not (math.isfinite(hi) and lo - hi <= set_tol * (1.0 + abs(hi))):
                return np.empty((0, 2))
            lo = hi
        sets[i, 0], sets[i, 1] = lo, hi
        k_lo, k_hi = lo, hi
    return sets


def forward_pass(
    data: GridData, limits: Limits, sets: FloatArray, x0: float, rows: URows | None = None
) -> FloatArray | None:
    """The greedy forward pass of TOPP-RA: from x0, at each gridpoint the largest u that keeps
    every limit and does not leave the next controllable set; x (N + 1,) or None.

    The limits are hard, the controllable sets' boundaries only as exact as rounding: where the
    two disagree by a hair (x_i a rounding above its set), u keeps the limits and x runs along
    the boundary a rounding outside it. x_{i+1} is always x_i + 2 delta_i u: never clamped or
    lowered after the fact, since on a fine grid a change of x by 1e-7 changes the neighbouring
    intervals' u by 1e-7 / (2 delta), a torque excess of 1e-3 at delta = 2e-5 rad (toppra's own
    pass lowers every x_{i+1} by 0.01%, and on long accelerating stretches those losses also
    compound). Where the limits themselves leave no u beyond rounding (CROSSING_TOL), there is
    no timing from x0: None.

    The bounds on u are computed for the whole grid at once (``u_bound_rows``); what remains
    is a scan (x_{i+1} depends on x_i: it cannot be vectorised) over 4 to 8 rows per step,
    compiled (``_forward_scan``, see the module docstring).
    """
    lo_p, q, up_p = rows or u_bound_rows(data, limits)
    k_hi = sets[1:, 1] * (1.0 - SET_SHRINK)
    x = _forward_scan(2.0 * np.diff(data.grid), lo_p, q, up_p, k_hi, float(x0), CROSSING_TOL)
    return x if len(x) else None


@compiled
def _forward_scan(
    two_delta: FloatArray,
    lo_p: FloatArray,
    q: FloatArray,
    up_p: FloatArray,
    k_hi: FloatArray,
    x0: float,
    crossing_tol: float,
) -> FloatArray:
    """``forward_pass``' scan, compiled: x (N + 1,), or (0,) where the limits leave no u.
    ``two_delta`` (N,) = 2 delta_i; ``lo_p``, ``q``, ``up_p`` (N, R) the rows' bounds on u;
    ``k_hi`` (N,) the aim at each next set."""
    n = len(two_delta)
    x = np.empty(n + 1)
    x[0] = xi = x0
    for i in range(n):
        u_lo, u_hi = -math.inf, math.inf
        for r in range(lo_p.shape[1]):
            bound = up_p[i, r] - q[i, r] * xi
            if bound < u_hi:
                u_hi = bound
            bound = lo_p[i, r] - q[i, r] * xi
            if bound > u_lo:
                u_lo = bound
        if u_hi < u_lo:
            if u_lo - u_hi > crossing_tol * (abs(u_lo) + abs(u_hi) + 1.0):
                return np.empty(0)
            u = 0.5 * (u_lo + u_hi)
        else:
            u = min(max((k_hi[i] - xi) / two_delta[i], u_lo), u_hi)
        xi = max(xi + two_delta[i] * u, 0.0)
        x[i + 1] = xi
    return x
