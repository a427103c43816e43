"""planner.unique: np.unique's values without numpy.ma."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from planner.unique import in_sorted, unique


@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False) | st.sampled_from([0.0, -0.0, 1.5])))
def test_unique_gives_np_unique_s_values(values: list[float]) -> None:
    got, want = unique(np.array(values, dtype=float)), np.unique(np.array(values, dtype=float))
    assert got.dtype == want.dtype and got.tolist() == want.tolist()


@given(st.lists(st.integers(-5, 5), min_size=1))
def test_unique_keeps_an_integer_dtype(values: list[int]) -> None:
    got = unique(np.array(values).reshape(-1, 1))
    assert got.dtype == np.array(values).dtype and got.tolist() == sorted(set(values))


@given(
    st.lists(st.sampled_from([0.0, 0.5, 1.0, 2.0, 3.5])),
    st.lists(st.sampled_from([0.0, 0.25, 1.0, 3.5, 4.0]), unique=True),
)
def test_in_sorted_is_np_isin(values: list[float], members: list[float]) -> None:
    ordered = np.array(sorted(members), dtype=float)
    got = in_sorted(np.array(values), ordered)
    assert got.tolist() == np.isin(np.array(values), ordered).tolist()
