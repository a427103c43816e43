"""C2 cubic splines through points, in numpy: the paths' and the references' curves.

``cubic_spline(x, y, ends)`` is the interpolating cubic spline of ``scipy.interpolate.
CubicSpline(x, y, axis=0, bc_type=ends)`` for the end conditions the planner uses: it solves
the same tridiagonal system for the slopes at the knots (scipy's rows and right-hand sides; a
periodic spline by scipy's condensed system), by elimination without pivoting, which the
system's diagonal dominance makes stable, and it gives the same coefficients to rounding.
``PiecewiseCubic`` is the result in ``scipy.interpolate.PPoly``'s layout (``x``, ``c``), so
that a path is one object whichever way it was built. Importing it costs nothing but numpy
(scipy.interpolate brings scipy.special, .optimize and .linalg: most of a one-shot plan's time).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["End", "Ends", "PiecewiseCubic", "cubic_spline"]

FloatArray = NDArray[np.float64]
End = tuple[int, ArrayLike]  # (derivative order 1 or 2, its value (D,)) at one end
Ends = Literal["natural", "periodic"] | tuple[End, End]
NATURAL: tuple[End, End] = ((2, 0.0), (2, 0.0))  # second derivative 0 at both ends


@dataclass(frozen=True)
class PiecewiseCubic:
    """A piecewise cubic on breakpoints ``x`` (K,) [any unit u], increasing, in ``D`` dimensions.

    ``c`` (4, K - 1, D): on ``x[i] <= t < x[i + 1]`` the value is ``sum_m c[m, i] (t -
    x[i])^(3 - m)`` (PPoly's layout: highest power first). Outside ``[x[0], x[-1]]`` the first
    and last cubics continue.
    """

    c: FloatArray
    x: FloatArray

    def __call__(self, t: ArrayLike, nu: int = 0) -> FloatArray:
        """The ``nu``-th derivative (0 <= nu) at ``t`` (any shape S): shape S + (D,)."""
        t = np.asarray(t, dtype=float)
        flat = t.reshape(-1)
        i = np.clip(np.searchsorted(self.x, flat, side="right") - 1, 0, len(self.x) - 2)
        h = (flat - self.x[i])[:, None]
        if nu < 0:
            raise ValueError(f"derivative order nu = {nu} must be >= 0")
        # scipy's PPoly evaluation, term by term from the lowest power up with the power of h
        # built by repeated products, so that values agree with scipy's to the last bit (a
        # search over a path's values, ruckig's reference, can turn on one)
        value = np.zeros((len(flat), self.c.shape[2]))
        power = np.ones_like(h)
        for k in range(nu, 4):  # the term of h^(k - nu), from c[3 - k] h^k
            factor = float(math.prod(range(k, k - nu, -1)))
            value = value + self.c[3 - k, i] * power * factor
            if k < 3:
                power = power * h
        return value.reshape(t.shape + self.c.shape[2:])


def cubic_spline(x: ArrayLike, y: ArrayLike, ends: Ends = "natural") -> PiecewiseCubic:
    """The C2 cubic spline through ``y`` (K, D) at increasing ``x`` (K,), K >= 2.

    ``ends``: ``"natural"`` (second derivative 0 at both ends), ``"periodic"`` (``y[-1]`` must
    equal ``y[0]``; first and second derivatives periodic too; K >= 3) or two ``(order,
    value)`` pairs, the first or second derivative (D,) at ``x[0]`` and at ``x[-1]``.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1 or len(x) < 2 or y.shape[:1] != x.shape or y.ndim != 2:
        raise ValueError(f"x (K,) with K >= 2 and y (K, D) needed, got {x.shape}, {y.shape}")
    dx = np.diff(x)
    if not np.all(dx > 0):
        raise ValueError("x must be strictly increasing")
    slope = np.diff(y, axis=0) / dx[:, None]
    if ends == "periodic":
        s = _periodic_slopes(dx, y, slope)
    else:
        s = _slopes(dx, y, slope, NATURAL if ends == "natural" else ends)
    return _hermite(x, dx, y, slope, s)


def _hermite(
    x: FloatArray, dx: FloatArray, y: FloatArray, slope: FloatArray, s: FloatArray
) -> PiecewiseCubic:
    """The piecewise cubic with values ``y`` (K, D) and first derivatives ``s`` (K, D) at ``x``
    (scipy's CubicHermiteSpline coefficients)."""
    dxr = dx[:, None]
    t = (s[:-1] + s[1:] - 2.0 * slope) / dxr
    c = np.empty((4, len(dx), y.shape[1]))
    c[0] = t / dxr
    c[1] = (slope - s[:-1]) / dxr - t
    c[2] = s[:-1]
    c[3] = y[:-1]
    return PiecewiseCubic(c, x)


def _slopes(dx: FloatArray, y: FloatArray, slope: FloatArray, ends: Sequence[End]) -> FloatArray:
    """The first derivatives (K, D) at the knots of the spline with ``ends``' conditions."""
    n = len(y)
    lower, diag, upper = np.zeros(n), np.zeros(n), np.zeros(n)  # A[i, i-1], A[i, i], A[i, i+1]
    rhs = np.empty_like(y)
    diag[1:-1] = 2.0 * (dx[:-1] + dx[1:])
    upper[1:-1] = dx[:-1]
    lower[1:-1] = dx[1:]
    rhs[1:-1] = 3.0 * (dx[1:, None] * slope[:-1] + dx[:-1, None] * slope[1:])
    (order0, value0), (order1, value1) = ends
    if order0 == 1:
        diag[0], upper[0], rhs[0] = 1.0, 0.0, value0
    elif order0 == 2:
        diag[0], upper[0] = 2.0 * dx[0], dx[0]
        rhs[0] = -0.5 * np.asarray(value0) * dx[0] ** 2 + 3.0 * (y[1] - y[0])
    else:
        raise ValueError(f"end condition order {order0} must be 1 or 2")
    if order1 == 1:
        diag[-1], lower[-1], rhs[-1] = 1.0, 0.0, value1
    elif order1 == 2:
        diag[-1], lower[-1] = 2.0 * dx[-1], dx[-1]
        rhs[-1] = 0.5 * np.asarray(value1) * dx[-1] ** 2 + 3.0 * (y[-1] - y[-2])
    else:
        raise ValueError(f"end condition order {order1} must be 1 or 2")
    return _tridiagonal(lower, diag, upper, rhs)


def _periodic_slopes(dx: FloatArray, y: FloatArray, slope: FloatArray) -> FloatArray:
    """The first derivatives (K, D) at the knots of the periodic spline (scipy's condensed
    cyclic system: n - 2 unknowns solved for two right-hand sides, then the last)."""
    n = len(y)
    if n < 3 or not np.array_equal(y[0], y[-1]):
        raise ValueError("a periodic spline needs K >= 3 points, the last equal to the first")
    if n == 3:
        t = (slope / dx[:, None]).sum(0) / (1.0 / dx).sum(0)
        return np.broadcast_to(t, y.shape).copy()
    m = n - 1  # unknowns of the cyclic system (s[-1] = s[0])
    lower, diag, upper = np.zeros(m), np.zeros(m), np.zeros(m)
    rhs = np.empty((m, y.shape[1]))
    # rows 1 .. m - 1 as in the open system; row 0 wraps round to the last interval
    diag[1:] = 2.0 * (dx[:-1] + dx[1:])
    upper[1:] = dx[:-1]
    lower[1:] = dx[1:]
    rhs[1:] = 3.0 * (dx[1:, None] * slope[:-1] + dx[:-1, None] * slope[1:])
    diag[0], upper[0] = 2.0 * (dx[-1] + dx[0]), dx[-1]
    rhs[0] = 3.0 * (dx[0] * slope[-1] + dx[-1] * slope[0])
    # the condensed (m - 1)-system, for the right-hand side and for the last column
    corner = np.zeros((m - 1, 1))
    corner[0], corner[-1] = -dx[0], -dx[-3]
    both = _tridiagonal(lower[:-1], diag[:-1], upper[:-1], np.hstack([rhs[:-1], corner]))
    s1, s2 = both[:, :-1], both[:, -1:]
    last = (rhs[-1] - dx[-2] * s1[0] - dx[-1] * s1[-1]) / (
        2.0 * (dx[-1] + dx[-2]) + dx[-2] * s2[0] + dx[-1] * s2[-1]
    )
    s = np.empty_like(y)
    s[:-2] = s1 + last * s2
    s[-2] = last
    s[-1] = s[0]
    return s


def _tridiagonal(
    lower: FloatArray, diag: FloatArray, upper: FloatArray, rhs: FloatArray
) -> FloatArray:
    """x (n, R) with ``lower[i] x[i-1] + diag[i] x[i] + upper[i] x[i+1] = rhs[i]`` (Thomas's
    elimination, no pivoting: for diagonally dominant rows). ``lower[0]``, ``upper[-1]`` unused."""
    n = len(diag)
    a, b, c = lower.tolist(), diag.tolist(), upper.tolist()
    w = [0.0] * n  # the elimination's multipliers, the same for every right-hand side
    for i in range(1, n):
        w[i] = a[i] / b[i - 1]
        b[i] -= w[i] * c[i - 1]
    columns = rhs.T.tolist()  # (R, n): Python floats, faster than rows of numpy here
    for d in columns:
        for i in range(1, n):
            d[i] -= w[i] * d[i - 1]
        d[-1] /= b[-1]
        for i in range(n - 2, -1, -1):
            d[i] = (d[i] - c[i] * d[i + 1]) / b[i]
    return np.array(columns).T
