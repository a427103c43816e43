"""A collocation re-plan from the previous plan's optimum (planner.warm_start).

The re-plans are the closed loop's kind (benchmarks.replan): minimum time under the jerk limit
to one target, the target moved a little between plans. A warm start must reach the optimum a
cold solve reaches (the same problem, another starting point), in fewer iterations, and a warm
start that does not fit must leave the plan exactly what it is without one.
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from planner import InvalidInput
from planner.model.kinematics import inverse_kinematics
from planner.planners.collocation import solve as collocation_solve
from planner.planners.collocation.structure import _Layout, _structure
from planner.planners.collocation.warm import WARM_RADIUS, warm_start_of
from planner.planning import plan
from planner.problem import PlanInput, PlanProblem
from planner.start import StartState
from planner.tightening import TIGHTEN_MARGIN
from planner.trajectory import LIMIT_ROWS, Limits, Trajectory
from planner.warm_start import WarmStart

LIMITS = Limits(
    torque=(5.0, 5.0), velocity=(2.0, 2.0), acceleration=(20.0, 20.0), jerk=(400.0, 400.0)
)
TARGET = np.array([0.10, -0.05])  # [rad]
MOVED = np.array([0.12, -0.03])  # [rad] the target a re-plan later: 0.02 rad away
_plans: dict[tuple[Any, ...], Trajectory] = {}


HOME = StartState(tuple(inverse_kinematics(np.zeros((1, 2)))[0]))  # at rest, platform level


def request(
    target: np.ndarray,
    warm_start: WarmStart | None = None,
    start: StartState = HOME,
    **kw: Any,
) -> PlanInput:
    """A re-plan from the measured ``start`` to ``target``, as benchmarks.replan's collocation
    asks (the robot at rest at home while its plans come too late to be followed)."""
    return PlanInput(
        np.atleast_2d(target),
        LIMITS,
        method="collocation",
        start=start,
        time_limit=600.0,  # no load can exhaust it: the answer must not depend on the machine
        sample_period=0.01,
        warm_start=warm_start,
        **kw,
    )


def cold(target: np.ndarray) -> Trajectory:
    key = tuple(target)
    if key not in _plans:
        _plans[key] = plan(request(target))
    return _plans[key]


def test_a_re_plan_from_the_previous_optimum_reaches_the_cold_optimum_in_fewer_iterations() -> None:
    first, again = cold(TARGET), cold(MOVED)
    assert first.warm_start is not None and first.stats["initial_point"] == "guide"
    warm = plan(request(MOVED, first.warm_start))
    assert warm.stats["initial_point"] == "warm_start"
    assert warm.verification is not None and warm.verification.ok
    # the same optimum: the durations agree to what the carried limit factors move (1e-5)
    assert warm.duration == pytest.approx(again.duration, rel=1e-4)
    np.testing.assert_allclose(warm.at([warm.duration]).phi[0], MOVED, atol=1e-9)
    # measured 24 against 41 iterations, and no tightened re-solve against 2
    assert warm.stats["total_iterations"] < 0.8 * again.stats["total_iterations"]
    assert warm.stats["tightenings"] < again.stats["tightenings"]


@pytest.mark.parametrize(
    "other",
    [
        pytest.param(
            request(TARGET + np.array([WARM_RADIUS + 0.01, 0.0])), id="target beyond the radius"
        ),
        pytest.param(request(np.array([TARGET, MOVED])), id="two targets: another structure"),
        pytest.param(
            replace(request(MOVED), limits=replace(LIMITS, jerk=None)), id="no jerk limit"
        ),
    ],
)
def test_a_warm_start_that_does_not_fit_leaves_the_plan_as_it_is(other: PlanInput) -> None:
    warm = cold(TARGET).warm_start
    with_it, without = plan(replace(other, warm_start=warm)), plan(other)
    assert with_it.stats["initial_point"] == without.stats["initial_point"] == "guide"
    assert with_it.samples is not None and without.samples is not None
    np.testing.assert_array_equal(with_it.samples.theta, without.samples.theta)
    assert with_it.duration == without.duration


def test_a_path_method_ignores_a_warm_start() -> None:
    path = replace(request(MOVED), method="toppra", limits=replace(LIMITS, jerk=None))
    with_it = plan(replace(path, warm_start=cold(TARGET).warm_start))
    assert with_it.warm_start is None and "initial_point" not in with_it.stats
    assert with_it.duration == plan(path).duration


def test_a_re_plan_from_a_moving_start_begins_in_its_start_state() -> None:
    first = cold(TARGET)
    state = first.at([0.05])
    start = StartState(state.theta[0], state.theta_dot[0], state.theta_ddot[0])
    replan = request(MOVED, start=start)
    warm = plan(replace(replan, warm_start=first.warm_start))
    assert warm.stats["initial_point"] == "warm_start"
    assert warm.verification is not None and warm.verification.ok
    begin = warm.at([0.0])
    np.testing.assert_allclose(begin.theta[0], start.position, atol=1e-9)
    np.testing.assert_allclose(begin.theta_dot[0], start.velocity, atol=1e-6)
    np.testing.assert_allclose(begin.theta_ddot[0], start.acceleration, atol=1e-6)
    assert warm.duration == pytest.approx(plan(replan).duration, rel=1e-4)


def test_a_session_of_re_plans_to_one_target_keeps_its_factors() -> None:
    """The carried factors do not ratchet down: plan after plan to the same target they
    settle (measured: within 2e-5 of the first, changing by 1e-9 a plan after 8), and so
    does the duration; each later plan needs no tightening."""
    warm = cold(TARGET).warm_start
    scales, durations = [], []
    for _ in range(8):
        trajectory = plan(request(MOVED, warm))
        warm = trajectory.warm_start
        assert warm is not None and trajectory.stats["tightenings"] == 0
        scales.append(warm.limit_scale)
        durations.append(trajectory.duration)
    assert max(np.abs(scale - scales[0]).max() for scale in scales) < 5e-5
    np.testing.assert_allclose(scales[-1], scales[-2], atol=1e-8)
    assert durations[-1] == pytest.approx(durations[-2], rel=1e-8)
    assert max(durations) == pytest.approx(cold(MOVED).duration, rel=1e-4)


def _verified(scale: list[list[float]], **ratios: Any) -> Any:
    """What ``warm_start_of`` reads of a verified plan: its factors and its check's ratios."""
    names = ("torque", "velocity", "acceleration", "jerk", "envelope")
    check = SimpleNamespace(**{f"max_{n}_ratio": ratios.get(n) for n in names})
    return SimpleNamespace(stats={"limit_scale": scale}, verification=check)


