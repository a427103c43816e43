"""The times a trajectory is sampled at for a caller: 0, period, 2 period, ... and the end.

One rule, used by ``Trajectory.resample`` and by the service (api.convert, api.plan.worker): the
sample count over ``duration`` (``sample_count``) and the times themselves (``sample_times``),
each time k x period the double nearest the exact decimal product, so that it prints
shortest-exact.
"""

from __future__ import annotations

import math
from decimal import Decimal
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput

__all__ = [
    "EXACT_INTEGER",
    "SAMPLE_TOL",
    "grid_time",
    "periods_covering",
    "require_period",
    "require_sample_count",
    "sample_count",
    "sample_times",
]

FloatArray = NDArray[np.float64]

SAMPLE_TOL = 1e-9  # relative slack: a last sample this close to the end is the end
EXACT_INTEGER = 2**53  # [-] integers up to this are exact doubles


def sample_count(duration: float, period: float) -> int:
    """Samples over ``duration`` [s] every ``period`` [s]: 0, period, ... and the end."""
    count = math.floor(duration / period + SAMPLE_TOL) + 1
    if duration - (count - 1) * period > SAMPLE_TOL * max(1.0, duration):
        count += 1
    return count


def sample_times(duration: float, period: float) -> FloatArray:
    """The sample times (N,) [s] over ``duration`` [s]: k x ``period`` for k = 0, 1, ... and,
    last, ``duration`` itself (N = ``sample_count``).

    k x period is the double nearest the exact decimal product of k and the period as written
    (its shortest repr): 3 x 0.1 is 0.3, not the 0.30000000000000004 of float multiplication,
    so every time prints shortest-exact. A period whose decimal numerator or denominator is
    too long for exact double arithmetic is multiplied out in rationals instead.
    """
    count = sample_count(duration, period)
    numerator, denominator = Decimal(repr(float(period))).as_integer_ratio()
    k = np.arange(count - 1, dtype=float)
    if count * numerator < EXACT_INTEGER and denominator < EXACT_INTEGER:
        grid = k * numerator / denominator  # exact product, one correctly rounded division
    else:
        exact = Fraction(numerator, denominator)
        grid = np.array([float(i * exact) for i in range(count - 1)], dtype=float)
    return np.append(grid, float(duration))


def grid_time(k: int, period: float) -> float:
    """k x ``period`` [s] as ``sample_times`` writes it: the double nearest the exact decimal
    product of k and the period as written (its shortest repr)."""
    return float(k * Fraction(Decimal(repr(float(period)))))


def periods_covering(duration: float, period: float) -> int:
    """The fewest whole periods that last at least ``duration`` [s] (a duration within
    SAMPLE_TOL of a whole number of periods is that number), at least 1."""
    return max(1, math.ceil(duration / period - SAMPLE_TOL))


def require_period(period: float) -> None:
    """Refuse, naming ``sample_period``, a period [s] that is not finite and > 0."""
    if not (np.isfinite(period) and period > 0):
        raise InvalidInput(f"sample period must be > 0 s, got {period}", field="sample_period")


def require_sample_count(duration: float, period: float, what: str, limit: int) -> None:
    """Refuse, naming ``sample_period``, a sampling of ``what`` (lasting ``duration`` [s]) every
    ``period`` [s] of more than ``limit`` samples."""
    count = sample_count(duration, period)
    if count > limit:
        raise InvalidInput(
            f"{what} lasts {duration:.6g} s: at a sample_period of {period:g} s that is {count} "
            f"samples, above the limit of {limit}; choose a sample_period of "
            f"at least {duration / (limit - 1):.3g} s",
            field="sample_period",
        )
