"""PointMemo: each point computed once, the rows those of the direct call."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.model.drive import Drive
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1
from planner.model.payload import PayloadRange
from planner.paper_motions import EQ30_WAYPOINTS
from planner.path import ActuatorPath, make_path
from planner.point_memo import PointMemo

PIECE = make_path(EQ30_WAYPOINTS[:12], "spline").pieces[0]
DRIVE = Drive(inertia=(0.01, 0.02), viscous=(0.1, 0.1), coulomb=(0.1, 0.05))
PAYLOAD = PayloadRange(mass=(0.5, TABLE1.mass), cog_height=(0.0, TABLE1.cog_height))


def _rows(s: np.ndarray) -> np.ndarray:
    """A pointwise function of s (N, 3)."""
    return np.stack([np.sin(s), s**2, np.exp(-s)], axis=1)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.integers(0, 60), min_size=1, max_size=40), min_size=1, max_size=5))
def test_memo_returns_the_direct_rows_and_computes_each_point_once(
    calls: list[list[int]],
) -> None:
    memo, computed = PointMemo(), []

    def compute(points: np.ndarray) -> np.ndarray:
        computed.extend(points.tolist())
        return _rows(points)

    for ticks in calls:
        s = np.asarray(ticks, dtype=float) / 7.0  # repeated and unsorted points
        np.testing.assert_array_equal(memo(s, compute), _rows(s))
    assert sorted(computed) == sorted({t / 7.0 for ticks in calls for t in ticks})


def test_actuator_path_coefficients_on_overlapping_grids_are_the_direct_ones() -> None:
    """Grids that share points (a halved grid, a refined head) get what a fresh path computes
    on each, the drive's and the payload box's terms included."""
    length = PIECE.length
    coarse = np.linspace(0.0, length, 21)
    fine = np.linspace(0.0, length, 41)  # every coarse point, and the midpoints
    head = np.concatenate([np.linspace(0.0, coarse[2], 9)[:-1], coarse[2:]])
    memoised = ActuatorPath(PIECE, TABLE1, DEFAULT_WORKING_MODE, "rigid_body", True, DRIVE, PAYLOAD)
    for grid in (coarse, fine, head, coarse[::-1]):
        fresh = ActuatorPath(
            PIECE, TABLE1, DEFAULT_WORKING_MODE, "rigid_body", True, DRIVE, PAYLOAD
        )
        got, want = memoised.coefficients(grid), fresh.coefficients(grid)
        for name in ("a", "b", "c"):
            np.testing.assert_allclose(getattr(got[0], name), getattr(want[0], name), rtol=1e-13)
        for g, w in zip(got[1:], want[1:], strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-13, atol=1e-15)
        box, fresh_box = memoised.box_coefficients(grid), fresh.box_coefficients(grid)
        assert box is not None and fresh_box is not None
        for name in ("a", "b", "c"):
            np.testing.assert_allclose(
                getattr(box, name), getattr(fresh_box, name), rtol=1e-13, atol=1e-15
            )
