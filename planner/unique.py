"""``unique`` and ``in_sorted``: numpy's ``np.unique`` of a flat array and ``np.isin``, without
their import of ``numpy.ma``.

``np.unique`` imports numpy's masked arrays (``numpy.ma``, about 14 ms) at its first call,
which a one-shot plan from the command line pays (docs/cli.md); a sort and a comparison of
neighbours give the same values (sorted, each once) for the arrays of times the planner builds.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["in_sorted", "unique"]


def unique(values: ArrayLike) -> NDArray[Any]:
    """The distinct values of ``values`` (any shape, no NaN), sorted, shape (M,), of its dtype:
    as ``np.unique(values)``."""
    ordered = np.sort(np.asarray(values).ravel())
    if ordered.size == 0:
        return ordered
    keep = np.empty(ordered.size, dtype=bool)
    keep[0] = True
    np.not_equal(ordered[1:], ordered[:-1], out=keep[1:])
    out: NDArray[Any] = ordered[keep]
    return out


def in_sorted(values: ArrayLike, members: NDArray[Any]) -> NDArray[np.bool_]:
    """Whether each of ``values`` (any shape) is one of ``members`` (M,), sorted: as
    ``np.isin(values, members)``, which calls ``np.unique``."""
    values = np.asarray(values)
    if len(members) == 0:
        return np.zeros(values.shape, dtype=bool)
    at = np.minimum(np.searchsorted(members, values), len(members) - 1)
    found: NDArray[np.bool_] = members[at] == values
    return found