def test_the_carried_factors_are_eased_where_the_check_found_room() -> None:
    problem = PlanProblem.of(request(TARGET))
    structure = _structure(problem, "time", None)
    x = np.zeros(_Layout.of(structure).size)
    peak = 1.0 - TIGHTEN_MARGIN  # where a tightening puts a peak
    scale = [[0.99, 0.98], [1.0, 1.0], [0.97, 1.0], [0.995, 0.995], [1.0, 1.0]]
    verified = _verified(
        scale,
        torque=(peak, 0.5 * peak),  # at its tightened peak; far below
        velocity=(0.3, 0.4),
        jerk=(0.999, peak),
    )
    carried = warm_start_of(problem, structure, x, verified).limit_scale
    expected = np.array(
        [
            [0.99, 1.0],  # kept where the peak sits; eased to 1 where it had room
            [1.0, 1.0],
            [1.0, 1.0],  # not checked (None): no factor
            [min(1.0, 0.995 * peak / 0.999), 0.995],
            [1.0, 1.0],
        ]
    )
    assert len(LIMIT_ROWS) == 5
    np.testing.assert_allclose(carried, expected, rtol=1e-12)


@pytest.mark.parametrize(
    ("x", "poses", "scale", "needle"),
    [
        (np.zeros((2, 2)), np.zeros((2, 2)), np.ones((5, 2)), "x must be (n,)"),
        (np.zeros(4), np.zeros((2, 3)), np.ones((5, 2)), "poses (K, 2)"),
        (np.zeros(4), np.zeros((2, 2)), np.ones((4, 2)), "limit_scale (5, 2)"),
        (np.array([0.0, np.nan]), np.zeros((2, 2)), np.ones((5, 2)), "not finite"),
        (np.zeros(4), np.zeros((2, 2)), np.full((5, 2), 1.5), "outside (0, 1]"),
        (np.zeros(4), np.zeros((2, 2)), np.zeros((5, 2)), "outside (0, 1]"),
    ],
)
def test_a_malformed_warm_start_is_refused(
    x: np.ndarray, poses: np.ndarray, scale: np.ndarray, needle: str
) -> None:
    with pytest.raises(InvalidInput, match=needle.replace("(", r"\(").replace(")", r"\)")) as info:
        WarmStart("collocation", (), x, poses, scale)
    assert info.value.field == "warm_start"


def test_a_warm_start_must_be_one() -> None:
    with pytest.raises(InvalidInput, match=r"must be a planner\.warm_start\.WarmStart") as info:
        request(TARGET, warm_start=np.zeros(3))  # type: ignore[arg-type]
    assert info.value.field == "warm_start"


def test_near_asks_the_method_the_shape_and_the_radius() -> None:
    poses = np.array([[0.0, 0.0], [0.1, 0.0]])
    warm = WarmStart("collocation", ("shape",), np.zeros(3), poses, np.ones((5, 2)))
    assert warm.near("collocation", ("shape",), poses + 0.05, 0.05 + 1e-12)
    assert not warm.near("collocation", ("shape",), poses + 0.05, 0.04)
    assert not warm.near("toppra", ("shape",), poses, 1.0)
    assert not warm.near("collocation", ("other",), poses, 1.0)
    assert not warm.near("collocation", ("shape",), np.vstack([poses, poses]), 1.0)


@pytest.mark.parametrize("cap", [1, 5])
def test_a_re_plan_whose_l_bfgs_solve_stalls_goes_on_with_the_exact_hessian(
    cap: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first solve from a previous optimum is stopped after WARM_START_LBFGS_MAX_ITER
    iterations and taken on from its iterate by the exact Hessian (as one past LBFGS_MAX_ITER
    is): the same optimum, every limit held."""
    first, again = cold(TARGET), cold(MOVED)
    assert first.warm_start is not None
    monkeypatch.setattr(collocation_solve, "WARM_START_LBFGS_MAX_ITER", cap)
    capped = plan(request(MOVED, first.warm_start))
    assert capped.stats["initial_point"] == "warm_start"
    assert capped.verification is not None and capped.verification.ok
    assert capped.duration == pytest.approx(again.duration, rel=1e-4)
    # one solve (no tightening), its L-BFGS stopped at the cap: measured 72 and 26 iterations
    # in all against 24 uncapped
    assert capped.stats["tightenings"] == 0 and capped.stats["exact_hessian_rescue"] is True
    assert capped.stats["iterations"] > cap


def test_the_cap_does_not_stop_a_solve_that_converges_before_it() -> None:
    first = cold(TARGET)
    assert first.warm_start is not None
    warm = plan(request(MOVED, first.warm_start))
    assert warm.stats["total_iterations"] < collocation_solve.WARM_START_LBFGS_MAX_ITER
    assert warm.stats["exact_hessian_rescue"] is False
