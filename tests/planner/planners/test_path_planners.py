"""The path planners, time-optimal toppra and convex socp, cross-checked on the same problems."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from planner import Infeasible, InvalidInput, SolverTimeout
from planner.deadline import Deadline
from planner.errors import StartTooFast
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.path import PathStart, make_path, start_paths
from planner.planners import start_grid, toppra
from planner.planners import start_paths as path_method_starts
from planner.planners.path_problem import GRID_STEP, uniform_grid
from planner.planners.socp import solve_socp
from planner.planners.toppra import solve_on_grids
from planner.planning import plan
from planner.problem import PlanInput, PlanProblem
from planner.start import StartState
from planner.trajectory import LIMIT_TOLERANCE, Limits, Trajectory
from tests.helpers.workspace import random_workspace_poses

LIMITS = Limits(torque=(2.5, 2.5), velocity=(2.0, 2.0))
CERTIFICATE_TOL = 1e-3  # toppra and socp agree within 0.1% on the same grid
PAPER = {"eq29": EQ29_WAYPOINTS, "eq30": EQ30_WAYPOINTS}

_cache: dict[tuple[Any, ...], Trajectory] = {}


def planned(name: str, method: str, model: str, **kw: Any) -> Trajectory:
    """Plans are shared between tests: each costs up to a second or two."""
    key = (name, method, model, tuple(sorted(kw.items())))
    if key not in _cache:
        _cache[key] = plan(
            PlanInput(PAPER[name], kw.pop("limits", LIMITS), method=method, model=model, **kw)
        )
    return _cache[key]


def assert_within_limits(trajectory: Trajectory, limits: Limits = LIMITS) -> None:
    check = trajectory.verify(limits)
    assert check.ok, check
    assert max(*check.max_torque_ratio, *check.max_velocity_ratio) <= 1 + LIMIT_TOLERANCE
    # time-optimal means some limit is active
    if trajectory.objective == "time":
        assert max(*check.max_torque_ratio, *check.max_velocity_ratio) > 0.99


@pytest.mark.parametrize("name", ["eq29", "eq30"])
@pytest.mark.parametrize("model", ["rigid_body", "paper"])
def test_paper_paths_both_methods_verify_and_agree(name: str, model: str) -> None:
    fast, convex = planned(name, "toppra", model), planned(name, "socp", model)
    assert_within_limits(fast)
    assert_within_limits(convex)
    certificate = convex.stats["certificate"]
    assert abs(certificate["relative_gap"]) < CERTIFICATE_TOL
    assert abs(fast.duration - convex.duration) < CERTIFICATE_TOL * fast.duration
    sample = fast.resample(0.001)
    np.testing.assert_allclose(sample.phi[0], PAPER[name][0], atol=1e-12)
    np.testing.assert_allclose(sample.phi[-1], PAPER[name][-1], atol=1e-9)
    np.testing.assert_allclose(sample.theta_dot[[0, -1]], 0.0, atol=1e-9)  # rest to rest
    assert len(fast.waypoint_times) == len(PAPER[name])
    assert fast.waypoint_times[0] == 0.0
    assert fast.waypoint_times[-1] == pytest.approx(fast.duration, abs=1e-9)
    assert np.all(np.diff(fast.waypoint_times) > 0)


def test_toppra_duration_is_within_a_tenth_of_a_percent_of_the_grid_limit() -> None:
    fast = planned("eq29", "toppra", "rigid_body")
    problem = PlanProblem.of(PlanInput(EQ29_WAYPOINTS, LIMITS))
    fine_step = fast.stats["grid_step"] / 16
    grids = [uniform_grid(p, fine_step) for p in problem.geometry.pieces]
    fine = sum(t.duration for t in solve_on_grids(problem, grids, LIMITS))
    assert fast.duration >= fine * (1 - 1e-4)  # the fine grid is nearer the optimum
    assert fast.duration <= fine * (1 + CERTIFICATE_TOL)
    assert fast.stats["gridpoints"] == len(
        uniform_grid(problem.geometry.pieces[0], fast.stats["grid_step"])
    )


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_waypoints_both_methods(seed: int) -> None:
    rng = np.random.default_rng(seed)
    count = int(rng.integers(2, 5))
    for attempt in range(50):
        # within 12 deg gravity alone stays below the 2.5 N m limit
        waypoints = random_workspace_poses(count, seed=1000 * seed + attempt, box_deg=12.0)
        try:
            make_path(waypoints)
            break
        except InvalidInput:
            continue
    fast = plan(PlanInput(waypoints, LIMITS, method="toppra"))
    convex = plan(PlanInput(waypoints, LIMITS, method="socp"))
    assert_within_limits(fast)
    assert_within_limits(convex)
    assert abs(convex.stats["certificate"]["relative_gap"]) < CERTIFICATE_TOL


def test_acceleration_limits_are_respected() -> None:
    limits = Limits((2.5, 2.5), (2.0, 2.0), acceleration=(5.0, 5.0))
    fast = plan(PlanInput(EQ29_WAYPOINTS, limits, method="toppra"))
    check = fast.verify(limits)
    assert check.ok and check.max_acceleration_ratio is not None
    assert max(check.max_acceleration_ratio) > 0.99
    assert fast.duration > planned("eq29", "toppra", "rigid_body").duration


@pytest.mark.parametrize("slowdown", [1.0, 1.5, 4.0])  # > 1: active rows left out at first
@pytest.mark.parametrize("acceleration", [None, (5.0, 5.0)])
def test_socp_leaving_out_slack_rows_finds_the_full_programs_optimum(
    slowdown: float, acceleration: tuple[float, float] | None
) -> None:
    """socp leaves out the limit rows with room to spare at a reference timing and adds back
    those its solution breaks: the answer is the full program's, whatever the reference."""
    limits = Limits((2.5, 2.5), (2.0, 2.0), acceleration=acceleration)
    problem = PlanProblem.of(PlanInput(EQ29_WAYPOINTS, limits))
    grids = [uniform_grid(piece, 0.01) for piece in problem.geometry.pieces]
    fastest = solve_on_grids(problem, grids, limits)
    reference = [type(t)(t.piece, t.grid, t.x / slowdown**2) for t in fastest]
    full, full_stats = solve_socp(problem, grids, limits, "time", None, Deadline(60.0))
    screened, stats = solve_socp(problem, grids, limits, "time", None, Deadline(60.0), reference)
    kept, total = stats["limit_rows"]
    assert full_stats["limit_rows"] == [total, total] and full_stats["screen_rounds"] == 1
    assert (stats["screen_rounds"] > 1) == (slowdown > 1.0)
    assert kept < total or slowdown > 1.0  # a poor reference may end with every row
    for mine, theirs, best in zip(screened, full, fastest, strict=True):
        assert mine.duration == pytest.approx(theirs.duration, rel=1e-6)
        assert mine.duration == pytest.approx(best.duration, rel=1e-5)  # toppra's, same grid
        np.testing.assert_allclose(mine.x, theirs.x, rtol=1e-4, atol=1e-6)


