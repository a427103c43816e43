"""Paths through waypoints: interpolation, parameterisation, validation."""

from __future__ import annotations

import numpy as np
import pytest

from planner import InvalidInput, Unreachable, inverse_kinematics
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.path import ActuatorPath, make_path


def test_spline_interpolates_by_chord_length_and_is_c2() -> None:
    waypoints = np.radians([[0, 0], [8, 4], [12, -6], [2, -12], [-8, -4], [-5, 8]])
    piece = make_path(waypoints).pieces[0]
    chords = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    np.testing.assert_allclose(piece.knots, np.concatenate([[0], np.cumsum(chords)]), rtol=1e-15)
    phi, _, _ = piece.evaluate(piece.knots)
    np.testing.assert_allclose(phi, waypoints, atol=1e-15)
    eps = 1e-9
    for s in piece.knots[1:-1]:
        left, right = piece.evaluate(np.array([s - eps])), piece.evaluate(np.array([s + eps]))
        for order in range(3):
            np.testing.assert_allclose(left[order], right[order], atol=1e-6)
    _, _, ends = piece.evaluate(piece.knots[[0, -1]])
    np.testing.assert_allclose(ends, 0.0, atol=1e-12)  # natural end conditions


def test_closed_waypoint_list_gives_a_periodic_spline() -> None:
    piece = make_path(EQ30_WAYPOINTS).pieces[0]
    start, end = piece.evaluate(np.array([0.0])), piece.evaluate(np.array([piece.length]))
    for order in range(3):
        np.testing.assert_allclose(start[order], end[order], atol=1e-12)
    # through waypoints every 5 deg, the spline is the circle to within its 4th-order error
    s = np.linspace(0, piece.length, 2001)
    radius = np.linalg.norm(piece.evaluate(s)[0], axis=1)
    assert np.abs(radius - np.radians(10.0)).max() < 1e-7


def test_linear_path_is_one_straight_unit_speed_piece_per_segment() -> None:
    waypoints = np.radians([[0, 0], [10, 0], [10, 10], [0, 5]])
    path = make_path(waypoints, "linear")
    assert len(path.pieces) == 3
    for k, piece in enumerate(path.pieces):
        assert piece.first_waypoint == k
        s = np.linspace(0, piece.length, 7)
        phi, dphi, ddphi = piece.evaluate(s)
        np.testing.assert_allclose(phi[[0, -1]], waypoints[k : k + 2], atol=1e-15)
        np.testing.assert_allclose(np.linalg.norm(dphi, axis=1), 1.0, rtol=1e-12)
        np.testing.assert_allclose(ddphi, 0.0, atol=1e-12)


def test_actuator_path_derivatives_match_finite_differences() -> None:
    path = make_path(EQ29_WAYPOINTS)
    apath = ActuatorPath(path.pieces[0], TABLE1, DEFAULT_WORKING_MODE, "rigid_body")
    s = np.linspace(0.01, path.pieces[0].length - 0.01, 9)
    h = 1e-6
    theta, dtheta, _ = apath.actuators(s)
    fd = (
        inverse_kinematics(path.pieces[0].evaluate(s + h)[0])
        - inverse_kinematics(path.pieces[0].evaluate(s - h)[0])
    ) / (2 * h)
    np.testing.assert_allclose(dtheta, fd, atol=1e-8)
    np.testing.assert_allclose(theta, inverse_kinematics(path.pieces[0].evaluate(s)[0]))


@pytest.mark.parametrize(
    ("waypoints_deg", "error", "index", "words"),
    [
        ([[0, 0]], InvalidInput, None, "at least 2 waypoints"),
        ([[0, 0], [np.nan, 1]], InvalidInput, 1, "not finite"),
        ([[0, 0], [5, 5], [5, 5]], InvalidInput, 2, "waypoints 1 and 2 are the same pose"),
        ([[0, 0], [5, 5], [40, 0]], Unreachable, 2, "waypoints[2]"),
        ([[4, 9], [2, 17], [13, -20]], Unreachable, 1, "path segment 1 (waypoints 1 to 2)"),
    ],
)
def test_bad_waypoints_are_rejected_with_their_index(
    waypoints_deg: list[list[float]], error: type[Exception], index: int | None, words: str
) -> None:
    with pytest.raises(error) as caught:
        make_path(np.radians(waypoints_deg))
    assert caught.value.index == index
    assert caught.value.field == "waypoints"
    assert words in str(caught.value)


def test_unknown_path_kind() -> None:
    with pytest.raises(InvalidInput, match="spline, linear"):
        make_path(EQ29_WAYPOINTS, "bezier")


@pytest.mark.parametrize("kind", ["spline", "linear"])
def test_piece_evaluation_equals_the_splines_own(kind: str) -> None:
    # evaluate's one interval search and Horner's rule against scipy's three calls, at random
    # path positions and exactly at every breakpoint (either neighbouring cubic there: C2)
    rng = np.random.default_rng(5)
    for piece in make_path(EQ30_WAYPOINTS[::6], kind).pieces:
        s = np.concatenate([rng.uniform(0.0, piece.length, 500), piece.spline.x])
        for order, value in enumerate(piece.evaluate(s)):
            np.testing.assert_allclose(value, piece.spline(s, order), rtol=0, atol=1e-12)
