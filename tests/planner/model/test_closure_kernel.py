"""The compiled loops against the numpy forms they stand in for: the closures' kinematics,
forward kinematics and platform rates (``planner.model.closure_kernel``), the actuator rates
and torques (``planner.model.dynamics_kernel``), a path's values (``path._horner``) and
TOPP-RA's bounds on u and stage bounds (``reachability._u_bound_scan``, ``_stage_scan``)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.errors import InvalidInput, Unreachable
from planner.jit import NO_JIT
from planner.model.dynamics import MODEL_NAMES, motion_terms
from planner.model.kinematics import (
    differential_kinematics,
    forward_kinematics,
    inverse_kinematics,
    platform_rates,
    reachable,
)
from planner.model.mechanism import TABLE1, Mechanism, WorkingMode
from planner.model.payload import PayloadRange
from planner.paper_motions import EQ30_WAYPOINTS
from planner.planners import reachability
from planner.planners.path_problem import grid_data, uniform_grid
from planner.planners.reachability import stage_bounds, u_bound_rows
from planner.problem import PlanInput, PlanProblem
from planner.start import StartState
from planner.trajectory import Limits
from tests.helpers.workspace import random_workspace_poses

MODES = [WorkingMode(1, 1), WorkingMode(-1, -1), WorkingMode(1, -1), WorkingMode(-1, 1)]
ANGLE_TOL = 1e-13  # [rad]
RATE_TOL = 1e-11  # relative, of J and H


def both(run: Callable[[], Any]) -> tuple[Any, Any]:
    """``run()`` compiled and as numpy (numba's switch set): each its value or its error."""

    def outcome() -> Any:
        try:
            return run()
        except Unreachable as error:
            return error

    compiled = outcome()
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(NO_JIT, "1")
        return compiled, outcome()


def _mechanism(alpha1: float, alpha2: float, beta: float) -> Mechanism | None:
    try:
        return Mechanism(
            alpha1=math.radians(alpha1), alpha2=math.radians(alpha2), beta=math.radians(beta)
        )
    except InvalidInput:  # no home pose: not a mechanism
        return None


mechanisms = st.builds(
    _mechanism, st.floats(30.0, 45.0), st.floats(40.0, 60.0), st.floats(40.0, 60.0)
).filter(lambda mech: mech is not None)
pose_lists = st.lists(
    st.tuples(st.floats(-22.0, 22.0), st.floats(-22.0, 22.0)), min_size=1, max_size=8
).map(lambda p: np.radians(np.array(p)))


@settings(max_examples=150, deadline=None)
@given(pose_lists, mechanisms, st.sampled_from(MODES))
def test_compiled_closures_give_the_numpy_kinematics_or_its_error(
    phi: np.ndarray, mech: Mechanism, mode: WorkingMode
) -> None:
    """Over poses in and out of the workspace (+-22 deg), mechanisms and working modes: the
    same theta, J and H, or the same Unreachable (field, index, message)."""
    compiled, reference = both(lambda: differential_kinematics(phi, mech, mode))
    angles, reference_angles = both(lambda: inverse_kinematics(phi, mech, mode))
    inside, reference_inside = both(lambda: reachable(phi, mech, mode))
    np.testing.assert_array_equal(inside, reference_inside)
    for got, want in ((compiled, reference), (angles, reference_angles)):
        if isinstance(want, Unreachable):
            assert isinstance(got, Unreachable)
            assert (got.field, got.index, got.message) == (want.field, want.index, want.message)
    if isinstance(reference, Unreachable):
        return
    np.testing.assert_allclose(compiled.theta, reference.theta, rtol=0, atol=ANGLE_TOL)
    scale = 1.0 + np.abs(reference.jacobian).max()
    np.testing.assert_allclose(compiled.jacobian, reference.jacobian, atol=RATE_TOL * scale)
    scale = 1.0 + np.abs(reference.hessian).max()
    np.testing.assert_allclose(compiled.hessian, reference.hessian, atol=RATE_TOL * scale)
    if not isinstance(reference_angles, Unreachable):
        np.testing.assert_allclose(angles, reference_angles, rtol=0, atol=ANGLE_TOL)


@pytest.mark.parametrize("mode", MODES)
def test_compiled_closures_over_the_working_mode(mode: WorkingMode) -> None:
    """500 reachable poses of each working mode of Table 1: the same theta, J and H."""
    phi = random_workspace_poses(500, seed=7, mode=mode)
    compiled, reference = both(lambda: differential_kinematics(phi, TABLE1, mode))
    np.testing.assert_allclose(compiled.theta, reference.theta, rtol=0, atol=ANGLE_TOL)
    np.testing.assert_allclose(compiled.jacobian, reference.jacobian, rtol=RATE_TOL, atol=1e-14)
    np.testing.assert_allclose(compiled.hessian, reference.hessian, rtol=RATE_TOL, atol=1e-13)


def test_the_boundary_errors_are_the_numpy_ones() -> None:
    """A pose beyond the forward-kinematic singularity (inverse kinematics refuses it) and one
    without a real root, after reachable ones: named alike by both forms."""
    for phi_deg in ([[0.0, 0.0], [-18.05, -20.04]], [[0.0, 0.0], [3.0, 1.0], [0.0, 45.0]]):
        phi = np.radians(phi_deg)
        for solve in (inverse_kinematics, differential_kinematics):
            compiled, reference = both(lambda solve=solve, phi=phi: solve(phi))
            assert isinstance(reference, Unreachable) and isinstance(compiled, Unreachable)
            assert compiled.index == reference.index == len(phi_deg) - 1
            assert compiled.message == reference.message


actuator_lists = st.lists(
    st.tuples(st.floats(-180.0, 180.0), st.floats(-180.0, 180.0)), min_size=1, max_size=8
).map(lambda t: np.radians(np.array(t)))


@settings(max_examples=150, deadline=None)
@given(actuator_lists, mechanisms)
def test_compiled_forward_kinematics_gives_the_numpy_poses_or_its_error(
    theta: np.ndarray, mech: Mechanism
) -> None:
    """Over actuator angles anywhere on the circle (most without a real closure) and
    mechanisms: the same poses, or the same Unreachable (field, index, message)."""
    compiled, reference = both(lambda: forward_kinematics(theta, mech))
    if isinstance(reference, Unreachable):
        assert isinstance(compiled, Unreachable)
        assert (compiled.field, compiled.index, compiled.message) == (
            reference.field,
            reference.index,
            reference.message,
        )
        return
    np.testing.assert_allclose(compiled, reference, rtol=0, atol=ANGLE_TOL)


def test_compiled_forward_kinematics_over_the_workspace() -> None:
    """500 reachable poses of Table 1: the compiled forward kinematics gives them back, as the
    numpy one does."""
    phi = random_workspace_poses(500, seed=11)
    theta = inverse_kinematics(phi)
    compiled, reference = both(lambda: forward_kinematics(theta))
    np.testing.assert_allclose(compiled, reference, rtol=0, atol=ANGLE_TOL)
    np.testing.assert_allclose(compiled, phi, rtol=0, atol=1e-12)


def _rates(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Rates (n, 2) of order 1 and 10 (velocities and accelerations), seeded."""
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 2)), 10.0 * rng.normal(size=(n, 2))


@pytest.mark.parametrize("mode", MODES)
def test_compiled_platform_rates_are_the_numpy_ones(mode: WorkingMode) -> None:
    phi = random_workspace_poses(300, seed=5, mode=mode)
    state = differential_kinematics(phi, TABLE1, mode)
    theta_dot, theta_ddot = _rates(len(phi), seed=6)
    compiled, reference = both(lambda: platform_rates(state, theta_dot, theta_ddot))
    for got, want in zip(compiled, reference, strict=True):
        np.testing.assert_allclose(got, want, rtol=RATE_TOL, atol=1e-13 * np.abs(want).max())


masses = st.floats(0.5, 40.0)
lengths = st.floats(0.01, 0.5)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.sampled_from(MODEL_NAMES),
    st.booleans(),
    masses,
    lengths,
    st.floats(0.0, 0.2),
)
def test_compiled_motion_terms_are_the_numpy_ones(
    seed: int, model: str, gravity: bool, mass: float, radius: float, cog_height: float
) -> None:
    """Over the workspace, both models, with and without gravity, platforms of any mass, radius
    and height of the centre of gravity: the same actuator rates and torques, to rounding."""
    mech = Mechanism(mass=mass, radius=radius, cog_height=cog_height)
    phi = random_workspace_poses(40, seed=seed % 1000)  # the geometry is Table 1's
    state = differential_kinematics(phi, mech)
    p1, p2 = _rates(len(phi), seed)
    compiled, reference = both(lambda: motion_terms(state, phi, p1, p2, model, mech, gravity))
    for name in ("theta1", "theta2", "inertial", "dynamic", "static", "total"):
        got, want = getattr(compiled, name), getattr(reference, name)
        scale = 1e-13 * (1.0 + np.abs(want).max())
        np.testing.assert_allclose(got, want, rtol=0, atol=scale, err_msg=name)
    if not gravity:
        assert np.all(compiled.static == 0.0)


LIMITS = [
    Limits((2.5, 2.5), (2.0, 2.0)),
    Limits((2.5, 2.5), (2.0, 2.0), acceleration=(20.0, 20.0)),
    Limits((0.6, 0.6), (2.0, 2.0), acceleration=(5.0, 5.0)),  # below the static torque
]


@pytest.mark.parametrize("limits", LIMITS)
@pytest.mark.parametrize("payload", [None, PayloadRange(mass=(0.5, TABLE1.mass))])
@pytest.mark.parametrize("step", [0.02, 0.004])
def test_compiled_stage_bounds_are_the_numpy_ones_bit_for_bit(
    limits: Limits, payload: PayloadRange | None, step: float
) -> None:
    problem = PlanProblem.of(PlanInput(EQ30_WAYPOINTS[:30], limits, payload=payload))
    apath = problem.actuator_paths()[0]
    data = grid_data(apath, uniform_grid(apath.piece, step))
    rows = u_bound_rows(data, limits)
    compiled, reference = both(lambda: stage_bounds(data, limits, rows))
    np.testing.assert_array_equal(compiled, reference)
    if limits.torque[0] < 1.0:  # the static torque is over this limit somewhere: empty stages
        assert (reference[:, 1] < reference[:, 0]).any()


@pytest.mark.parametrize("limits", LIMITS)
@pytest.mark.parametrize("payload", [None, PayloadRange(mass=(0.5, TABLE1.mass))])
def test_compiled_bounds_on_u_are_the_numpy_ones_bit_for_bit(
    limits: Limits, payload: PayloadRange | None
) -> None:
    """``u_bound_rows``' arithmetic (called past its cache, which would share one result)."""
    problem = PlanProblem.of(PlanInput(EQ30_WAYPOINTS[:30], limits, payload=payload))
    apath = problem.actuator_paths()[0]
    data = grid_data(apath, uniform_grid(apath.piece, 0.004))
    compiled, reference = both(lambda: reachability._u_bound_rows(data, limits))
    for got, want in zip(compiled, reference, strict=True):
        np.testing.assert_array_equal(got, want)
    rows = 4 * (1 + (payload is not None) + (limits.acceleration is not None))
    assert reference[0].shape == (len(data.grid) - 1, rows)


@pytest.mark.parametrize("start", [False, True])
def test_compiled_path_values_are_the_numpy_ones_bit_for_bit(start: bool) -> None:
    """A path's phi, phi' and phi'' at every breakpoint, both ends, past them (clipped) and at
    seeded random s; from rest and from a moving start (a spline with more breakpoints)."""
    moving = (0.3, -0.2) if start else (0.0, 0.0)
    theta = inverse_kinematics(np.zeros((1, 2)))[0]
    request = PlanInput(
        EQ30_WAYPOINTS[1:8],
        LIMITS[0],
        start=StartState(tuple(theta), moving, (0.0, 0.0)),
    )
    piece = PlanProblem.of(request).geometry.pieces[0]
    rng = np.random.default_rng(2)
    s = np.concatenate(
        [piece.breaks, [-1.0, piece.length + 1.0], rng.uniform(0, piece.length, 500)]
    )
    compiled, reference = both(lambda: piece.evaluate(s))
    for got, want in zip(compiled, reference, strict=True):
        np.testing.assert_array_equal(got, want)