def test_start_and_end_path_speed() -> None:
    fast = plan(PlanInput(EQ29_WAYPOINTS, LIMITS, start_speed=0.2, end_speed=0.1))
    sample = fast.at([0.0, fast.duration])
    np.testing.assert_allclose(np.linalg.norm(sample.phi_dot, axis=1), [0.2, 0.1], rtol=1e-9)
    assert fast.verify(LIMITS).ok


def test_linear_path_stops_at_every_waypoint() -> None:
    waypoints = np.radians([[0, 0], [10, 0], [10, 10]])
    for method in ("toppra", "socp"):
        trajectory = plan(PlanInput(waypoints, LIMITS, method=method, path="linear"))
        sample = trajectory.at(trajectory.waypoint_times)
        np.testing.assert_allclose(sample.phi, waypoints, atol=1e-9)
        np.testing.assert_allclose(sample.phi_dot, 0.0, atol=1e-9)
        assert trajectory.verify(LIMITS).ok
    spline = plan(PlanInput(waypoints, LIMITS))
    assert spline.duration < trajectory.duration  # not stopping is faster


def test_time_effort_trades_time_for_effort() -> None:
    fastest = planned("eq29", "socp", "rigid_body")
    light = planned("eq29", "socp", "rigid_body", objective="time_effort", effort_weight=0.1)
    lighter = planned("eq29", "socp", "rigid_body", objective="time_effort", effort_weight=1.0)
    assert fastest.duration < light.duration < lighter.duration
    assert fastest.effort() > light.effort() > lighter.effort()
    for t in (light, lighter):
        assert t.verify(LIMITS).ok


