"""Values of a pointwise function of the path position, each point computed once.

The path methods evaluate the same path's coefficients on many grids that share most of their
points: a start's refinement rounds (``planner.planners.start_grid``) differ only near the
start, a halved grid holds every point of the coarser one, and a solve evaluates the grid its
refinement chose. ``PointMemo`` keeps every row computed for a path piece and computes only the
points it has not seen, in one vectorised call. A function of one point's values alone gives
the same rows whichever other points share the call, so the result is the one the direct call
gives.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from planner.unique import in_sorted, unique

__all__ = ["PointMemo"]

FloatArray = NDArray[np.float64]


class PointMemo:
    """Rows (N, K) of a pointwise function of s (N,) [rad], computed once per distinct s."""

    def __init__(self) -> None:
        self._s = np.empty(0)  # (M,) sorted, distinct
        self._rows: FloatArray | None = None  # (M, K)

    def __call__(self, s: FloatArray, compute: Callable[[FloatArray], FloatArray]) -> FloatArray:
        """``compute(s)`` (N, K), its rows for the points not seen before computed by one call
        of ``compute`` on those points alone (sorted, distinct)."""
        s = np.asarray(s, dtype=float)
        found = in_sorted(s, self._s)
        if not found.all():
            self._add(unique(s[~found]), compute)
        assert self._rows is not None
        return self._rows[np.searchsorted(self._s, s)]  # every one of s stored now, exactly

    def _add(self, points: FloatArray, compute: Callable[[FloatArray], FloatArray]) -> None:
        rows = np.asarray(compute(points), dtype=float).reshape(len(points), -1)
        s = np.concatenate([self._s, points])
        stored = rows if self._rows is None else np.concatenate([self._rows, rows])
        order = np.argsort(s, kind="stable")
        self._s, self._rows = s[order], stored[order]
