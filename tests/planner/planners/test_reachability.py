"""TOPP-RA's passes in closed form (planner.planners.reachability) against the toppra package.

The toppra package solves the same discretised problem with its seidel LP per gridpoint
(``planner.planners.toppra_reference``): the controllable sets must be equal to rounding and the
timings as long, on the paper's paths (table) and over random paths and limits (property).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import toppra.algorithm as ta
from hypothesis import assume, given
from hypothesis import strategies as st

from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.path_timing import PathTiming
from planner.planners import reachability
from planner.planners.path_problem import grid_data
from planner.planners.reachability import controllable_sets, stage_bounds
from planner.planners.toppra import grids_of, solve_piece
from planner.planners.toppra_reference import SpmPathConstraint, ToppraActuatorPath
from planner.problem import PlanInput, PlanProblem
from planner.trajectory import Limits

SET_TOL = 1e-9  # relative: toppra's LPs and the closed form agree to rounding (seen: 6e-15)
DURATION_TOL = 1e-6  # relative: toppra's forward pass lowers x by up to 1e-7 per step
# [-] toppra's LPs (seidel) are no reference where the path nearly stops: at a gridpoint whose
# actuator speed |theta'| is below this share of the path's largest, they return NaN for a
# bounded set (seen: 1e-3, a reversal between waypoints 2e-3 rad apart, x <= 3.5e-3 there)
NEAR_STOP = 1e-2
PAPER = {"eq29": EQ29_WAYPOINTS, "eq30": EQ30_WAYPOINTS}
PLAIN = Limits((2.5, 2.5), (2.0, 2.0))
ACCELERATION = Limits((2.5, 2.5), (2.0, 2.0), (6.0, 6.0))


def toppra_algorithm(problem: PlanProblem, piece: int, grid: np.ndarray) -> ta.TOPPRA:
    apath = problem.actuator_paths()[piece]
    constraint = SpmPathConstraint(apath, problem.limits)
    return ta.TOPPRA(
        [constraint], ToppraActuatorPath(apath), gridpoints=grid, solver_wrapper="seidel"
    )


def assert_sets_match(problem: PlanProblem, step: float, end_share: float = 0.0) -> bool:
    """Our sets equal toppra's on every piece (or both empty), ending at ``end_share`` of the
    largest squared speed the velocity limits allow at the piece's end; whether all were
    non-empty."""
    feasible = True
    for k, grid in enumerate(grids_of(problem, step)):
        apath = problem.actuator_paths()[k]
        data = grid_data(apath, grid)
        top = float(data.max_x(problem.limits)[-1])
        x_end = end_share * top if np.isfinite(top) else end_share
        ours = controllable_sets(data, problem.limits, x_end)
        theirs = toppra_algorithm(problem, k, grid).compute_controllable_sets(
            np.sqrt(x_end), np.sqrt(x_end)
        )
        if ours is None:
            assert np.isnan(theirs).any(), "toppra finds a set where the closed form finds none"
            feasible = False
            continue
        assert not np.isnan(theirs).any(), "the closed form finds a set where toppra finds none"
        np.testing.assert_allclose(ours, theirs, rtol=SET_TOL, atol=SET_TOL)
    return feasible


@pytest.mark.parametrize("name", ["eq29", "eq30"])
@pytest.mark.parametrize("limits", [PLAIN, ACCELERATION], ids=["torque", "acceleration"])
@pytest.mark.parametrize("step", [0.02, 0.004])
def test_sets_and_timing_equal_toppra_on_the_paper_paths(
    name: str, limits: Limits, step: float
) -> None:
    problem = PlanProblem.of(PlanInput(np.asarray(PAPER[name]), limits))
    assert assert_sets_match(problem, step)
    assert assert_sets_match(problem, step, end_share=0.05)  # arriving at a speed
    for k, grid in enumerate(grids_of(problem, step)):
        apath = problem.actuator_paths()[k]
        _, sd, _ = toppra_algorithm(problem, k, grid).compute_parameterization(0.0, 0.0)
        theirs = PathTiming(apath.piece, grid, sd**2)
        ours = solve_piece(apath, grid, limits, 0.0, 0.0)
        assert ours is not None
        assert ours.duration == pytest.approx(theirs.duration, rel=DURATION_TOL)
        # the greedy pass from the exact sets is never slower than toppra's anywhere
        assert np.all(ours.x[1:-1] >= sd[1:-1] ** 2 * (1 - DURATION_TOL))


def test_rows_that_do_not_bound_u_bound_x() -> None:
    """eq. 30 at rest: tau_1 does not depend on the path acceleration at s = 0 (a = 0), so its
    limit bounds x alone there, and on the 0.02 rad grid a far-end row is exactly parallel to
    K's own bounds on u (1 - 2 delta q = 0): both cases of the closed form, checked against
    toppra's sets above; here the first bound itself, |b x + c| <= limit."""
    problem = PlanProblem.of(PlanInput(np.asarray(EQ30_WAYPOINTS), PLAIN))
    grid = grids_of(problem, 0.02)[0]
    data = grid_data(problem.actuator_paths()[0], grid)
    assert abs(data.a[0, 0]) < 1e-12 * abs(data.b[0, 0])
    x_top = (2.5 - abs(data.c[0, 0])) / abs(data.b[0, 0])
    assert stage_bounds(data, PLAIN)[0, 1] == pytest.approx(x_top, rel=1e-12)
    assert assert_sets_match(problem, 0.02)


