"""The tightening of a discretised method's limits (planner.tightening): the secant step."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from planner.tightening import TIGHTEN_MARGIN, secant_tighten


def _check(torque: float) -> Any:
    """A dense check that found ``torque`` (both actuators) over the torque limit, nothing
    else checked."""
    names = ("velocity", "acceleration", "jerk", "envelope")
    return SimpleNamespace(
        max_torque_ratio=(torque, torque), **{f"max_{n}_ratio": None for n in names}
    )


def _factors(torque: float) -> np.ndarray:
    factors = np.ones((5, 2))
    factors[0] = torque
    return factors


def test_the_secant_goes_to_where_the_ratio_reaches_one() -> None:
    # ratio 1.02 at 1.0, 1.01 at 0.98: the line reaches 1 at 0.96
    factors = _factors(0.98)
    assert secant_tighten(factors, _check(1.01), (_factors(1.0), _check(1.02)))
    np.testing.assert_allclose(factors[0], 0.96 * (1.0 - TIGHTEN_MARGIN), rtol=1e-12)
    np.testing.assert_array_equal(factors[1:], 1.0)


@pytest.mark.parametrize(
    ("before", "now"),
    [
        pytest.param(1.0071036700000000, 1.0071036699999971, id="fell by its rounding"),
        pytest.param(1.01, 1.02, id="rose"),
        pytest.param(1.02, 1.02, id="the same"),
    ],
)
def test_no_secant_where_the_ratio_does_not_converge(before: float, now: float) -> None:
    """A ratio that did not fall, or fell by no more than its rounding (the secant then
    crosses 1 at a factor below 0: measured -1.7e10 on a collocation re-plan): nothing
    changes."""
    factors = _factors(0.94409667)
    assert not secant_tighten(factors, _check(now), (_factors(0.95089831), _check(before)))
    np.testing.assert_array_equal(factors, _factors(0.94409667))
