"""C2 cubic splines through points, in numpy: the paths' geometry (planner.path).

``spline(knots, points, ...)`` is the interpolating cubic spline of ``points`` (K, D) at
``knots`` (K,), as scipy's ``CubicSpline(knots, points, axis=0, bc_type=...)`` builds it and to
its rounding, with the end conditions the paths use: natural (zero second derivative),
periodic (the last point repeats the first; first and second derivatives match there), or a
first derivative given at the start and a natural end. The second derivatives at the knots
solve one tridiagonal system (the Thomas algorithm; a cyclic one by Sherman-Morrison), a loop
over the knots made once per path, never on a path's grid. Written here so that a plan does
not import scipy.interpolate (about a third of a second) for the one spline it builds.

``Cubic`` holds the result in scipy's ``PPoly`` layout: breaks ``x`` (K,) and coefficients ``c``
(4, K - 1, D), highest power first, in the local coordinate ``s - x[i]``; ``Cubic(s, nu)``
evaluates its nu-th derivative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import InvalidInput

__all__ = ["Cubic", "spline"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Cubic:
    """A piecewise cubic: breaks ``x`` (K,) [increasing], coefficients ``c`` (4, K - 1, D)."""

    x: FloatArray
    c: FloatArray

    def __call__(self, s: ArrayLike, nu: int = 0) -> FloatArray:
        """The nu-th derivative (0 to 3) at s, shape s.shape + (D,); beyond the breaks, the
        end intervals' cubics extended."""
        s = np.asarray(s, dtype=float)
        flat = s.ravel()
        i = np.clip(np.searchsorted(self.x, flat, side="right") - 1, 0, len(self.x) - 2)
        h = (flat - self.x[i])[:, None]
        c3, c2, c1, c0 = self.c[0, i], self.c[1, i], self.c[2, i], self.c[3, i]
        values = (
            ((c3 * h + c2) * h + c1) * h + c0,
            (3.0 * c3 * h + 2.0 * c2) * h + c1,
            6.0 * c3 * h + 2.0 * c2,
            6.0 * c3 + 0.0 * h,
        )
        if nu not in range(4):
            raise InvalidInput(f"a cubic has derivatives of order 0 to 3, not {nu}", field="nu")
        out: FloatArray = values[nu].reshape(*s.shape, self.c.shape[2])
        return out


def _thomas(lower: FloatArray, diag: FloatArray, upper: FloatArray, rhs: FloatArray) -> FloatArray:
    """x of the tridiagonal system (N,) x (N, D) = rhs: ``lower[i]`` multiplies x[i - 1],
    ``upper[i]`` x[i + 1] (lower[0], upper[-1] unused)."""
    n = len(diag)
    c = np.zeros(n)
    d = np.zeros_like(rhs)
    c[0], d[0] = upper[0] / diag[0], rhs[0] / diag[0]
    for i in range(1, n):
        pivot = diag[i] - lower[i] * c[i - 1]
        c[i] = upper[i] / pivot if i < n - 1 else 0.0
        d[i] = (rhs[i] - lower[i] * d[i - 1]) / pivot
    for i in range(n - 2, -1, -1):
        d[i] -= c[i] * d[i + 1]
    return d


def _cyclic(lower: FloatArray, diag: FloatArray, upper: FloatArray, rhs: FloatArray) -> FloatArray:
    """x of the cyclic tridiagonal system: as ``_thomas``, with ``lower[0]`` multiplying
    x[N - 1] and ``upper[-1]`` x[0] (Sherman-Morrison on the tridiagonal part)."""
    n = len(diag)
    gamma = -diag[0]
    corner_up, corner_low = lower[0], upper[-1]  # A[0, N - 1], A[N - 1, 0]
    shifted = diag.copy()
    shifted[0] -= gamma
    shifted[-1] -= corner_low * corner_up / gamma
    u = np.zeros((n, 1))
    u[0, 0], u[-1, 0] = gamma, corner_low
    x = _thomas(lower, shifted, upper, rhs)
    z = _thomas(lower, shifted, upper, u)[:, 0]
    v = np.zeros(n)
    v[0], v[-1] = 1.0, corner_up / gamma
    result: FloatArray = x - np.outer(z, (v @ x) / (1.0 + v @ z))
    return result


def _coefficients(knots: FloatArray, points: FloatArray, second: FloatArray) -> FloatArray:
    """PPoly coefficients (4, K - 1, D) from the second derivatives (K, D) at the knots."""
    h = np.diff(knots)[:, None]
    slope = np.diff(points, axis=0) / h
    m0, m1 = second[:-1], second[1:]
    return np.stack(
        [(m1 - m0) / (6.0 * h), 0.5 * m0, slope - h * (2.0 * m0 + m1) / 6.0, points[:-1]]
    )


def spline(
    knots: ArrayLike,
    points: ArrayLike,
    periodic: bool = False,
    start_slope: ArrayLike | None = None,
) -> Cubic:
    """The C2 cubic through ``points`` (K, D) at increasing ``knots`` (K,), K >= 2.

    Natural ends by default; ``periodic``: the last point is the first (K >= 3) and the
    derivatives agree there; ``start_slope`` (D,): the first derivative at knots[0], the far
    end natural.
    """
    x = np.asarray(knots, dtype=float)
    y = np.asarray(points, dtype=float)
    n = len(x) - 1  # intervals
    h = np.diff(x)
    slope = np.diff(y, axis=0) / h[:, None]
    second = np.zeros_like(y)
    if periodic:
        # rows i = 0 .. n - 1 for the second derivative at knot i (knot n is knot 0)
        before = np.roll(h, 1)  # h[i - 1]
        rhs = 6.0 * (slope - np.roll(slope, 1, axis=0))
        second[:-1] = _cyclic(before, 2.0 * (before + h), h.copy(), rhs)
        second[-1] = second[0]
    elif start_slope is not None:
        first = np.asarray(start_slope, dtype=float)
        # rows 0 .. n - 1: the clamped start, then the interior knots; the end's is 0
        lower = np.concatenate([[0.0], h[:-1]])
        diag = np.concatenate([[2.0 * h[0]], 2.0 * (h[:-1] + h[1:])])
        rhs = 6.0 * np.vstack([slope[:1] - first, slope[1:] - slope[:-1]])
        second[:-1] = _thomas(lower, diag, h.copy(), rhs)
    elif n > 1:
        lower = np.concatenate([[0.0], h[1:-1]])
        second[1:-1] = _thomas(
            lower, 2.0 * (h[:-1] + h[1:]), h[1:].copy(), 6.0 * np.diff(slope, axis=0)
        )
    return Cubic(x, _coefficients(x, y, second))
