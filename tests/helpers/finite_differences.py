"""Central differences with an error bound derived from the steps, for derivative tests.

A single central difference with a fixed tolerance fails by chance: its truncation error scales
with the third derivative at the point, which grows without bound towards the workspace edge.
``derivative`` instead takes central differences at three steps h, h/2, h/4, extrapolates each
neighbouring pair (Richardson: the h^2 term cancels) and bounds the error of the finer
extrapolation by what the two extrapolations say about it:

- truncation: the coarser extrapolation's h^4 error is 16 times the finer one's, so their
  difference is about 15 times the finer one's error, and TRUNCATION_SAFETY times that difference
  bounds it with room to spare;
- rounding: each function value carries a relative error of a few ulps (ROUNDING_ULPS), divided
  by the finest step.

Both are stated per entry, so a caller asserts ``abs(exact - estimate) <= bound``: the bound
follows the local derivatives, never a constant that one edge pose can exceed.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["derivative"]

STEP = 1e-3  # [rad] the coarsest of the three steps
ROUNDING_ULPS = 64.0  # relative rounding error of one function value, in units of eps
TRUNCATION_SAFETY = 1.0  # times the difference of the two extrapolations (~15x the error)


def _central(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, e: np.ndarray, h: float
) -> np.ndarray:
    return (np.asarray(f(x + h * e), dtype=float) - np.asarray(f(x - h * e), dtype=float)) / (2 * h)


def derivative(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, step: float = STEP
) -> tuple[np.ndarray, np.ndarray]:
    """d f / d x at ``x`` (n,) of ``f`` with values of shape S: estimate and bound, (*S, n)."""
    x = np.asarray(x, dtype=float)
    scale = np.abs(np.asarray(f(x), dtype=float)).max() + 1.0
    rounding = ROUNDING_ULPS * np.finfo(float).eps * scale / (step / 4)
    columns, bounds = [], []
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = 1.0
        d1, d2, d3 = (_central(f, x, e, step / k) for k in (1, 2, 4))
        coarse, fine = (4 * d2 - d1) / 3, (4 * d3 - d2) / 3
        columns.append(fine)
        bounds.append(TRUNCATION_SAFETY * np.abs(fine - coarse) + rounding)
    return np.stack(columns, axis=-1), np.stack(bounds, axis=-1)
