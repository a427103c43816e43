"""The limit guarantee: every returned sample within every limit, no feasible request refused,
each method checked along the motion it returns; and toppra's requested accuracy.

The seeded audit is ``benchmarks.fuzz`` at a small size, with its fixed requests
(``EDGE_REQUESTS``, ``REGRESSION_REQUESTS``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchmarks.fuzz import (
    EDGE_REQUESTS,
    REGRESSION_REQUESTS,
    START_REGRESSION_REQUESTS,
    audit,
    audit_drawn,
    requests_for,
)
from planner import InvalidInput, Mechanism, SolverFailed, SolverTimeout, Unreachable
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.path import make_path
from planner.planners.collocation import plan as collocation_plan
from planner.planners.path_problem import assemble, slowed_uniformly, stretched_to, timings_of
from planner.planning import plan
from planner.problem import PlanInput, PlanProblem
from planner.trajectory import LIMIT_TOLERANCE, Limits

pytestmark = pytest.mark.slow(seconds=25)  # the longest files first (tests/conftest.py)

LIMITS = Limits(torque=(2.5, 2.5), velocity=(2.0, 2.0))


@pytest.mark.parametrize("request_body", EDGE_REQUESTS, ids=lambda r: r["method"])
def test_the_issue_requests_are_planned_within_their_limits(request_body: dict[str, Any]) -> None:
    result = audit(request_body)
    assert result["status"] == "ok", result
    assert max(result["worst"]["torque"], result["worst"]["velocity"]) <= 1 + LIMIT_TOLERANCE
    # time-optimal: a limit is reached, so the check is not vacuous
    assert max(result["worst"].values()) > 0.99


# seeded random requests, feasible by construction, for every method (collocation once: slow)
SMALL_FUZZ = requests_for(seed=2026, count=3, methods=("toppra", "socp", "ruckig"))[:9] + (
    requests_for(seed=7, count=1, methods=("collocation",))
)
# ... and with drives and RMS limits (``benchmarks.fuzz.run.with_drive``)
SMALL_FUZZ += requests_for(seed=31, count=2, methods=("toppra", "socp", "ruckig"), drives=True)[:6]
# ... and with payload ranges, audited on points of the box
# (``benchmarks.fuzz.payloads.with_payload``)
SMALL_FUZZ += requests_for(seed=43, count=1, methods=("toppra", "socp", "ruckig"), payloads=True)[
    :3
]
# ... and with torque-speed envelopes, audited on the curve (``benchmarks.fuzz.envelopes``;
# toppra's rides its envelope at this seed)
SMALL_FUZZ += requests_for(seed=62, count=1, methods=("toppra", "socp", "ruckig"), envelopes=True)[
    :3
]


@pytest.mark.parametrize(
    "request_body", SMALL_FUZZ + REGRESSION_REQUESTS, ids=lambda r: r["method"]
)
def test_seeded_random_requests_pass_the_audit(request_body: dict[str, Any]) -> None:
    result = audit(request_body)
    assert result["status"] == "ok", result


# seeded re-plans from states of valid plans (benchmarks.fuzz --starts), for every method
SMALL_START_FUZZ = requests_for(seed=21, count=2, methods=("toppra", "socp", "ruckig"), starts=True)
SMALL_START_FUZZ += requests_for(seed=21, count=1, methods=("collocation",), starts=True)


@pytest.mark.parametrize("drawn", SMALL_START_FUZZ, ids=lambda r: r["method"])
def test_seeded_starts_from_valid_plans_are_planned_within_the_limits(
    drawn: dict[str, Any],
) -> None:
    request, result = audit_drawn(drawn)
    assert "start" in request
    assert result["status"] == "ok", result


@pytest.mark.parametrize("request_body", START_REGRESSION_REQUESTS, ids=lambda r: r["method"])
def test_regression_starts_are_planned_within_the_limits(request_body: dict[str, Any]) -> None:
    result = audit(request_body)
    assert result["status"] == "ok", result


def test_toppra_meets_the_requested_tolerance() -> None:
    fine = plan(PlanInput(EQ29_WAYPOINTS, LIMITS, tolerance=1e-5))
    for tolerance in (1e-2, 1e-3):
        coarse = plan(PlanInput(EQ29_WAYPOINTS, LIMITS, tolerance=tolerance))
        assert coarse.stats["tolerance"] == tolerance
        assert coarse.stats["duration_error_estimate"] <= tolerance
        # against a 100x finer solution: within the tolerance, and not slower than needed
        assert 0.0 <= coarse.duration / fine.duration - 1.0 <= tolerance
    assert fine.stats["gridpoints"] > coarse.stats["gridpoints"]


def test_the_circle_is_within_the_tolerance_of_its_converged_duration() -> None:
    # the converged time-optimal duration of the circle on our spline is ~1.22511 s
    circle = plan(PlanInput(EQ30_WAYPOINTS, LIMITS))
    assert 1.22511 * (1 - 2e-4) <= circle.duration <= 1.22511 * (1 + 1e-3)
    assert circle.stats["tightenings"] == 0  # the built-in margin sufficed
    assert circle.verification is not None and circle.verification.ok


@pytest.mark.parametrize("tolerance", [0.0, 1e-9, 0.5, float("nan")])
def test_tolerance_out_of_range_is_rejected(tolerance: float) -> None:
    with pytest.raises(InvalidInput, match="tolerance") as caught:
        plan(PlanInput(EQ29_WAYPOINTS, LIMITS, tolerance=tolerance))
    assert caught.value.field == "tolerance"


def test_the_fallback_slows_a_plan_until_it_is_within_the_limits() -> None:
    fast = plan(PlanInput(EQ29_WAYPOINTS, LIMITS))
    tighter = Limits(torque=(2.0, 2.0), velocity=(1.5, 1.5))
    assert not fast.verify(tighter).ok
    problem = PlanProblem.of(PlanInput(EQ29_WAYPOINTS, tighter))
    slowed = slowed_uniformly(problem)(fast)
    assert slowed is not None
    check = slowed.verify(tighter)
    assert check.ok
    assert slowed.duration == pytest.approx(fast.duration * slowed.stats["slowdown_factor"])
    # the smallest slow-down: some limit is reached within the margin
    assert max(*check.max_torque_ratio, *check.max_velocity_ratio) > 1 - 1e-3
    np.testing.assert_allclose(slowed.at([slowed.duration]).phi[0], EQ29_WAYPOINTS[-1], atol=1e-9)


def test_no_fallback_where_gravity_alone_exceeds_a_limit() -> None:
    fast = plan(PlanInput(EQ29_WAYPOINTS, LIMITS))
    static = Limits(torque=(0.05, 0.05), velocity=(2.0, 2.0))
    assert slowed_uniformly(PlanProblem.of(PlanInput(EQ29_WAYPOINTS, static)))(fast) is None


def test_collocation_falls_back_to_the_verified_path_motion_when_ipopt_fails(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def failing(*args: Any, **kwargs: Any) -> Any:
        raise SolverFailed("collocation: Ipopt ended with Restoration_Failed", field="method")

    monkeypatch.setattr(collocation_plan, "_solve_verified", failing)
    waypoints = np.radians([[0.0, 0.0], [10.0, -10.0]])
    fastest = plan(PlanInput(waypoints, LIMITS, method="collocation"))
    assert fastest.stats["fallback"] == "toppra"
    assert "Restoration_Failed" in fastest.stats["fallback_reason"]
    assert fastest.verify(LIMITS).ok
    effort = plan(
        PlanInput(waypoints, LIMITS, method="collocation", objective="effort", duration=1.0)
    )
    assert effort.stats["fallback"] == "toppra_slowed"
    assert effort.duration == pytest.approx(1.0, rel=1e-12)
    assert effort.verify(LIMITS).ok
    jerky = Limits((2.5, 2.5), (2.0, 2.0), None, (500.0, 500.0))  # no acceleration: no ruckig
    with pytest.raises(SolverFailed, match="Restoration_Failed"):
        plan(PlanInput(waypoints, jerky, method="collocation"))


def test_collocation_falls_back_to_toppra_when_the_finer_grid_fails(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # the first solve verifies slower than toppra and the finer grid's solve fails (its motion
    # leaves the workspace, or Ipopt runs out of its budget): the verified toppra motion answers
    calls: list[int | None] = []

    def slow_then_failing(
        problem: PlanProblem, guide: Any, objective: str, duration: Any, per_segment: Any, _: Any
    ) -> Any:
        calls.append(per_segment)
        if len(calls) > 1:
            raise SolverFailed("collocation: the optimised motion left the workspace", field="x")
        timings = timings_of(guide)
        assert timings is not None
        slower = stretched_to(timings, 1.1 * guide.duration)  # verified, slower than toppra
        return assemble(problem, slower, "collocation", {"intervals_per_segment": 4})

    monkeypatch.setattr(collocation_plan, "_solve_verified", slow_then_failing)
    waypoints = np.radians([[0.0, 0.0], [10.0, -10.0], [-5.0, -12.0]])
    fastest = plan(PlanInput(waypoints, LIMITS, method="collocation"))
    assert len(calls) == 2  # the first solve and the finer grid's
    assert fastest.stats["fallback"] == "toppra"
    assert "left the workspace" in fastest.stats["fallback_reason"]
    assert fastest.verification is not None and fastest.verification.ok
    assert fastest.duration == pytest.approx(fastest.stats["toppra_duration"], rel=1e-12)


def test_ruckig_is_not_refused_for_a_platform_path_it_does_not_follow() -> None:
    # the last of EDGE_REQUESTS: the platform-space line leaves the workspace, ruckig's
    # motion does not
    body = EDGE_REQUESTS[-1]
    m = body["mechanism"]
    mech = Mechanism(
        alpha1=np.radians(m["alpha1"]),
        alpha2=np.radians(m["alpha2"]),
        beta=np.radians(m["beta"]),
        mass=m["mass"],
        radius=m["radius"],
        cog_height=m["cog_height"],
    )
    with pytest.raises(Unreachable, match="leaves the workspace"):
        make_path(np.radians(body["waypoints"]), "linear", mech)
    result = audit(body)
    assert result["status"] == "ok", result


def test_collocation_under_a_jerk_limit_falls_back_to_ruckig(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def failing(*args: Any, **kwargs: Any) -> Any:
        raise SolverFailed("collocation: Ipopt did not converge (Maximum_Iterations_Exceeded)")

    # the whole Ipopt stage fails (not only its solve): no jerk-limited NLP is built for nothing
    monkeypatch.setattr(collocation_plan, "_solve_verified", failing)
    waypoints = np.radians([[0.0, 0.0], [10.0, -10.0], [-5.0, -12.0]])
    jerky = Limits((2.5, 2.5), (2.0, 2.0), (20.0, 20.0), (200.0, 200.0))
    fastest = plan(PlanInput(waypoints, jerky, method="collocation"))
    assert fastest.stats["fallback"] == "ruckig"
    assert fastest.method == "collocation"
    assert fastest.verify(jerky).ok
    effort = plan(
        PlanInput(waypoints, jerky, method="collocation", objective="effort", duration=3.0)
    )
    assert effort.stats["fallback"] == "ruckig_slowed"
    assert effort.duration == pytest.approx(3.0, rel=1e-9)
    check = effort.verify(jerky)
    assert check.ok and check.max_jerk_ratio is not None
    np.testing.assert_allclose(effort.at([3.0]).phi[0], waypoints[-1], atol=1e-7)


def test_socp_falls_back_to_the_verified_toppra_plan_when_clarabel_fails(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from planner.planners.socp import plan as socp_plan

    def failing(*args: Any, **kwargs: Any) -> Any:
        raise SolverFailed("Clarabel ended with status InsufficientProgress", field="method")

    monkeypatch.setattr(socp_plan, "solve_socp", failing)
    fastest = plan(PlanInput(EQ29_WAYPOINTS, LIMITS, method="socp"))
    assert fastest.stats["fallback"] == "toppra" and fastest.method == "socp"
    assert fastest.duration == pytest.approx(
        plan(PlanInput(EQ29_WAYPOINTS, LIMITS)).duration, rel=1e-12
    )
    assert fastest.verify(LIMITS).ok
    slow = plan(
        PlanInput(EQ29_WAYPOINTS, LIMITS, method="socp", objective="peak_torque", duration=1.5)
    )
    assert slow.stats["fallback"] == "toppra_slowed"
    assert slow.duration == pytest.approx(1.5, rel=1e-12)
    assert slow.verify(LIMITS).ok


def test_socp_answers_its_own_optimum_where_clarabel_stalled() -> None:
    """The paper's eq. 29 under its own peaks (benchmarks.paper's limits, rigid_body, 12,379
    gridpoints), where Clarabel can stop with InsufficientProgress: socp answers its own
    optimum (no fallback) and agrees with toppra."""
    limits = Limits(
        (0.6330565959264715, 0.6165627509902121), (0.5673159002749179, 0.8340573106003487)
    )
    convex = plan(PlanInput(EQ29_WAYPOINTS, limits, method="socp"))
    assert convex.stats.get("fallback") is None
    assert convex.stats["certificate"]["relative_gap"] == pytest.approx(0.0, abs=1e-5)
    assert convex.duration == pytest.approx(
        plan(PlanInput(EQ29_WAYPOINTS, limits)).duration, rel=1e-5
    )
    assert convex.verify(limits).ok


def test_socp_tries_clarabel_again_with_each_setting_until_one_solves(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A Clarabel run that stalls (InsufficientProgress, on about 6 of 1,000 random requests) is
    run again with iterative refinement, then at 1e-6: the plan is socp's own, not a fallback."""
    from planner.planners.socp import solve as socp_solve

    real = socp_solve.clarabel.DefaultSolver
    tried: list[tuple[float, bool]] = []

    class Stalling:
        def __init__(self, *args: Any) -> None:
            settings = args[-1]
            tried.append((settings.tol_feas, settings.iterative_refinement_enable))
            self.solver = real(*args)

        def solve(self) -> Any:
            solution = self.solver.solve()
            if len(tried) < len(socp_solve.ATTEMPTS):
                return type(
                    "Stalled",
                    (),
                    {
                        "status": socp_solve.clarabel.SolverStatus.InsufficientProgress,
                        "x": solution.x,
                    },
                )()
            return solution

    monkeypatch.setattr(socp_solve.clarabel, "DefaultSolver", Stalling)
    convex = plan(PlanInput(EQ29_WAYPOINTS, LIMITS, method="socp"))
    assert tried == list(socp_solve.ATTEMPTS)
    assert convex.stats.get("fallback") is None and convex.verify(LIMITS).ok
    assert convex.stats["certificate"]["relative_gap"] == pytest.approx(0.0, abs=1e-5)