@pytest.mark.parametrize("name", ["eq29", "eq30"])
def test_peak_torque_for_a_cycle_time(name: str) -> None:
    fastest = planned(name, "toppra", "rigid_body")
    slow = planned(name, "socp", "rigid_body", objective="peak_torque", duration=2.0)
    slower = planned(name, "socp", "rigid_body", objective="peak_torque", duration=3.0)
    assert slow.duration == pytest.approx(2.0, rel=1e-9)
    assert slower.duration == pytest.approx(3.0, rel=1e-9)
    peak = [max(t.verify(LIMITS).max_torque_ratio) for t in (fastest, slow, slower)]
    assert peak[0] > peak[1] >= peak[2] * (1 - 1e-6)
    assert slow.verify(LIMITS).ok
    # the optimum: no uniform re-timing of the time-optimal motion to 2 s has a lower peak
    assert peak[1] <= max(np.abs(_uniformly_slowed(fastest, 2.0)).max(axis=0)) / 2.5 + 1e-4


def _uniformly_slowed(trajectory: Trajectory, duration: float) -> np.ndarray:
    from planner.model.dynamics import actuator_torque

    k = trajectory.duration / duration
    t = np.linspace(0, trajectory.duration, 2001)
    sample = trajectory.at(t)
    return actuator_torque(sample.phi, k * sample.phi_dot, k**2 * sample.phi_ddot)


def test_too_short_a_cycle_time_is_infeasible_and_says_the_shortest() -> None:
    with pytest.raises(Infeasible, match=r"the shortest is 0\.50") as caught:
        plan(
            PlanInput(EQ29_WAYPOINTS, LIMITS, method="socp", objective="peak_torque", duration=0.3)
        )
    assert caught.value.field == "duration"


def test_static_gravity_above_the_limit_names_the_waypoint() -> None:
    with pytest.raises(Infeasible) as caught:
        plan(PlanInput(EQ29_WAYPOINTS, Limits((0.3, 2.5), (2.0, 2.0))))
    message = caught.value.message
    assert "static gravity torque of actuator 1 at waypoint" in message
    assert "above its 0.3 N m limit" in message
    assert caught.value.field == "limits.torque"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"method": "toppra", "objective": "peak_torque"}, "objective"),
        ({"method": "simplex"}, "method"),
        ({"method": "socp", "objective": "peak_torque"}, "duration"),
        ({"method": "socp", "objective": "time_effort"}, "effort_weight"),
        ({"model": "newton"}, "model"),
        ({"duration": -1.0}, "duration"),
        ({"start_speed": float("nan")}, "start_speed"),
        ({"path": "zigzag"}, "path"),
    ],
)
def test_invalid_requests_name_their_field(kwargs: dict[str, Any], field: str) -> None:
    with pytest.raises(InvalidInput) as caught:
        plan(PlanInput(EQ29_WAYPOINTS, LIMITS, **kwargs))
    assert caught.value.field == field


def test_a_solver_out_of_time_says_so() -> None:
    with pytest.raises(SolverTimeout):
        plan(PlanInput(EQ30_WAYPOINTS, LIMITS, time_limit=1e-3))


