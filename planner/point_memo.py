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

from planner.unique import unique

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
        at = self._where(s)
        if at is None:
            self._add(unique(s[~self._found(s)]), compute)
            at = self._where(s)
            assert at is not None
        assert self._rows is not None
        return self._rows[at]

    def _found(self, s: FloatArray) -> NDArray[np.bool_]:
        if len(self._s) == 0:
            return np.zeros(s.shape, dtype=bool)
        return self._s[np.minimum(np.searchsorted(self._s, s), len(self._s) - 1)] == s

    def _where(self, s: FloatArray) -> NDArray[np.intp] | None:
        """The stored row of each of ``s``, None unless every one has one."""
        if len(self._s) == 0:
            return None
        at = np.minimum(np.searchsorted(self._s, s), len(self._s) - 1)
        return at if bool(np.all(self._s[at] == s)) else None

    def _add(self, points: FloatArray, compute: Callable[[FloatArray], FloatArray]) -> None:
        rows = np.asarray(compute(points), dtype=float).reshape(len(points), -1)
        s = np.concatenate([self._s, points])
        stored = rows if self._rows is None else np.concatenate([self._rows, rows])
        order = np.argsort(s, kind="stable")
        self._s, self._rows = s[order], stored[order]
