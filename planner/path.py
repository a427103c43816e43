"""Geometric paths through platform-orientation waypoints, and their actuator images.

A path ``phi(s)`` [rad] is parameterised by cumulative chord length ``s`` [rad] between the
waypoints (a spline from a moving start: chord length times its lead, ``PathStart``).
``"spline"`` is a C2 cubic spline through all waypoints (natural end conditions; periodic when
the last waypoint repeats the first); ``"linear"`` is straight segments, and the motion stops
at every interior waypoint, so a linear path is planned as one smooth piece per segment.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput, Unreachable
from planner.jit import compiled, jit_enabled
from planner.model.drive import NO_DRIVE, Drive
from planner.model.dynamics import (
    PathTorqueCoefficients,
    motion_terms,
    path_torque_coefficients,
)
from planner.model.kinematics import (
    actuator_path,
    actuator_rates,
    as_poses,
    differential_kinematics,
    inverse_kinematics,
    reachable,
)
from planner.model.mechanism import DEFAULT_WORKING_MODE, Mechanism, WorkingMode
from planner.model.payload import PayloadRange, hull_values
from planner.point_memo import PointMemo
from planner.spline import PiecewiseCubic, cubic_spline

__all__ = [
    "PATH_KINDS",
    "ActuatorPath",
    "Path",
    "PathKind",
    "PathPiece",
    "PathStart",
    "make_path",
    "paths_from",
    "start_paths",
]

FloatArray = NDArray[np.float64]
PathKind = Literal["spline", "linear"]
PATH_KINDS: tuple[PathKind, ...] = ("spline", "linear")

DUPLICATE_TOL = 1e-9  # [rad] consecutive waypoints closer than this are duplicates
DENSE_CHECK_STEP = 1e-3  # [rad] of path length between workspace checks
MIN_CHECKS_PER_SEGMENT = 20  # workspace checks per segment at the least
# A spline from a moving start is parameterised by chord length times a lead in this range
# [-], or gets one more breakpoint, one of these shares of the way to the first waypoint
# (PathStart)
LEAD_RANGE = (1e-3, 1e3)
LEAD_TOL = 1e-9  # [1/rad] a lead whose curvature misses the start's by less meets it
START_BREAK_SHARES = (0.25, 0.5, 0.75)


@dataclass(frozen=True)
class PathStart:
    """Where a path begins when the robot is already moving, matched to second order.

    ``pose`` (2,) [rad]; ``tangent`` (2,), a unit vector: the path's first derivative at its
    start, the direction of the platform's velocity; ``curvature`` (2,) [1/rad], normal to the
    tangent: the normal part of the path's second derivative there (its tangential part ``mu
    tangent`` only shifts the path acceleration). With ``phi_dot = tangent * s_dot`` and
    ``phi_ddot = phi'' s_dot^2 + tangent * s_ddot`` the path reproduces a moving platform's
    velocity and acceleration at ``s_dot = |phi_dot|``, ``s_ddot = tangent . phi_ddot - mu
    s_dot^2`` exactly, so its torque there too: the state a verified plan was in stays within
    the limits on the new path.

    A spline is one through the start pose and the targets, natural at its far end, that
    leaves along ``tangent``, parameterised by chord length scaled by a lead ``lambda``: on the
    chord knots its first derivative at the start is ``lambda tangent``, and lambda is a root
    of the quadratic that makes the normal part of its second derivative ``curvature`` (the
    spline is linear in its end derivative). A larger lead carries the path further along the
    platform's velocity before it bends to the targets. The rest of a spline the platform came
    along through these targets has the same form (clamped, natural, no breakpoint but the
    waypoints), only its first interval is what was left of its own, not the chord from the
    start. After the roots in LEAD_RANGE (nearest 1 first: 1 itself where the start is straight
    and the targets in line) come the splines that get the two conditions from one extra
    breakpoint, at each of START_BREAK_SHARES of the way to the first waypoint, placed (a 2 x 2
    linear solve: the spline is linear in its points) where the second derivative comes out as
    ``curvature``, the first clamped to ``tangent``. A linear path's first piece is the cubic
    with both conditions at its start. Last comes the spline (the cubic) clamped to ``tangent``
    alone, for a start whose curvature every other path bends out of the workspace with (a
    start at low speed with a large normal acceleration): it keeps the start's velocity, not
    its normal acceleration (the spline's start is free, the cubic's straight), so a path
    method's first sample has the path's. ``make_path``
    builds the first of them inside the workspace, ``start_paths`` lists them all (a path
    method tries the next where it cannot take the start on one). At rest (no tangent), the
    path's start is natural.
    """

    pose: FloatArray
    tangent: FloatArray | None = None
    curvature: FloatArray | None = None

    @staticmethod
    def moving(phi: FloatArray, phi_dot: FloatArray, phi_ddot: FloatArray) -> PathStart:
        """The start of a platform at phi with rates phi_dot, phi_ddot (each (2,))."""
        speed = float(np.linalg.norm(phi_dot))
        if speed == 0.0:
            return PathStart(np.asarray(phi, dtype=float))
        tangent = np.asarray(phi_dot, dtype=float) / speed
        normal = phi_ddot - float(tangent @ phi_ddot) * tangent
        return PathStart(np.asarray(phi, dtype=float), tangent, normal / speed**2)


@dataclass(frozen=True)
class PathPiece:
    """One smooth piece of a path, on ``0 <= s <= length`` [rad].

    ``knots``: s of the waypoints it passes (first 0, last ``length``), shape (K,);
    ``first_waypoint``: index, in the user's list, of the waypoint at ``s = 0`` (-1: the start
    pose before them).
    """

    spline: PiecewiseCubic  # a cubic: 4 coefficients per interval, (4, intervals, 2)
    knots: FloatArray
    first_waypoint: int

    @property
    def length(self) -> float:
        """Path length [rad]."""
        return float(self.knots[-1])

    @property
    def breaks(self) -> FloatArray:
        """s [rad] of every breakpoint of the spline (K',): its waypoints' knots and, on a
        spline from a moving start with an extra breakpoint (PathStart), that one too. The
        third derivative jumps at each."""
        return self.spline.x

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """phi(s) [rad], phi'(s) [-], phi''(s) [1/rad], each (N, 2), for s (N,)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        # the cubic of each s's interval by Horner's rule, its interval found once for all three
        # (three spline calls cost three searches; the spline is C2, so at a breakpoint either
        # interval gives the same values)
        breaks, c = self.spline.x, self.spline.c  # (K,), (4, K - 1, 2)
        if jit_enabled():  # the same arithmetic, one s at a time
            return _horner(breaks, c, s)
        i = np.clip(np.searchsorted(breaks, s, side="right") - 1, 0, len(breaks) - 2)
        h = (s - breaks[i])[:, None]
        c3, c2, c1, c0 = c[0, i], c[1, i], c[2, i], c[3, i]
        return (
            ((c3 * h + c2) * h + c1) * h + c0,
            (3.0 * c3 * h + 2.0 * c2) * h + c1,
            6.0 * c3 * h + 2.0 * c2,
        )


@compiled
def _horner(
    breaks: FloatArray, c: FloatArray, s: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``PathPiece.evaluate``'s values at s (N,) in [0, length], one s at a time, compiled: the
    interval search and Horner's rule in the same order, so the same values."""
    n, dims, last = s.shape[0], c.shape[2], breaks.shape[0] - 2
    value, first, second = np.empty((n, dims)), np.empty((n, dims)), np.empty((n, dims))
    for k in range(n):
        i = int(np.searchsorted(breaks, s[k], side="right")) - 1
        i = min(max(i, 0), last)
        h = s[k] - breaks[i]
        for d in range(dims):
            c3, c2, c1, c0 = c[0, i, d], c[1, i, d], c[2, i, d], c[3, i, d]
            value[k, d] = ((c3 * h + c2) * h + c1) * h + c0
            first[k, d] = (3.0 * c3 * h + 2.0 * c2) * h + c1
            second[k, d] = 6.0 * c3 * h + 2.0 * c2
    return value, first, second


@dataclass(frozen=True)
class Path:
    """A validated path through ``waypoints`` (K, 2) [rad], as one or more smooth pieces."""

    waypoints: FloatArray
    kind: PathKind
    pieces: tuple[PathPiece, ...]


def make_path(
    waypoints: object,
    kind: str = "spline",
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    check_workspace: bool = True,
    start: PathStart | None = None,
) -> Path:
    """Build and validate the path of ``kind`` through ``waypoints`` (K, 2) [rad].

    ``start``: a pose before the waypoints where the path begins, with the direction and
    curvature it leaves in (a moving robot's: ``PathStart``; the preferred of ``start_paths``);
    otherwise the ends are natural. Rejects fewer than 2 poses, non-finite values, waypoints
    outside the workspace, consecutive duplicates, and (with ``check_workspace``) a path that
    leaves the workspace between waypoints (checked every DENSE_CHECK_STEP of length), naming
    the segment and the index in ``waypoints`` (segment k ends at waypoint k; with a start,
    segment 0 leaves it). A method that does not follow the path (ruckig) checks its own
    motion instead.
    """
    return next(paths_from(waypoints, kind, mech, mode, check_workspace, start))


def start_paths(
    waypoints: object,
    kind: str = "spline",
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    check_workspace: bool = True,
    start: PathStart | None = None,
) -> list[Path]:
    """Every path ``make_path`` may build (one, but from a moving start along a spline each
    that leaves it as ``PathStart`` says, preferred first), those inside the workspace with
    ``check_workspace``; raises as ``make_path`` does, the preferred path's Unreachable where
    none is inside."""
    return list(paths_from(waypoints, kind, mech, mode, check_workspace, start))


def paths_from(
    waypoints: object,
    kind: str = "spline",
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    check_workspace: bool = True,
    start: PathStart | None = None,
) -> Iterator[Path]:
    """``start_paths`` one at a time, each built and checked when it is asked for: a plan
    that takes the preferred path (``make_path``) builds and checks no other. The input is
    validated at the first."""
    candidates = _candidates(waypoints, kind, mech, mode, start)
    first_error, found = None, False
    for path in candidates:
        if check_workspace:
            try:
                _check_inside_workspace(path, mech, mode)
            except Unreachable as error:
                first_error = first_error or error
                continue
        found = True
        yield path
    if not found:
        assert first_error is not None
        raise first_error


def _candidates(
    waypoints: object, kind: str, mech: Mechanism, mode: WorkingMode, start: PathStart | None
) -> Iterator[Path]:
    """The paths of ``start_paths``, unchecked against the workspace, the input validated
    first."""
    if kind not in PATH_KINDS:
        raise InvalidInput(
            f"unknown path {kind!r}: choose one of {', '.join(PATH_KINDS)}", field="path"
        )
    targets = as_poses(waypoints, "waypoints")
    inverse_kinematics(targets, mech, mode, field="waypoints")
    offset = 0 if start is None else 1  # poses before waypoints[0]
    points = targets if start is None else np.concatenate([start.pose.reshape(1, 2), targets])
    if len(points) < 2:
        raise InvalidInput(
            f"a path needs at least 2 waypoints, the first where the motion starts, got "
            f"{len(points)}: give a second one, or a start state (then one target is enough)",
            field="waypoints",
        )
    chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
    _reject_duplicates(points, chords, offset)
    moving = start is not None and start.tangent is not None
    if kind == "spline":
        knots = np.concatenate([[0.0], np.cumsum(chords)])
        closed = len(points) > 2 and np.linalg.norm(points[-1] - points[0]) < DUPLICATE_TOL
        if closed:
            points = points.copy()
            points[-1] = points[0]
        if moving:
            assert start is not None
            return (
                Path(points, "spline", (PathPiece(curve, at, -offset),))
                for curve, at in _splines_leaving(knots, points, start)
            )
        curve = cubic_spline(knots, points, "periodic" if closed else "natural")
        return iter([Path(points, "spline", (PathPiece(curve, knots, -offset),))])
    rest = tuple(
        PathPiece(
            cubic_spline([0.0, chords[i]], points[i : i + 2], "natural"),
            np.array([0.0, chords[i]]),
            i - offset,
        )
        for i in range(len(chords))
    )
    if not moving or start is None:
        return iter([Path(waypoints=points, kind="linear", pieces=rest)])
    firsts = (_cubic_leaving(chords[0], points[0], points[1], start, b) for b in (True, False))
    return (
        Path(points, "linear", (PathPiece(first, rest[0].knots, -offset), *rest[1:]))
        for first in firsts
    )


def _splines_leaving(
    knots: FloatArray, points: FloatArray, start: PathStart
) -> Iterator[tuple[PiecewiseCubic, FloatArray]]:
    """The splines through ``points`` (K, 2) that leave with ``start``'s tangent and curvature,
    each with the knots [rad] of ``points`` on it, preferred first (PathStart): on the chord
    ``knots`` (K,) scaled by each lead in LEAD_RANGE, nearest 1 first; then with an extra
    breakpoint at each of START_BREAK_SHARES."""
    assert start.tangent is not None
    ends = ((1, start.tangent), (2, np.zeros(2)))
    for lead in _leads(knots, points, start):
        yield cubic_spline(knots * lead, points, ends), knots * lead
    for share in START_BREAK_SHARES:
        yield _spline_with_break(knots, points, start, share), knots
    yield cubic_spline(knots, points, ends), knots


def _leads(knots: FloatArray, points: FloatArray, start: PathStart) -> list[float]:
    """The leads lambda in LEAD_RANGE, nearest 1 (by ratio) first, at which the spline through
    ``points`` on ``knots``, leaving with first derivative ``lambda tangent`` and natural at its
    far end, has a second derivative at 0 whose normal part is ``start.curvature``. That normal
    part is ``p + q lambda`` (the spline is linear in its end derivative), the curvature's
    ``k lambda^2``: a quadratic."""
    assert start.tangent is not None and start.curvature is not None
    tangent = start.tangent
    normal = np.array([-tangent[1], tangent[0]])

    def bend(lead: float) -> float:
        ends = ((1, lead * tangent), (2, np.zeros(2)))
        return float(cubic_spline(knots, points, ends)(0.0, 2) @ normal)

    p = bend(0.0)
    q = bend(1.0) - p
    k = float(start.curvature @ normal)
    # nearly straight (the targets in line with the tangent, no curvature): every lead meets
    # the curvature to rounding, and the roots are noise; 1 is the chord-length spline
    if abs(k - q - p) <= LEAD_TOL * (1.0 + abs(k)):
        return [1.0]
    roots = np.roots([k, -q, -p]) if k != 0.0 else np.roots([-q, -p])
    leads = [
        float(r.real)
        for r in np.atleast_1d(roots)
        if abs(r.imag) <= 1e-12 * abs(r) and LEAD_RANGE[0] <= r.real <= LEAD_RANGE[1]
    ]
    return sorted(leads, key=lambda lead: abs(np.log(lead)))


def _spline_with_break(
    knots: FloatArray, points: FloatArray, start: PathStart, share: float
) -> PiecewiseCubic:
    """The C2 cubic spline through ``points`` (K, 2) at ``knots`` (K,) whose first and second
    derivatives at s = 0 are ``start.tangent`` and ``start.curvature``, from an extra
    breakpoint ``share`` of the way to the first waypoint (PathStart)."""
    assert start.tangent is not None and start.curvature is not None
    h = share * knots[1]
    breaks = np.concatenate([[0.0, h], knots[1:]])

    ends = ((1, start.tangent), (2, np.zeros(2)))

    def through(extra: FloatArray) -> PiecewiseCubic:
        rows = np.vstack([points[:1], extra[None], points[1:]])
        return cubic_spline(breaks, rows, ends)

    guess = points[0] + start.tangent * h + 0.5 * start.curvature * h**2
    base = through(guess)(0.0, 2)
    # the second derivative at 0 is affine in the extra point: its 2 x 2 map, column by column
    columns = [through(guess + h * e)(0.0, 2) - base for e in np.eye(2)]
    shift = np.linalg.solve(np.stack(columns, axis=1), start.curvature - base) * h
    return through(guess + shift)


def _cubic_leaving(
    length: float, p0: FloatArray, p1: FloatArray, start: PathStart, bent: bool = True
) -> PiecewiseCubic:
    """The cubic from p0 (s = 0) to p1 (s = ``length``) with the start's first and (``bent``)
    second derivatives at s = 0, else a second derivative of 0 there."""
    assert start.tangent is not None and start.curvature is not None
    c1, c2 = start.tangent, 0.5 * start.curvature if bent else np.zeros(2)
    c3 = (p1 - p0 - c1 * length - c2 * length**2) / length**3
    return PiecewiseCubic(np.stack([c3, c2, c1, p0])[:, None, :], np.array([0.0, length]))


def _reject_duplicates(points: FloatArray, chords: FloatArray, offset: int) -> None:
    """InvalidInput naming the first pose of ``points`` that repeats the one before it."""
    duplicate = np.flatnonzero(chords < DUPLICATE_TOL)
    if not duplicate.size:
        return
    i = int(duplicate[0])
    pose = f"({np.degrees(points[i, 0]):.6g}, {np.degrees(points[i, 1]):.6g}) deg"
    if i < offset:
        raise InvalidInput(
            f"waypoints[0] is the start pose {pose}: list only the targets still to reach",
            field="waypoints",
            index=0,
        )
    raise InvalidInput(
        f"waypoints {i - offset} and {i + 1 - offset} are the same pose {pose}: remove the "
        "duplicate",
        field="waypoints",
        index=i + 1 - offset,
    )


def _check_inside_workspace(path: Path, mech: Mechanism, mode: WorkingMode) -> None:
    """Raise Unreachable, naming the first segment that leaves the workspace: every segment is
    sampled every DENSE_CHECK_STEP of length (at least MIN_CHECKS_PER_SEGMENT times), all
    segments of a piece in one vectorised reachability check."""
    for piece in path.pieces:
        starts, ends = piece.knots[:-1], piece.knots[1:]
        counts = np.maximum(
            MIN_CHECKS_PER_SEGMENT, np.ceil((ends - starts) / DENSE_CHECK_STEP).astype(int)
        )
        segment_of = np.repeat(np.arange(len(starts)), counts + 1)
        first = np.concatenate([[0], np.cumsum(counts + 1)[:-1]])
        fraction = (np.arange(len(segment_of)) - first[segment_of]) / counts[segment_of]
        s = starts[segment_of] + fraction * (ends - starts)[segment_of]
        phi, _, _ = piece.evaluate(s)
        inside = reachable(phi, mech, mode)
        if inside.all():
            continue
        j = int(np.flatnonzero(~inside)[0])
        segment = piece.first_waypoint + int(segment_of[j])
        try:
            inverse_kinematics(phi[j : j + 1], mech, mode, field="path")
            why = ""
        except Unreachable as error:
            why = ": " + error.message.split("unreachable: ", 1)[-1]
        which = (
            "the path from the start to waypoint 0"
            if segment < 0
            else f"path segment {segment} (waypoints {segment} to {segment + 1})"
        )
        raise Unreachable(
            f"{which} leaves the workspace at phi = ({np.degrees(phi[j, 0]):.4g}, "
            f"{np.degrees(phi[j, 1]):.4g}) deg{why}",
            field="waypoints",
            index=max(segment, 0),
        )


@dataclass(frozen=True)
class ActuatorPath:
    """A path piece seen from the actuators: what the path planners need on a grid.

    Every method takes s (N,) [rad] and returns arrays of shape (N, 2). ``coefficients`` and
    ``box_coefficients`` compute each point once (``planner.point_memo``): the path methods ask
    for them on many grids that share most points.
    """

    piece: PathPiece
    mech: Mechanism
    mode: WorkingMode
    model: str
    gravity: bool = True
    drive: Drive = NO_DRIVE
    payload: PayloadRange | None = None  # ranges of the mechanism's, whose upper corner is mech
    _coefficients: PointMemo = field(
        default_factory=PointMemo, init=False, compare=False, repr=False
    )
    _box: PointMemo = field(default_factory=PointMemo, init=False, compare=False, repr=False)
    # what the path methods derive from a whole grid, by the grid's bytes
    # (``planner.planners.path_problem.grid_data``): a grid solved again is not evaluated again
    grids: dict[bytes, Any] = field(default_factory=dict, init=False, compare=False, repr=False)

    def actuators(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """theta(s) [rad], theta'(s) [-], theta''(s) [1/rad]."""
        return actuator_path(*self.piece.evaluate(s), self.mech, self.mode)

    def torque_coefficients(self, s: FloatArray) -> PathTorqueCoefficients:
        """The mechanism's ``tau = A s_ddot + B s_dot^2 + C`` [N m] along the piece (C: the
        static torque), without the drive's terms."""
        return path_torque_coefficients(
            *self.piece.evaluate(s), self.model, self.mech, self.mode, self.gravity
        )

    def coefficients(
        self, s: FloatArray
    ) -> tuple[PathTorqueCoefficients, FloatArray, FloatArray, FloatArray]:
        """The actuators' torque coefficients, theta'(s), theta''(s) and the viscous
        coefficient D (N, 2) [N m s/rad], from one evaluation of the path and its kinematics:
        ``tau = A s_ddot + B s_dot^2 + C + D s_dot`` for s_dot > 0.

        The drive's inertia I adds ``I theta'`` to A and ``I theta''`` to B, its Coulomb
        friction ``coulomb sign(theta')`` to C (the sign of theta_dot on a forward path), its
        viscous friction ``viscous theta' s_dot``, which is D.
        """
        rows = self._coefficients(s, self._coefficient_rows)  # (N, 12)
        a, b, c, dtheta, ddtheta, d = (rows[:, k : k + 2] for k in range(0, 12, 2))
        return PathTorqueCoefficients(a=a, b=b, c=c), dtheta, ddtheta, d

    def _coefficient_rows(self, s: FloatArray) -> FloatArray:
        """``coefficients`` as one array (N, 12): A, B, C, theta', theta'', D."""
        phi, dphi, ddphi = self.piece.evaluate(s)
        state = differential_kinematics(phi, self.mech, self.mode, field="path")
        terms = motion_terms(state, phi, dphi, ddphi, self.model, self.mech, self.gravity)
        dtheta, ddtheta = terms.theta1, terms.theta2
        coeff = PathTorqueCoefficients(a=terms.inertial, b=terms.dynamic, c=terms.static)
        inertia, viscous, coulomb = self.drive.as_arrays()
        if not self.drive.is_zero:
            coeff = PathTorqueCoefficients(
                a=coeff.a + inertia * dtheta,
                b=coeff.b + inertia * ddtheta,
                c=coeff.c + coulomb * np.sign(dtheta),
            )
        return np.hstack([coeff.a, coeff.b, coeff.c, dtheta, ddtheta, viscous * dtheta])

    def box_coefficients(self, s: FloatArray) -> PathTorqueCoefficients | None:
        """With a payload range, torque coefficients (N, 2 P) [N m], P sets of both actuators'
        (column 2 p + i: actuator i), such that a torque limit kept by each set (and by
        ``coefficients``', the box's upper corner) is kept over the whole box
        (``planner.model.payload.hull_values``); the drive's terms included. None without.
        """
        if self.payload is None or self.payload.is_empty:
            return None
        rows = self._box(s, self._box_rows)  # (N, 3 (2 P))
        a, b, c = np.split(rows, 3, axis=1)
        return PathTorqueCoefficients(a=a, b=b, c=c)

    def _box_rows(self, s: FloatArray) -> FloatArray:
        """``box_coefficients`` as one array (N, 3 (2 P)): A, B, C."""
        assert self.payload is not None
        phi, dphi, ddphi = self.piece.evaluate(s)
        state = differential_kinematics(phi, self.mech, self.mode, field="path")
        dtheta, ddtheta = actuator_rates(state, dphi, ddphi)
        inertia, _, coulomb = self.drive.as_arrays()
        drive = np.stack([inertia * dtheta, inertia * ddtheta, coulomb * np.sign(dtheta)])

        def stacked(mech: Mechanism) -> FloatArray:
            coeff = path_torque_coefficients(
                phi, dphi, ddphi, self.model, mech, self.mode, self.gravity, state
            )
            return np.stack([coeff.a, coeff.b, coeff.c]) + drive

        hull = np.concatenate(hull_values(stacked, self.mech, self.payload), axis=-1)
        return np.hstack([hull[0], hull[1], hull[2]])