def test_every_breakpoint_of_a_start_spline_is_a_gridpoint() -> None:
    """A spline from a moving start with an extra breakpoint (PathStart) has its third
    derivative jump there too: the grid must hold it, as it holds the waypoints."""
    start = PathStart(np.radians([2.0, -3.0]), np.array([0.6, -0.8]), 20.0 * np.array([0.8, 0.6]))
    targets = np.radians([[8.0, 4.0], [-6.0, 9.0], [-9.0, -2.0]])
    pieces = [path.pieces[0] for path in start_paths(targets, "spline", start=start)]
    broken = [piece for piece in pieces if len(piece.breaks) > len(piece.knots)]
    assert len(broken) >= 2  # START_BREAK_SHARES' splines
    for piece in broken:
        grid = uniform_grid(piece, 0.02)
        assert set(piece.breaks) <= set(grid)
        assert piece.breaks[1] not in piece.knots  # the extra one, which the knots lack


# Re-plans recorded in benchmarks.replan's loop (2026-12-21) that toppra refused with a
# SolverFailed before (position, velocity, acceleration of the start [rad, rad/s, rad/s^2],
# the waypoints ahead [rad]): the path's extra breakpoint between two gridpoints, the
# acceleration 14% over its limit there and no tightening that kept the start's speed; a first
# waypoint 2e-3 rad ahead round which the platform's velocity turns within one interval (torque
# 2.4 times its limit); tightenings that each halved the excess, 8 of them not enough; and one
# whose extra breakpoint, once a gridpoint, left two intervals near the start whose rise did
# not shrink with the step: the rise predicted there tightened every limit (the torque's to
# 22%), and the plan, 2.03 times slower than before, had no limit active. And one whose
# acceleration excess shrank by only a third of each tightening (6.0% over, then 3.2%, ...,
# 0.16% after the 8th): planned by the secant tightenings after them. And two near a limit
# whose excess between gridpoints no tightening removed on the preferred path (a torque 0.57%
# over whatever its factor; an acceleration excess that grew as it was tightened): planned
# on another path from the start.
REPLANS = {
    "extra breakpoint": (
        (1.0966376366420463, 0.7993540730432154),
        (0.421181783659333, -0.07619231856048587),
        (13.587702342884564, 18.59800017396738),
        [[0.08386450257392417, 0.09986998975863895], [0.09048156556160344, 0.10753288207321046],
         [0.08992467938256916, 0.11937315634937781]],
    ),
    "hairpin": (
        (1.1433790759077525, 1.1066115693403211),
        (-0.14826355220175141, -0.09714901448679253),
        (19.932832424662983, 8.97483590656875),
        [[0.09889720467971225, -0.06842465477084028], [0.11054548911251254, -0.07348060064990122],
         [0.13406718693253986, -0.08403736878292688]],
    ),
    "rise near the start": (
        (1.1362384183373027, 1.1828974822802878),
        (-0.05805209609371549, 0.011343839742990126),
        (-17.834969553743043, 9.373968187011522),
        [[0.09522409976231493, -0.11067309515131259], [0.10170139769387213, -0.10699101579613216],
         [0.11410421668316356, -0.10040065354068005]],
    ),
    "slow tightening": (
        (1.031764591759522, 1.1922229688714985),
        (0.01857373735765663, 0.21374401339379298),
        (3.403375003960798, -19.50783873134108),
        [[0.03293993718018478, -0.12678447933929737], [0.03938826987449401, -0.11559141072322876],
         [0.04963484960197844, -0.09133937758826682]],
    ),
    "slow convergence": (
        (1.0647490333321956, 1.1777143965684773),
        (0.19323074561576015, 0.1103135225925186),
        (-19.89048403018204, -9.282230796240537),
        [[0.05233553300341791, -0.11163688814387865], [0.04228143939611073, -0.09896538171359565],
         [0.02025463232152337, -0.07564559913739989]],
    ),
    "torque the start needs": (
        (1.165097660272363, 1.2320652622870383),
        (0.01174223953715647, -0.07637576528820571),
        (-16.188284325755255, -19.94199776908724),
        [[0.11598203182668906, -0.1313482436513118], [0.12493775744234414, -0.12301421107461569],
         [0.13953825622499536, -0.11097874942702689]],
    ),
    "acceleration excess that grows": (
        (0.9072537978404501, 0.7645798884742924),
        (0.2760222235407705, 0.03280108639292993),
        (0.6755503512111609, 19.930090231932585),
        [[-0.02983975511150188, 0.12207556882059917], [-0.011508591912306316, 0.12389385966189234],
         [0.012104059837840003, 0.1283202387342563]],
    ),
    # a start 0.04% inside its path's first set, short of START_AIM, on a set that shrank with
    # each halving of the grid near the start: 264,000 gridpoints and 24 s, then refused at
    # its time limit (1 s in the loop); the halvings now stop where they gain nothing
    "start narrowly inside": (
        (0.8642240480148545, 1.023873512978009),
        (0.015689780594897444, 0.00020153441550139692),
        (13.162413303309961, 19.395138890484887),
        [[-0.0644962023064978, -0.027768033067891253],
         [-0.05860527215372529, -0.028598304257447065],
         [-0.04916870495748714, -0.029988870327221157]],
    ),
}  # fmt: skip
REPLAN_LIMITS = Limits(torque=(5.0, 5.0), velocity=(2.0, 2.0), acceleration=(20.0, 20.0))
# [s] each re-plan's time limit: the loop's is 1 s, these take well under 0.3 s (a refusal at
# the limit, SolverTimeout, fails the test)
REPLAN_TIME_LIMIT = 5.0
Replan = tuple[tuple[float, float], tuple[float, float], tuple[float, float], list[list[float]]]


