"""Where a smooth quantity peaks between the dense check's samples (``Trajectory.verify``).

Each segment between two check times is smooth; its two ends and its midpoint define a parabola
whose vertex, where near a limit, is evaluated, and a second parabola about it locates the peak
again (``segment_peaks``). The same samples give Simpson's rule of tau^2.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["PEAK_BAND", "REFINE_STEP", "evaluation_times", "segment_peaks"]

FloatArray = NDArray[np.float64]


def evaluation_times(ends: FloatArray) -> FloatArray:
    """Segment ends (M,) [s] interleaved with the segments' midpoints, sorted, shape (2M - 1,):
    the times the dense check evaluates first (``segment_peaks``)."""
    times = np.empty(2 * len(ends) - 1)
    times[0::2], times[1::2] = ends, 0.5 * (ends[:-1] + ends[1:])
    return times


PEAK_BAND = 1e-2  # segments whose parabola peaks above (1 - this) x the limit are evaluated there
REFINE_STEP = 1 / 8  # [-] of a segment: the spacing of the second parabola about a first vertex


def segment_peaks(
    values: Any, t: FloatArray, is_knot: NDArray[np.bool_], bounds: dict[str, FloatArray]
) -> tuple[dict[str, FloatArray], int, FloatArray | None]:
    """Largest |value| / bound (2,) of each quantity over [t[0], t[-1]], the evaluations made,
    and (with "torque" among the quantities) Simpson's rule of tau_i^2 over the segments (2,).

    ``values(times, left_at, names)`` gives |value| (N, 2) per name at ``times`` (N,) from the
    right and (L, 2) at ``times[left_at]`` from the left; ``t`` (M,) are the sorted segment
    ends with every knot among them, ``is_knot`` (M,) marks those (only there do the left
    values differ from the right ones). Each segment [t_j, t_j+1] is smooth: its right value at
    t_j, its left value at t_j+1 and its midpoint, all from one evaluation, define a parabola.
    Where the parabola's vertex lies inside the segment and above (1 - PEAK_BAND) of the bound,
    the quantity is evaluated at the vertex and REFINE_STEP of the segment either side of it,
    and then at the vertex of the parabola through those three: a peak that the half-segment
    parabola places off by a fraction of the segment (a skewed one, which a single parabola
    over a 2 ms segment can place a few 1e-6 too low) is found. The result is the largest of
    every value computed.
    """
    names = tuple(bounds)
    times = evaluation_times(t)
    ends = np.flatnonzero(is_knot[1:])  # segments that end at a knot
    right, at_left = values(times, 2 * (ends + 1), names)
    start = {name: v[0:-1:2] for name, v in right.items()}
    mid = {name: v[1::2] for name, v in right.items()}
    end = {name: v[2::2].copy() for name, v in right.items()}
    for name in names:
        end[name][ends] = at_left[name]
    worst = {}
    found: list[tuple[NDArray[np.intp], NDArray[np.intp], FloatArray]] = []
    for k, name in enumerate(names):
        a, m, b = (v[name] / bounds[name] for v in (start, mid, end))
        worst[name] = np.maximum(np.maximum(a.max(axis=0), b.max(axis=0)), m.max(axis=0))
        # parabola through (0, a), (1/2, m), (1, b): vertex at w = (3a - 4m + b) / (4(a - 2m + b))
        curvature = a - 2.0 * m + b
        with np.errstate(divide="ignore", invalid="ignore"):
            w = (3.0 * a - 4.0 * m + b) / (4.0 * curvature)
            peak = m - (b - a) ** 2 / (8.0 * curvature)
        inside = (curvature < 0) & (w > 0) & (w < 1) & (peak > 1.0 - PEAK_BAND)
        j, i = np.nonzero(inside)
        found.append((np.full(len(j), k), i, j + w[j, i]))  # quantity, actuator, segment + w
    which, actuator, where = (np.concatenate(parts) for parts in zip(*found, strict=True))
    segment = where.astype(np.intp)
    lo, hi = t[segment], t[segment + 1]
    vertex = lo + (where - segment) * (hi - lo)
    # each first vertex with REFINE_STEP of its segment either side (within it): the parabola
    # through those three, REFINE_STEP apart instead of a half segment, locates the peak again
    step = REFINE_STEP * (hi - lo)
    near = np.stack([np.clip(vertex - step, lo, hi), vertex, np.clip(vertex + step, lo, hi)])
    evaluations = 0
    if vertex.size:
        f = _own_ratios(values, near.ravel(), np.tile(which, 3), np.tile(actuator, 3), bounds)
        f = f.reshape(3, -1)
        second, concave = _parabola_vertex(near, f)
        again = concave & (second >= lo) & (second <= hi)
        g = _own_ratios(values, second[again], which[again], actuator[again], bounds)
        evaluations = 3 * vertex.size + int(again.sum())
        for k, name in enumerate(names):
            rows = which == k
            np.maximum.at(worst[name], actuator[rows], f.max(axis=0)[rows])
            rows = which[again] == k
            np.maximum.at(worst[name], actuator[again][rows], g[rows])
    integral = None
    if "torque" in start:
        squares = [v["torque"] ** 2 for v in (start, mid, end)]
        simpson = squares[0] + 4.0 * squares[1] + squares[2]
        integral = np.sum(np.diff(t)[:, None] / 6.0 * simpson, axis=0)
    return worst, len(times) + int(ends.size) + evaluations, integral


def _own_ratios(
    values: Any,
    times: FloatArray,
    which: NDArray[np.intp],
    actuator: NDArray[np.intp],
    bounds: dict[str, FloatArray],
) -> FloatArray:
    """|value| / bound at each of times (V,) of its own quantity (``which``, an index into
    ``bounds``) and actuator, from one evaluation, (V,)."""
    out = np.empty(len(times))
    if not times.size:  # a motion need not take an empty set of times
        return out
    got = values(times, np.zeros(0, dtype=np.intp), tuple(bounds))[0]
    for k, (name, bound) in enumerate(bounds.items()):
        rows = np.flatnonzero(which == k)
        out[rows] = got[name][rows, actuator[rows]] / bound[actuator[rows]]
    return out


def _parabola_vertex(x: FloatArray, f: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
    """The vertex abscissa of the parabola through (x[0], f[0]), (x[1], f[1]), (x[2], f[2]),
    each row (V,), and whether it is a maximum (finite, concave)."""
    d0, d2 = x[1] - x[0], x[1] - x[2]
    g0, g2 = f[1] - f[0], f[1] - f[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = x[1] - 0.5 * (d0**2 * g2 - d2**2 * g0) / (d0 * g2 - d2 * g0)
        curvature = (g0 / d0 - g2 / d2) / (x[2] - x[0])  # -(second divided difference)
    return vertex, np.isfinite(vertex) & (curvature > 0)
