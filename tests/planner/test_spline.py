"""The numpy cubic spline against scipy's CubicSpline, for every end condition the planner uses,
to the rounding of the linear solve both make (its condition number) and of an evaluation."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline

from planner.spline import PiecewiseCubic, cubic_spline

EPS = float(np.finfo(float).eps)
# [-] the slopes' difference in eps * cond(A) * their largest magnitude (A the spline's linear
# system): at most 0.69 in 40,000 draws of these data. Relative to the largest slope alone it
# reached 7,300 eps (scipy's pivoted solve of a clamped row of 1 beside rows of 2,000)
SOLVE_ROUNDING = 8.0
EVALUATION_ROUNDING = 8.0  # [-] a value's rounding in eps of the size of its terms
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
    _assert_scipys(x, y, bc, t, ends)


# a slope clamped to 0 that scipy's solve gives as -4.4e-12 beside slopes of 3.7: the rounding of
# a pivoted solve of a row of 1 among rows of 2 (dx + dx), beyond eps of its largest slope
RECORDED = [
    (
        [0.0, 100.0, 300.0, 400.0, 425.0, 725.0],
        np.zeros((6, 2)),
        ((1, np.zeros(2)), (2, np.array([0.0, 1.0]))),
        "clamped_or_bent",
    ),
]


@pytest.mark.parametrize(("x", "y", "bc", "ends"), RECORDED)
def test_the_spline_is_scipys_on_recorded_data(
    x: list[float], y: np.ndarray, bc: Any, ends: str
) -> None:
    knots = np.array(x)
    _assert_scipys(knots, y, bc, np.concatenate([knots, [knots[0] - 100.0]]), ends)


def _assert_scipys(x: np.ndarray, y: np.ndarray, bc: Any, t: np.ndarray, ends: str) -> None:
    """Our spline through y (K, D) at x (K,) with scipy's end conditions bc against scipy's:
    its coefficients, and its values and derivatives at t."""
    theirs = CubicSpline(x, y, axis=0, bc_type=bc)
    ours = cubic_spline(x, y, bc)
    np.testing.assert_array_equal(ours.x, x)
    coefficient_tol = _coefficient_tolerance(x, y, bc, theirs(x, 1))
    _assert_within(ours.c, theirs.c, coefficient_tol, "coefficients")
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
        tol = _value_tolerance(theirs.c, coefficient_tol, x, at, nu, ends == "periodic")
        _assert_within(ours(at, nu), theirs(at, nu), tol, f"derivative {nu} at {at}")


def _assert_within(ours: np.ndarray, theirs: np.ndarray, tol: np.ndarray, what: str) -> None:
    excess = np.abs(ours - theirs) - tol
    worst = np.unravel_index(np.argmax(excess), excess.shape)
    assert excess[worst] <= 0.0, (
        f"{what}: ours {ours[worst]!r}, scipy's {theirs[worst]!r} at {worst}, "
        f"allowed {np.broadcast_to(tol, excess.shape)[worst]:.3g}"
    )


def _coefficient_tolerance(x: np.ndarray, y: np.ndarray, bc: Any, slopes: np.ndarray) -> np.ndarray:
    """How far (4, K - 1, 1) two solutions of the same spline's coefficients may differ: a
    linear solve is exact to eps cond(A) of its largest unknown, the knots' slopes (K, D), and
    on interval i the cubic's coefficients are (s0 + s1 - 2 m) / dx^2, (3 m - 2 s0 - s1) / dx,
    s0 and y0 (m its chord's slope)."""
    dx = np.diff(x)
    largest = max(np.abs(slopes).max(), np.abs(np.diff(y, axis=0) / dx[:, None]).max())
    if isinstance(bc, tuple):  # the ends' slopes, or their bends' contribution to one
        for (order, value), end_dx in zip(bc, (dx[0], dx[-1]), strict=True):
            largest = max(largest, float(np.abs(value).max()) * (end_dx if order == 2 else 1.0))
    condition = np.linalg.cond(_system(dx, bc))
    # (the smallest normal number: a clamped slope of 5e-324 may come out of scipy's as 0)
    slope_tol = SOLVE_ROUNDING * EPS * condition * largest + np.finfo(float).tiny
    tol = np.stack([4.0 / dx**2, 6.0 / dx, np.ones_like(dx), 0.0 * dx]) * slope_tol
    tol[3] = EPS * np.abs(y).max()
    return tol[:, :, None]


def _system(dx: np.ndarray, bc: Any) -> np.ndarray:
    """The matrix of scipy's system for the knots' slopes, dense (K, K), or (K - 1, K - 1)
    cyclic for a periodic spline."""
    n = len(dx) + 1
    if bc == "periodic":
        a = np.zeros((n - 1, n - 1))
        for i in range(n - 1):  # knot i between the intervals i - 1 (wrapped round) and i
            a[i, i] = 2.0 * (dx[i - 1] + dx[i])
            a[i, (i - 1) % (n - 1)] += dx[i]
            a[i, (i + 1) % (n - 1)] += dx[i - 1]
        return a
    a = np.zeros((n, n))
    for i in range(1, n - 1):
        a[i, i - 1 : i + 2] = dx[i], 2.0 * (dx[i - 1] + dx[i]), dx[i - 1]
    (first, _), (last, _) = ((2, 0.0), (2, 0.0)) if bc == "natural" else bc
    a[0, :2] = (1.0, 0.0) if first == 1 else (2.0 * dx[0], dx[0])
    a[-1, -2:] = (0.0, 1.0) if last == 1 else (dx[-1], 2.0 * dx[-1])
    return a


def _value_tolerance(
    c: np.ndarray, coefficient_tol: np.ndarray, x: np.ndarray, t: np.ndarray, nu: int, wrap: bool
) -> np.ndarray:
    """How far (len(t), 1) the nu-th derivatives at t of two cubics on ``x`` may differ whose
    coefficients differ by ``coefficient_tol``: that difference carried through the terms, the
    evaluation's rounding of the terms (of ``c``) and, if ``wrap`` (a periodic scipy spline
    takes t to x[0] + (t - x[0]) mod the period), the next derivative over that rounding of t."""
    i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, len(x) - 2)
    h = np.abs(t - x[i])
    largest = np.abs(c).max(axis=2)
    size = _terms(largest, i, h, nu)
    carried = _terms(coefficient_tol[:, :, 0], i, h, nu)
    wrapped = np.zeros_like(h)
    if wrap:  # t moved by rounding, and a t at a knot maybe to the end of the interval before
        before = np.maximum(i - 1, 0)
        at_knot = (i > 0) & (h <= 4.0 * EPS * np.abs(x).max())
        size = np.maximum(size, at_knot * _terms(largest, before, t - x[before], nu))
        carried_before = _terms(coefficient_tol[:, :, 0], before, t - x[before], nu)
        carried = np.maximum(carried, at_knot * carried_before)
        wrapped = _terms(largest, i, h, nu + 1) * 2.0 * EPS * np.abs(x).max()
    return (carried + EVALUATION_ROUNDING * EPS * size + wrapped)[:, None]


def _terms(c: np.ndarray, i: np.ndarray, h: np.ndarray, nu: int) -> np.ndarray:
    """The sum over the terms of the nu-th derivative of the cubics ``c`` (4, K - 1), highest
    power first, on intervals ``i`` at ``h`` from their start (both (N,)): (N,)."""
    total = np.zeros_like(h)
    for m, p in enumerate((3, 2, 1, 0)):
        if p >= nu:
            factor = float(np.prod(np.arange(p - nu + 1, p + 1)))  # d^nu h^p = factor h^(p-nu)
            total = total + factor * c[m, i] * h ** (p - nu)
    return total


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