def replan_input(recorded: Replan, **kw: Any) -> PlanInput:
    """The loop's request of a recorded re-plan (start position, velocity, acceleration and
    the waypoints ahead), toppra's by default."""
    position, velocity, acceleration, waypoints = recorded
    return PlanInput(
        np.array(waypoints),
        REPLAN_LIMITS,
        start=StartState(position, velocity, acceleration),
        tolerance=0.01,
        time_limit=REPLAN_TIME_LIMIT,
        **kw,
    )


@pytest.mark.parametrize("case", sorted(REPLANS))
def test_recorded_replans_from_a_moving_start_are_planned(case: str) -> None:
    position, velocity, _, _ = REPLANS[case]
    trajectory = plan(replan_input(REPLANS[case], sample_period=0.01))
    assert trajectory.verification is not None and trajectory.verification.ok
    sample = trajectory.samples
    assert sample is not None
    np.testing.assert_allclose(sample.theta[0], position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(sample.theta_dot[0], velocity, rtol=0, atol=1e-6)
    bound = 1.0 + LIMIT_TOLERANCE
    assert (np.abs(sample.torque).max(axis=0) <= 5.0 * bound).all()
    assert (np.abs(sample.theta_dot).max(axis=0) <= 2.0 * bound).all()
    assert (np.abs(sample.theta_ddot).max(axis=0) <= 20.0 * bound).all()
    assert "fallback" not in trajectory.stats
    check = trajectory.verification  # time-optimal: a limit is active
    ratios = (*check.max_torque_ratio, *check.max_velocity_ratio)
    assert max(*ratios, *(check.max_acceleration_ratio or ())) > 0.99


# Re-plans recorded in benchmarks.replan's loop (2026-12-21) whose toppra plan claimed to be
# within its 1% tolerance of the path's grid limit and was 16.9%, 11.7%, 3.55% and 1.75% above
# it: durations on the first grids that rose or stalled as the grid was refined, read as
# converged, and a tightened solve's margin counted as the grid's own convergence.
UNCONVERGED_REPLANS = {
    "16.9% over": (
        (0.8175304766242961, 0.9452106883879485),
        (0.14389201677014007, 0.09945364792467536),
        (19.86680385599755, -7.036695398815409),
        [[-0.08420270815061157, 0.02200295535732804], [-0.07121148653712839, 0.02699254273105753],
         [-0.05291942730441967, 0.03819972115323776]],
    ),
    "11.7% over": (
        (1.1379442488882447, 0.8770401125961048),
        (0.040269601424532536, 0.0025031635796920106),
        (0.0, 0.0),
        [[0.09404071588273906, 0.054353249874580234], [0.0856120588561716, 0.05134599295472626],
         [0.07044912992842975, 0.046436090858231846]],
    ),
    "3.55% over": (
        (1.1956482296003739, 1.1886035123441063),
        (0.009608075565509806, 0.18645755597695252),
        (-0.5264335456281706, -19.964939189459372),
        [[0.13248065236976297, -0.11046946596671203], [0.13392071613639492, -0.09675367412676017],
         [0.1360545463140892, -0.06952976957936008]],
    ),
    "1.75% over": (
        (0.9456805266971743, 0.9636038216452805),
        (-1.118075943127175, -0.7017500505822797),
        (9.076170726455205, -1.412140543809388),
        [[-0.05136349653599422, 0.03102285487986039], [-0.05634149721467847, 0.03530266085939471],
         [-0.03579939222853946, 0.0234623827418329]],
    ),
}  # fmt: skip
REFERENCE_INTERVALS = (8e-5, 4e-5)  # [rad] the fine grids of a path's grid limit, first order


def grid_limit(problem: PlanProblem) -> float:
    """The duration [s] of ``problem``'s path as its grid is refined: TOPP-RA on grids of
    REFERENCE_INTERVALS (25-60 times finer than the plans'), extrapolated at first order."""
    grids_of = (toppra.grids_for_interval(problem, h) for h in REFERENCE_INTERVALS)
    (h1, t1), (h2, t2) = (
        (mean, sum(t.duration for t in solve_on_grids(problem, grids, problem.limits)))
        for _, mean, grids, _ in grids_of
    )
    return t2 - (t1 - t2) * h2 / (h1 - h2)


@pytest.mark.parametrize("case", sorted(UNCONVERGED_REPLANS))
def test_a_replan_that_claims_its_tolerance_is_within_it_of_the_grid_limit(case: str) -> None:
    request = replan_input(UNCONVERGED_REPLANS[case], sample_period=0.01)
    trajectory = plan(request)
    assert trajectory.stats.get("start_path") is None  # on the problem's own path
    limit = grid_limit(PlanProblem.of(request))
    error = trajectory.duration / limit - 1.0
    assert trajectory.stats["grid_converged"]
    assert 0.0 <= error <= 0.01
    # the estimate the plan gives is what it is, to a quarter of the tolerance (measured: 0.1%)
    assert trajectory.stats["duration_error_estimate"] == pytest.approx(error, abs=2.5e-3)


@pytest.mark.parametrize(
    "order, limit, constant",
    [(1.0, 0.5, 3.0), (0.7, 1.2, 0.8), (0.5, 0.1, 0.05), (1.0, 2.0, -4.0)],
)
def test_the_duration_model_finds_the_limit_of_a_convergence_it_describes(
    order: float, limit: float, constant: float
) -> None:
    steps = (4e-3, 1.7e-3, 6e-4)
    model = toppra.duration_model([(h, limit + abs(constant) * h**order) for h in steps])
    assert model.trusted
    assert model.order == pytest.approx(order, abs=1e-9)
    assert model.limit == pytest.approx(limit, rel=1e-9)


def test_the_duration_model_takes_a_faster_convergence_as_first_order() -> None:
    """Durations converging at second order on coarse grids: the limit is extrapolated at
    ORDER_MAX (first), below the true one, so the error left is overstated, not understated."""
    steps = (4e-3, 2e-3, 1e-3)
    levels = [(h, 1.0 + 5.0 * h**2) for h in steps]
    model = toppra.duration_model(levels)
    assert model.trusted and model.order == toppra.ORDER_MAX == 1.0
    t1, t2 = levels[1][1], levels[2][1]
    assert model.limit == pytest.approx(t2 - (t1 - t2), rel=1e-12)  # halving: one more step
    assert model.limit < 1.0


@pytest.mark.parametrize(
    "durations",
    [(0.172, 0.1726, 0.1712), (0.108, 0.108, 0.1075), (0.1335, 0.1328, 0.1321),
     (0.2, 0.188, 0.178)],
    ids=["rises", "stalls", "no faster than order 0", "order below ORDER_MIN"],
)  # fmt: skip
def test_the_duration_model_is_not_trusted_where_the_durations_do_not_converge(
    durations: tuple[float, float, float],
) -> None:
    steps = (4e-3, 2e-3, 1e-3)
    model = toppra.duration_model(list(zip(steps, durations, strict=True)))
    assert not model.trusted
    t1, t2 = durations[1:]
    assert model.limit == pytest.approx(t2 - abs(t1 - t2), rel=1e-12)  # first order, halving
    assert model.order == 1.0


def test_the_grid_near_a_start_stops_at_its_largest_number_of_intervals(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A recorded start whose first set needs 8 halvings near it (256 intervals across the
    stretch refined): under a cap of 100 intervals the refinement stops before it (the cap is
    there against a refinement that would go on without end, ``start_grid``)."""
    position, velocity, acceleration, waypoints = REPLANS["start narrowly inside"]
    start = StartState(position, velocity, acceleration)
    problem = PlanProblem.of(PlanInput(np.array(waypoints), REPLAN_LIMITS, start=start))
    free = start_grid.start_refinement(problem)
    assert free.reach / free.step == pytest.approx(256.0)
    monkeypatch.setattr(start_grid, "MAX_START_INTERVALS", 100)
    capped = start_grid.start_refinement(problem)
    assert 0.0 < capped.reach <= 100 * capped.step
    assert capped.step > free.step


def test_an_interval_over_its_rise_is_cut_into_the_parts_its_rise_predicts() -> None:
    """Rise 4e-6 -> sqrt(16) = 4 parts; 0 -> none; 1 -> the cap (MAX_SPLIT); 5e-6 but not
    below the rise its parent was split at (1e-6: splitting did not shrink it) -> none; the
    gridpoints kept exactly, each new part carrying the rise its parent was split at."""
    grid = np.array([0.0, 0.3, 0.5, 0.9, 1.0])
    over = np.array([4e-6, 0.0, 1.0, 5e-6])
    bound = np.array([np.inf, 7.0, np.inf, 1e-6])
    cut = (over > toppra.SPLIT_TOL) & (over < bound)
    split, parents = toppra._split(grid, over, bound, cut)
    parts = [4, 1, toppra.MAX_SPLIT, 1]
    assert len(split) == sum(parts) + 1
    assert set(grid) <= set(split)
    np.testing.assert_allclose(split[:5], [0.0, 0.075, 0.15, 0.225, 0.3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.diff(split[5:22]), 0.4 / toppra.MAX_SPLIT, rtol=1e-12)
    assert cut.tolist() == [True, False, True, False]
    expected = np.repeat([4e-6, 7.0, 1.0, 1e-6], parts)
    np.testing.assert_array_equal(parents, expected)


@pytest.mark.parametrize(
    "position, velocity, acceleration, waypoints",
    [  # two re-plans of benchmarks.replan's loop (2026-12-21) whose halvings ran all 12 rounds
        (
            (1.1326848681770152, 1.1778694727292156),
            (-0.06882796573202185, -0.0022212333087723753),
            (-8.864016725352432, 19.958336193007888),
            [[0.0929591067840237, -0.1081104664303015], [0.10017417868314121, -0.10527510428361489],
             [0.11410421668316356, -0.10040065354068005]],
        ),
        (
            (0.7395049948446212, 1.1206558745593145),
            (0.21588967426499303, -0.4219048903998615),
            (19.991729358664653, 16.565646488757217),
            [[-0.1239906546980626, -0.08490472563028986],
             [-0.11591556890778063, -0.07930611705704368],
             [-0.10710936653262984, -0.08530273772355687]],
        ),
    ],
)  # fmt: skip
def test_the_grid_split_where_a_limit_is_exceeded_takes_few_rounds(
    position: Any, velocity: Any, acceleration: Any, waypoints: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each interval over is cut into the parts its rise predicts at once: the split ends
    within 6 solves, where halving the same grids took all 12 rounds; what it leaves is within
    SPLIT_TOL (or not split again: a part whose rise did not shrink)."""
    start = StartState(position, velocity, acceleration)
    problem = PlanProblem.of(
        PlanInput(np.array(waypoints), REPLAN_LIMITS, start=start, tolerance=0.01)
    )
    _, _, grids, _ = toppra.grids_for_interval(problem, GRID_STEP / 2)
    solves: list[int] = []
    solve = toppra.solve_on_grids

    def counted(problem: PlanProblem, grids: list[Any], limits: Limits) -> Any:
        solves.append(sum(len(g) for g in grids))
        return solve(problem, grids, limits)

    monkeypatch.setattr(toppra, "solve_on_grids", counted)
    split = toppra.split_where_exceeded(problem, grids)
    assert 2 <= len(solves) <= 6
    assert sum(len(g) for g in split) <= 300
    monkeypatch.undo()
    timings = solve_on_grids(problem, split, problem.limits)
    assert all(t.duration > 0 for t in timings)
    plan_input = PlanInput(np.array(waypoints), REPLAN_LIMITS, start=start, tolerance=0.01)
    trajectory = plan(plan_input)
    assert trajectory.verification is not None and trajectory.verification.ok


# benchmarks.replan's loop (2026-12-21): the robot overshot to 2.137 rad/s on actuator 2, above
# its 2 rad/s limit; the spline from that start swung through poses whose gravity is above the
# torque limit, and the answer was that torque limit's error, after a search of up to a second
OVER_THE_LIMIT = (
    (1.1399362232809416, 1.0887363075363141),
    (0.28688038411245254, 2.1368351726329258),
    (-0.0732956625033106, 0.00010838724623141172),
    [[0.1058580432562973, -0.08187037183784915], [0.10866496868247727, -0.04281745159675533],
     [0.10539716440973787, 0.05806141139813378]],
)  # fmt: skip


@pytest.mark.parametrize("method", ["toppra", "socp"])
def test_a_start_above_the_velocity_limit_is_refused_naming_start_velocity(method: str) -> None:
    request = replan_input(OVER_THE_LIMIT, method=method)
    with pytest.raises(StartTooFast) as info:
        plan(request)
    error = info.value
    assert (error.field, error.index) == ("start.velocity", 1)
    assert "start.velocity[1] (actuator 2) = 2.13684 rad/s is above its limit of 2 rad/s" in (
        error.message
    )
    speed = PlanProblem.of(request).initial_speed
    # the velocity limit alone allows speed / 1.0684; the path of a start slowed to it bends
    # too hard for that speed, and what it can take is named
    assert 0.0 < error.fastest < speed / (2.1368351726329258 / 2.0)
    assert f"the path can take at most {error.fastest:.6g} rad/s" in error.message


@pytest.mark.parametrize(("over", "refused"), [(0.5e-6, False), (2e-6, True), (0.25, True)])
def test_the_velocity_limit_check_slows_the_start_to_just_below_it(
    over: float, refused: bool
) -> None:
    """Within LIMIT_TOLERANCE the start goes on to the path method; above it, the start slowed
    to SLOWED_MARGIN below the limit is tried, and where it plans, the speed named is the one
    at which the worst rate meets its limit."""
    position, velocity, _, waypoints = REPLANS["hairpin"]
    worst = np.abs(velocity).max()
    start = StartState(position, tuple(np.asarray(velocity) * 2.0 * (1 + over) / worst))
    problem = PlanProblem.of(PlanInput(np.array(waypoints), REPLAN_LIMITS, start=start))
    tried: list[PlanProblem] = []

    def solve(slowed: PlanProblem) -> Trajectory:
        tried.append(slowed)
        return None  # type: ignore[return-value]  # planned: nothing is read of it

    error = path_method_starts._over_the_velocity_limit(problem, solve)
    if not refused:
        assert error is None and not tried
        return
    assert isinstance(error, StartTooFast) and error.index == int(np.argmax(np.abs(velocity)))
    (slowed,) = tried
    assert slowed.deadline is problem.deadline
    assert slowed.start is not None
    rate = np.abs(slowed.start.velocity).max()
    assert rate == pytest.approx(2.0 * (1 - path_method_starts.SLOWED_MARGIN), rel=1e-12)
    ratio = (1 + over) / (1 - path_method_starts.SLOWED_MARGIN)
    assert error.fastest == pytest.approx(problem.initial_speed / ratio, rel=1e-12)
