"""planner.cubic: the paths' C2 cubic splines are scipy's CubicSpline to rounding, for each end
condition the paths use, and evaluate like its PPoly."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from planner.cubic import spline

SIZES = (2, 3, 4, 9, 60, 1001)  # knots: a segment, the fewest a periodic spline takes, many


def data(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    knots = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 1.0, count - 1))])
    points = rng.normal(size=(count, 2))
    inside = np.concatenate([rng.uniform(0.0, knots[-1], 300), knots[:-1]])
    return knots, points, inside


@pytest.mark.parametrize("count", SIZES)
def test_natural_and_clamped_splines_are_scipys(count: int) -> None:
    rng = np.random.default_rng(count)
    knots, points, s = data(rng, count)
    slope = rng.normal(size=2)
    cases = (
        (spline(knots, points), CubicSpline(knots, points, axis=0, bc_type="natural")),
        (
            spline(knots, points, start_slope=slope),
            CubicSpline(knots, points, axis=0, bc_type=((1, slope), (2, np.zeros(2)))),
        ),
    )
    for ours, theirs in cases:
        np.testing.assert_allclose(ours.x, theirs.x)
        np.testing.assert_allclose(ours.c, theirs.c, rtol=1e-9, atol=1e-9 * np.abs(theirs.c).max())
        for nu in range(4):
            np.testing.assert_allclose(ours(s, nu), theirs(s, nu), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("count", SIZES[1:])
def test_periodic_splines_are_scipys(count: int) -> None:
    rng = np.random.default_rng(100 + count)
    knots, points, s = data(rng, count)
    points[-1] = points[0]
    ours = spline(knots, points, periodic=True)
    theirs = CubicSpline(knots, points, axis=0, bc_type="periodic")
    for nu in range(3):  # scipy wraps s = knots[-1] round to knots[0]: the jerk jumps there
        np.testing.assert_allclose(ours(s, nu), theirs(s, nu), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ours(knots[-1:], 1), ours(knots[:1], 1), atol=1e-9)
    np.testing.assert_allclose(ours(knots[-1:], 2), ours(knots[:1], 2), atol=1e-9)


def test_it_interpolates_and_is_c2() -> None:
    rng = np.random.default_rng(7)
    knots, points, _ = data(rng, 12)
    curve = spline(knots, points)
    np.testing.assert_allclose(curve(knots), points, atol=1e-12)
    inner = knots[1:-1]
    for nu in range(3):
        np.testing.assert_allclose(curve(inner - 1e-9, nu), curve(inner + 1e-9, nu), atol=1e-6)
    assert curve(np.array([[0.1, 0.2]])).shape == (1, 2, 2)