def test_collocation_falls_back_to_ruckig_after_ipopt_spent_the_whole_budget(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The plan's deadline stops Ipopt (a jerk-limited request like the one below can use up
    the time_limit in its tightening's re-solves): the ruckig chain still gets
    FALLBACK_MIN_TIME, and the feasible request is answered, not refused."""

    def spent(problem: PlanProblem, *args: Any, **kwargs: Any) -> Any:
        time.sleep(problem.time_limit)
        raise SolverTimeout("Ipopt stopped at the plan's time budget (User_Requested_Stop)")

    monkeypatch.setattr(collocation_plan, "_solve_verified", spent)
    # a random jerk-limited request of benchmarks.fuzz, its rates from deg to rad
    waypoints = np.radians([[11.623, 1.378], [4.839, 6.463], [-2.812, 11.045], [9.166, -5.77],
                            [2.785, -7.692]])  # fmt: skip
    rates = np.radians([202.96884437123282, 4204.773933045621, 194965.05370528324])
    limits = Limits(
        (0.8803371543446736, 0.8620838344039545),
        (rates[0], rates[0]),
        acceleration=(rates[1], rates[1]),
        jerk=(rates[2], rates[2]),
    )
    chain = plan(PlanInput(waypoints, limits, method="collocation", time_limit=0.5))
    assert chain.stats["fallback"] == "ruckig"
    assert "User_Requested_Stop" in chain.stats["fallback_reason"]
    assert chain.verify(limits).ok


def test_the_fuzz_repeats_a_part_of_its_draw(tmp_path: Path) -> None:
    """``--paths linear`` audits the linear-path requests of the same seeded draw, no others."""
    from benchmarks.fuzz import main

    assert (
        main(
            [
                "--out",
                str(tmp_path),
                "--seed",
                "5",
                "--count",
                "6",
                "--methods",
                "toppra",
                "--paths",
                "linear",
                "--workers",
                "1",
            ]
        )
        == 0
    )
    report = json.loads((tmp_path / "fuzz.json").read_text())
    every = requests_for(5, 6, ("toppra",))
    linear = [r for r in every if r.get("path", "spline") == "linear"]
    assert report["summary"]["toppra"]["requests"] == len(linear)
    assert 0 < len(linear) < len(every)
    assert report["settings"]["paths"] == ["linear"]


# a request with a skewed torque peak: a sample 0.28 ms from it reaches 1 + 1.2e-6 of the limit
# where the dense check places peaks by one parabola per 2 ms segment (without its second
# parabola about each vertex near a limit, planner.segment_peaks.PEAK_BAND)
SKEWED_PEAK = {
    "waypoints": [[-4.814, 8.498], [0.491, 11.494], [11.871, 3.312], [11.834, 9.503]],
    "model": "paper",
    "path": "linear",
    "limits": Limits((1.7627648588959484, 1.8247702554655403), (4.037473, 4.037473)),
}


def _skewed_peak_plan(**extra: Any) -> Any:
    return plan(
        PlanInput(
            np.radians(SKEWED_PEAK["waypoints"]),
            SKEWED_PEAK["limits"],
            model=SKEWED_PEAK["model"],
            path=SKEWED_PEAK["path"],
            **extra,
        )
    )


def test_samples_above_a_limit_the_dense_check_passed_are_solved_again(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # without the peak search (no segment's parabola counts as near a limit) the dense check
    # passes the plan, its 1 ms samples do not: the limit is tightened by the samples' excess
    monkeypatch.setattr("planner.segment_peaks.PEAK_BAND", -np.inf)
    limits = SKEWED_PEAK["limits"]
    unsampled = _skewed_peak_plan()
    seen = unsampled.at(np.arange(0.0, unsampled.duration, 1e-3))
    assert np.abs(seen.torque).max(axis=0).max() / min(limits.torque) > 0.99  # at the limit
    assert unsampled.verification.ok
    over = (np.abs(seen.torque) / np.asarray(limits.torque)).max()
    assert over > 1 + LIMIT_TOLERANCE  # what the samples alone would have returned
    sampled = _skewed_peak_plan(sample_period=1e-3)
    assert sampled.stats["sample_tightenings"] >= 1
    s = sampled.samples
    assert s is not None and np.allclose(np.diff(s.time)[:-1], 1e-3)
    assert (np.abs(s.torque) / np.asarray(limits.torque)).max() <= 1 + LIMIT_TOLERANCE
    assert (np.abs(s.theta_dot) / np.asarray(limits.velocity)).max() <= 1 + LIMIT_TOLERANCE
    assert sampled.verification.ok and sampled.verification.returned_samples == len(s.time)
    assert sampled.duration > unsampled.duration  # slower by the tightening, not otherwise


def test_a_plan_refuses_more_samples_than_asked() -> None:
    with pytest.raises(InvalidInput, match="sample_period") as error:
        _skewed_peak_plan(sample_period=1e-3, max_samples=100)
    assert error.value.field == "sample_period"
    with pytest.raises(InvalidInput, match="sample period"):
        _skewed_peak_plan(sample_period=0.0)
