"""A collocation re-plan from the previous plan's optimum (planner.warm_start).

The re-plans are the closed loop's kind (benchmarks.replan): minimum time under the jerk limit
to one target, the target moved a little between plans. A warm start must reach the optimum a
cold solve reaches (the same problem, another starting point), in fewer iterations, and a warm
start that does not fit must leave the plan exactly what it is without one.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from planner import InvalidInput
from planner.model.kinematics import inverse_kinematics
from planner.planners.collocation import options as collocation_options
from planner.planners.collocation import solve as collocation_solve
from planner.planners.collocation.nlp import _exact_solver, clear_nlp_cache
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


@pytest.fixture
def exact_solvers(monkeypatch: pytest.MonkeyPatch) -> list[bool]:
    """The exact-Hessian solvers a plan takes (``nlp._exact_solver``): ``warm`` of each call."""
    calls: list[bool] = []
    real = collocation_solve._exact_solver

    def spy(structure: Any, warm: bool) -> Any:
        calls.append(warm)
        return real(structure, warm)

    monkeypatch.setattr(collocation_solve, "_exact_solver", spy)
    return calls


def _say_compiled(monkeypatch: pytest.MonkeyPatch) -> None:
    """The NLPs said to have been built with their point functions compiled (the suite runs
    them in CasADi's virtual machine: the same numbers, slower)."""
    real = collocation_solve._build
    monkeypatch.setattr(collocation_solve, "_build", lambda *a: replace(real(*a), compiled=True))


@pytest.mark.parametrize(
    ("cap", "failure", "lbfgs_cap"),
    [(None, None, None), (2, None, None), (None, "Restoration_Failed", None), (2, None, 3)],
    ids=["converges", "past its cap", "fails otherwise", "then L-BFGS past its cap"],
)
def test_a_re_plan_takes_its_first_solve_from_the_optimum_with_the_exact_hessian(
    cap: int | None,
    failure: str | None,
    lbfgs_cap: int | None,
    exact_solvers: list[bool],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Where the point functions are compiled, the first solve from a previous optimum takes
    the exact Hessian (fewer iterations over the loop's re-plans, not on each: 8,259 against
    11,711 on 381, 25 against 24 on this one), and one past EXACT_FROM_OPTIMUM_MAX_ITER, or
    that fails otherwise, is made again with L-BFGS from the optimum, as without it: the cold
    optimum either way, every limit held."""
    first, again = cold(TARGET), cold(MOVED)
    assert first.warm_start is not None and exact_solvers == []
    lbfgs = plan(request(MOVED, first.warm_start))
    assert exact_solvers == []  # the suite's points are not compiled: L-BFGS, as from a guide
    assert lbfgs.stats["exact_hessian_from_optimum"] is False
    if cap is not None:
        monkeypatch.setattr(collocation_options, "EXACT_FROM_OPTIMUM_MAX_ITER", cap)
    if lbfgs_cap is not None:  # L-BFGS's solve after it then stops too, and is rescued
        monkeypatch.setattr(collocation_solve, "LBFGS_FROM_OPTIMUM_MAX_ITER", lbfgs_cap)
    if failure is not None:  # the plan's first Ipopt call, the exact Hessian's, ends so
        real_run, calls = collocation_solve._run, []

        def failing(*args: Any) -> Any:
            result, status, iterations = real_run(*args)
            calls.append(status)
            return result, failure if len(calls) == 1 else status, iterations

        monkeypatch.setattr(collocation_solve, "_run", failing)
    _exact_solver.cache_clear()  # built again under the cap
    _say_compiled(monkeypatch)
    try:
        exact = plan(request(MOVED, first.warm_start))
    finally:
        _exact_solver.cache_clear()
    # once, for the first solve, and the rescue where L-BFGS's solve after it was stopped
    assert exact_solvers == ([False] if lbfgs_cap is None else [False, True])
    kept = cap is None and failure is None
    assert exact.stats["exact_hessian_from_optimum"] is kept
    assert exact.stats["initial_point"] == "warm_start"
    assert exact.verification is not None and exact.verification.ok
    assert exact.duration == pytest.approx(again.duration, rel=1e-4)
    assert exact.duration == pytest.approx(lbfgs.duration, rel=1e-4)
    np.testing.assert_allclose(exact.at([exact.duration]).phi[0], MOVED, atol=1e-9)
    if not kept and lbfgs_cap is None:  # L-BFGS's solve from the optimum, as without it
        assert exact.duration == lbfgs.duration
    if cap is not None and lbfgs_cap is None:  # its cap's iterations, then L-BFGS's
        assert exact.stats["total_iterations"] == cap + lbfgs.stats["total_iterations"]
    assert exact.stats["exact_hessian_rescue"] is (lbfgs_cap is not None)


@pytest.fixture
def lbfgs_cap(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """LBFGS_MAX_ITER at 5 for the NLPs built while it lasts; they are forgotten after."""
    monkeypatch.setattr(collocation_options, "LBFGS_MAX_ITER", 5)
    clear_nlp_cache()
    yield 5
    clear_nlp_cache()


def test_an_l_bfgs_solve_that_stalls_goes_on_with_the_exact_hessian(
    lbfgs_cap: int, exact_solvers: list[bool]
) -> None:
    """A minimum-time solve from the guide stopped at LBFGS_MAX_ITER is taken on from its
    last primal-dual point by the exact Hessian (the rescue): the same optimum."""
    rescued = plan(request(MOVED))
    assert exact_solvers[:1] == [True] and False not in exact_solvers  # the first solve's
    assert rescued.verification is not None and rescued.verification.ok
    assert rescued.duration == pytest.approx(cold(MOVED).duration, rel=1e-4)