@given(
    waypoints=st.lists(
        st.tuples(st.floats(-0.15, 0.15), st.floats(-0.15, 0.15)), min_size=2, max_size=4
    ),
    torque=st.floats(0.3, 5.0),
    velocity=st.floats(0.3, 4.0),
    acceleration=st.one_of(st.none(), st.floats(1.0, 40.0)),
    model=st.sampled_from(["rigid_body", "paper"]),
    kind=st.sampled_from(["spline", "linear"]),
    step=st.sampled_from([0.03, 0.008]),
    end_share=st.sampled_from([0.0, 0.3]),
)
def test_sets_equal_toppra_over_random_paths_and_limits(
    waypoints: list[tuple[float, float]],
    torque: float,
    velocity: float,
    acceleration: float | None,
    model: str,
    kind: str,
    step: float,
    end_share: float,
) -> None:
    phi = np.asarray(waypoints)
    if np.min(np.linalg.norm(np.diff(phi, axis=0), axis=1)) < 1e-3:
        phi = phi + np.arange(len(phi))[:, None] * np.array([1e-2, -7e-3])
    accel = None if acceleration is None else (acceleration, acceleration)
    limits = Limits((torque, torque), (velocity, velocity), accel)
    problem = PlanProblem.of(PlanInput(phi, limits, path=kind, model=model))
    assume(not _nearly_stops(problem, step))
    assert_sets_match(problem, step, end_share)


def _nearly_stops(problem: PlanProblem, step: float) -> bool:
    """Whether a gridpoint of ``problem``'s grids of ``step`` has an actuator speed |theta'|
    below NEAR_STOP of the path's largest (both actuators nearly still there)."""
    speeds = [
        np.abs(grid_data(apath, grid).dtheta).max(axis=1)
        for apath, grid in zip(problem.actuator_paths(), grids_of(problem, step), strict=True)
    ]
    return bool(min(s.min() for s in speeds) < NEAR_STOP * max(s.max() for s in speeds))


@pytest.mark.parametrize("name", ["eq29", "eq30"])
@pytest.mark.parametrize("limits", [PLAIN, ACCELERATION], ids=["torque", "acceleration"])
def test_the_compiled_scans_equal_the_python_ones_bit_for_bit(
    name: str, limits: Limits, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The scans compiled (numba) and run as Python (what NUMBA_DISABLE_JIT gives a one-shot
    CLI plan): the same double operations in the same order, the same bits."""
    problem = PlanProblem.of(PlanInput(np.asarray(PAPER[name]), limits))
    apath, grid = problem.actuator_paths()[0], grids_of(problem, 0.004)[0]
    compiled = solve_piece(apath, grid, limits, 0.0, 0.0)
    assert "numba" in sys.modules
    for scan in ("_backward_scan", "_forward_scan"):
        monkeypatch.setattr(reachability, scan, getattr(reachability, scan).py_func)
    interpreted = solve_piece(apath, grid, limits, 0.0, 0.0)
    assert compiled is not None and interpreted is not None
    np.testing.assert_array_equal(compiled.x, interpreted.x)


def test_numba_is_not_imported_with_its_switch_off() -> None:
    """With NUMBA_DISABLE_JIT set, a toppra plan runs the scans as Python without importing
    numba (half a second of a one-shot process)."""
    code = (
        "import sys, numpy as np\n"
        "from planner import Limits, PlanInput, plan\n"
        "from planner.paper_motions import EQ29_WAYPOINTS\n"
        "plan(PlanInput(np.asarray(EQ29_WAYPOINTS), Limits((2.5, 2.5), (2.0, 2.0))))\n"
        "print('numba' in sys.modules)\n"
    )
    env = {**os.environ, reachability.NO_JIT: "1"}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert done.stdout.split() == ["False"]
