"""The numpy cubic spline against scipy's CubicSpline, for every end condition the planner uses."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline

from planner.spline import PiecewiseCubic, cubic_spline

REL_TOL = 1e-12  # [-] of the size of each derivative's terms (_term_size)
ORDERS = (0, 1, 2, 3, 4)  # derivative orders compared (4: zero)


@st.composite
def spline_data(draw: Any, ends: str) -> tuple[np.ndarray, np.ndarray, Any, np.ndarray]:
    """Knots x (K,), points y (K, 2), scipy's bc_type and evaluation points t: the knots, points
    between them and (but for a periodic spline) up to one interval outside."""
    k = draw(st.integers(3 if ends == "periodic" else 2, 24))
    scale = 10.0 ** draw(st.floats(-3.0, 3.0))  # [u] a lead stretches chord knots this much
    dx = scale * np.array(draw(st.lists(st.floats(0.05, 3.0), min_size=k - 1, max_size=k - 1)))
    x = np.concatenate([[draw(st.floats(-5.0, 5.0))], dx]).cumsum()
    y = np.array(
        draw(
            st.lists(st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0)), min_size=k, max_size=k)
        )
    )
    vector = st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)).map(np.array)
    bc: Any
    if ends == "periodic":
        y[-1] = y[0]
        bc = "periodic"
    elif ends == "natural":
        bc = "natural"
    elif ends == "leaving":  # the paths' from a moving start: clamped, natural at the far end
        bc = ((1, draw(vector)), (2, np.zeros(2)))
    else:  # any first or second derivative at either end
        bc = (
            (draw(st.sampled_from([1, 2])), draw(vector)),
            (draw(st.sampled_from([1, 2])), draw(vector)),
        )
    fractions = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20)))
    outside = 0.0 if ends == "periodic" else 1.0
    t = x[0] - outside * dx[0] + fractions * (x[-1] - x[0] + outside * (dx[0] + dx[-1]))
    return x, y, bc, np.concatenate([x, t])


@pytest.mark.parametrize("ends", ["natural", "periodic", "leaving", "clamped_or_bent"])
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_the_spline_is_scipys(ends: str, data: Any) -> None:
    x, y, bc, t = data.draw(spline_data(ends))
    theirs = CubicSpline(x, y, axis=0, bc_type=bc)
    ours = cubic_spline(x, y, bc)
    np.testing.assert_array_equal(ours.x, x)
    scale = np.abs(theirs.c).max(axis=(1, 2))[:, None, None]
    np.testing.assert_allclose(ours.c, theirs.c, rtol=0, atol=REL_TOL * scale.max())
    for nu in ORDERS:
        # the third derivative jumps at the knots, where both take the interval to the right,
        # but a periodic scipy spline first wraps t round (t - x[0] mod the period, which may
        # move a point at a knot across it) and takes x[-1] to x[0]: there it is compared
        # away from the knots
        at = t
        if ends == "periodic" and nu == 3:
            at = t[np.abs(t[:, None] - x).min(axis=1) > 1e-9 * (x[-1] - x[0])]
        if not at.size:
            continue
        tol = REL_TOL * _term_size(theirs.c, x, at, nu)
        np.testing.assert_allclose(ours(at, nu), theirs(at, nu), rtol=0, atol=tol, err_msg=f"{nu=}")


def _term_size(c: np.ndarray, x: np.ndarray, t: np.ndarray, nu: int) -> float:
    """The largest sum over the terms of the nu-th derivative at t of |h|^p times the largest
    |coefficient| of that power (the cubics ``c`` on ``x``), at least 1: the scale its
    rounding is relative to. A linear solve is exact to rounding of its largest unknown, not of
    each: a clamped slope of 0 comes out of scipy's as 1.6e-16 next to slopes of 1e-4, which at
    an interval's length of 2000 outside the knots moves a value of 0.28 by 1e-12."""
    i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, len(x) - 2)
    h = np.abs(t - x[i])
    largest = np.abs(c).max(axis=(1, 2))  # (4,): of h^3, h^2, h, 1
    size = np.zeros_like(h)
    for m, p in enumerate((3, 2, 1, 0)):
        if p >= nu:
            factor = float(np.prod(np.arange(p - nu + 1, p + 1)))  # d^nu h^p = factor h^(p-nu)
            size = size + factor * largest[m] * h ** (p - nu)
    return max(1.0, float(size.max()))


def test_a_scalar_argument_gives_one_point_and_an_array_its_shape() -> None:
    spline = cubic_spline([0.0, 1.0, 3.0], np.array([[0.0, 1.0], [1.0, 0.0], [0.0, 2.0]]))
    assert spline(0.5, 2).shape == (2,)
    assert spline(np.zeros((4, 3)), 1).shape == (4, 3, 2)
    np.testing.assert_array_equal(spline(np.array([0.0, 1.0, 3.0])), [[0, 1], [1, 0], [0, 2]])


def test_a_piecewise_cubic_of_its_own_coefficients() -> None:
    # 1 + 2 h - h^3 on [0, 2]: its values and derivatives by hand
    cubic = PiecewiseCubic(np.array([-1.0, 0.0, 2.0, 1.0]).reshape(4, 1, 1), np.array([0.0, 2.0]))
    h = np.array([0.0, 0.5, 2.0])
    for nu, expected in enumerate([1 + 2 * h - h**3, 2 - 3 * h**2, -6 * h, -6 + 0 * h, 0 * h]):
        np.testing.assert_allclose(cubic(h, nu)[:, 0], expected, rtol=1e-15)


@pytest.mark.parametrize(
    ("x", "y", "ends", "words"),
    [
        ([0.0], [[0.0, 0.0]], "natural", "K >= 2"),
        ([0.0, 0.0, 1.0], [[0, 0], [1, 1], [2, 0]], "natural", "strictly increasing"),
        ([0.0, 1.0, 2.0], [[0, 0], [1, 1], [2, 0]], "periodic", "the last equal to the first"),
        ([0.0, 1.0], [[0, 0], [1, 1]], ((3, 0.0), (2, 0.0)), "order 3 must be 1 or 2"),
    ],
)
def test_bad_input_is_refused(x: list[float], y: list[list[float]], ends: Any, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        cubic_spline(x, np.array(y, dtype=float), ends)
