"""Plain data for serialisation."""

from __future__ import annotations

import json
import math

import numpy as np

from planner.plain import plain


def test_numpy_and_non_finite_values_become_plain_json() -> None:
    value = {
        1: np.float64(2.5),
        "a": np.array([[1, 2], [3, 4]]),
        "t": (np.int64(3), math.nan, math.inf, True, None),
        "o": object,
    }
    out = plain(value)
    assert out == {
        "1": 2.5,
        "a": [[1, 2], [3, 4]],
        "t": [3, None, None, True, None],
        "o": str(object),
    }
    json.dumps(out, allow_nan=False)  # raises on a NaN left behind
    assert type(out["t"][0]) is int
