"""The path-following problem shared by the ``toppra`` and ``socp`` planners.

Along a path piece the motion is fixed up to its timing. With ``x = s_dot^2`` and
``u = s_ddot``, every limit is linear in (u, x) at a path position:
``tau = A u + B x + C``, ``theta_dot^2 = theta'^2 x``, ``theta_ddot = theta' u + theta'' x``.
Both planners impose them at both ends of each grid interval with that interval's constant u
(toppra's "interpolation" discretisation), and the trajectory they return is then verified
densely; where a limit is exceeded between gridpoints the limits are tightened by the excess and
the problem is solved again (``problem.solve_verified``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import Infeasible
from planner.model.dynamics import (
    PathTorqueCoefficients,
    actuator_forces,
    dynamics_model,
    generalized_forces,
)
from planner.model.kinematics import differential_kinematics
from planner.path import ActuatorPath, PathPiece
from planner.path_timing import PathTiming
from planner.problem import PlanProblem
from planner.torque_speed import FIELD as TORQUE_SPEED
from planner.trajectory import Limits, MotionSequence, Trajectory

__all__ = [
    "GRID_STEP",
    "GridData",
    "assemble",
    "check_rest_points",
    "grid_data",
    "slowed_uniformly",
    "static_torque_excess",
    "stretched_to",
    "subdivided",
    "timings_of",
    "uniform_grid",
]

FloatArray = NDArray[np.float64]

VISCOUS_SHARE = 0.5  # of the room under a torque limit that the viscous bound may take
GRID_STEP = 0.02  # [rad] default path length per grid interval before refinement
# [-] the envelope's tangent of sqrt(x) is taken at x0 >= this^2 times the fastest x (max_x):
# at rest (x = 0) a tangent at 0 would be vertical
TANGENT_FLOOR = 1e-3
MIN_INTERVALS = 8  # grid intervals per path piece at the least


@dataclass(frozen=True)
class GridData:
    """The limits' coefficients on a grid of N + 1 path positions; arrays (N + 1, 2).

    ``tau = a u + b x + c + d sqrt(x)``, ``theta_dot = dtheta sqrt(x)``,
    ``theta_ddot = dtheta u + ddtheta x``; d is the drive's viscous friction (0 without).
    ``tangent`` (N + 1,) [rad^2/s^2]: the x at which ``envelope_rows`` linearise sqrt(x)
    (None: at the fastest x the velocity limits allow, ``max_x``). ``reversing`` (N + 1, 2)
    [N m]: the drive's Coulomb term ``coulomb sign(theta')`` (in c) at the gridpoints beside a
    reversal of theta', 0 elsewhere (None: no reversal, or no Coulomb friction).
    """

    grid: FloatArray
    a: FloatArray
    b: FloatArray
    c: FloatArray
    dtheta: FloatArray
    ddtheta: FloatArray
    d: FloatArray | None = None  # None: no viscous term
    tangent: FloatArray | None = None
    reversing: FloatArray | None = None
    # with a payload range: the coefficients (a, b, c) (N + 1, 2 P) of P more sets of both
    # actuators' torques that keep a limit over the whole box (``ActuatorPath.box_coefficients``)
    box: PathTorqueCoefficients | None = None
    # what ``planner.planners.reachability`` derives from these rows, by what it depends on
    # (the limits, the end speed): computed once per grid and limits
    # (not copied by ``dataclasses.replace``: a GridData with another tangent has other rows)
    derived: dict[Any, Any] = field(default_factory=dict, init=False, compare=False, repr=False)

    def envelope_rows(
        self, limits: Limits
    ) -> tuple[NDArray[np.intp], FloatArray, FloatArray, FloatArray] | None:
        """The torque-speed envelope as rows linear in (u, x), None without one:
        ``|a[:, i] u + (b[:, i] + slope) x + c[:, i] + offset| <= bound``, with actuator i
        of each row (R,) and offset, slope, bound (N + 1, R) [N m], [N m s^2/rad^2], [N m].

        The envelope is ``|tau| + b_k |dtheta| sqrt(x) <= a_k`` per segment k
        (``TorqueSpeed.lines``). sqrt is concave, so its tangent at x0 = ``tangent``,
        ``sqrt(x0) / 2 + x / (2 sqrt(x0))``, lies above it: with it the row is linear and
        implies the exact one (exact at x = x0). Each row is kept as two symmetric rows, one
        per sign of tau, whose other side the torque rows (``torque_rows``) already imply:
        ``-B <= tau' + e x <= A'`` and ``-A' <= tau' - e x <= B``, tau' the torque with the
        viscous term's midpoint and without a reversal's Coulomb term (both their sizes taken
        off A', as the torque rows take them off the limit), B the torque rows' bound."""
        if limits.torque_speed is None:
            return None
        offset, bound = self.torque_rows(limits)
        torque = np.asarray(limits.torque, dtype=float)  # the torque rows' own margin: below
        line_a, line_b = limits.torque_speed.lines()  # (K, 2)
        max_x = self.max_x(limits)
        fastest = np.where(np.isfinite(max_x), max_x, 1.0)
        x0 = fastest if self.tangent is None else np.minimum(self.tangent, fastest)
        s0 = np.sqrt(np.maximum(x0, TANGENT_FLOOR**2 * fastest))[:, None]  # (N + 1, 1)
        speed = np.abs(self.dtheta)  # (N + 1, 2): |theta_dot| per unit of s_dot
        acts, offsets, slopes, bounds = [], [], [], []
        for k in range(len(line_a)):
            e = line_b[k] * speed / (2.0 * s0)
            room = line_a[k] - (torque - bound) - line_b[k] * speed * s0 / 2.0  # A'
            middle, half = 0.5 * (room - bound), 0.5 * (room + bound)
            for sign in (1.0, -1.0):
                acts.append(np.arange(2))
                offsets.append(offset - sign * middle)
                slopes.append(sign * e)
                bounds.append(half)
        return (
            np.concatenate(acts),
            np.hstack(offsets),
            np.hstack(slopes),
            np.hstack(bounds),
        )

    def torque_rows(self, limits: Limits) -> tuple[FloatArray, FloatArray]:
        """The torque limits as rows linear in (u, x): ``|a u + b x + c + offset| <= bound``,
        offset and bound (N + 1, 2) [N m], which imply ``|tau| <= limits.torque``.

        The viscous term ``d s_dot`` is not linear in (u, x), but its sign is d's (s_dot >= 0)
        and its size at most ``|d| s_dot_max``, s_dot_max = sqrt(``max_x``), the path speed
        allowed at the gridpoint: the term lies in [0, d s_dot_max] (or [d s_dot_max, 0]),
        which the rows keep conservatively by centring on its midpoint (the offset) and
        shrinking the bound by half its width; at rest the bound keeps room for the static
        torque (``max_x``).

        Where an actuator reverses between two gridpoints (theta' changes sign), its Coulomb
        term ``coulomb sign(theta')`` jumps by twice its size between them, and each
        gridpoint's row sees only its own sign: there (``reversing``) the rows keep
        ``|tau without it| + coulomb <= limit``, either sign. Exact (offset 0, bound the limit)
        without viscous friction and reversals.
        """
        bound = np.broadcast_to(np.asarray(limits.torque, dtype=float), self.a.shape)
        offset = np.zeros_like(self.a)
        if self.d is not None and np.any(self.d):
            with np.errstate(over="ignore", invalid="ignore"):
                root = np.sqrt(self.max_x(limits))[:, None]
                offset = np.where(self.d == 0.0, 0.0, 0.5 * self.d * root)
            bound = bound - np.abs(offset)
        if self.reversing is not None:
            offset, bound = offset - self.reversing, bound - np.abs(self.reversing)
        return offset, bound

    def box_rows(
        self, limits: Limits
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None:
        """The payload box's torque rows ``|a u + b x + c| <= bound``: a, b, c, bound, each
        (N + 1, 2 P), the drive's viscous term kept as ``torque_rows`` keeps it; None without
        a payload range."""
        if self.box is None:
            return None
        sets = self.box.a.shape[1] // 2
        offset, bound = (np.tile(v, (1, sets)) for v in self.torque_rows(limits))
        return self.box.a, self.box.b, self.box.c + offset, bound

    def max_x(self, limits: Limits) -> FloatArray:
        """Largest x [rad^2/s^2] allowed at each gridpoint, (N + 1,): what the velocity limits
        allow and, with viscous friction, the speed at which the viscous torque alone would
        take VISCOUS_SHARE of the room the static torque c leaves under the torque limit
        (``|d| s_dot <= VISCOUS_SHARE (limit - |c|)``, where there is room): the bound
        ``torque_rows`` uses for the viscous term, imposed so that its rows stay conservative,
        and the rest of the room left to accelerate from rest."""
        with np.errstate(divide="ignore", over="ignore"):  # theta' ~ 0: no bound (inf)
            bound = (np.asarray(limits.velocity) / np.abs(self.dtheta)) ** 2
            if self.d is not None:  # under the envelope's stall torque, where it is lower
                static = np.abs(self.c)
                if self.box is not None:  # the largest static torque over the box
                    sets = np.abs(self.box.c).reshape(len(self.c), -1, 2).max(axis=1)
                    static = np.maximum(static, sets)
                room = VISCOUS_SHARE * (np.asarray(limits.stall_torque) - static)
                viscous = np.where(
                    (room > 0.0) & (self.d != 0.0), (room / np.abs(self.d)) ** 2, np.inf
                )
                bound = np.minimum(bound, viscous)
        return bound.min(axis=1)


def uniform_grid(piece: PathPiece, step: float) -> FloatArray:
    """Gridpoints 0 .. length [rad]: every breakpoint of the piece's spline (its waypoints, and
    a moving start's extra breakpoint), and each stretch between two cut into equal intervals
    of at most ``step``; at least MIN_INTERVALS in all.

    The breakpoints must be gridpoints: there the spline's third derivative jumps, so the
    torque and the acceleration have a kink that a constraint imposed only on either side
    would cut off. (Measured on a re-plan whose path had the extra breakpoint between two
    gridpoints: the actuators' acceleration 14% over its limit mid-interval, and no tightening
    that kept the start's speed.)
    """
    breaks = piece.breaks
    lengths = np.diff(breaks)
    step = min(step, piece.length / MIN_INTERVALS)
    counts = np.maximum(1, np.ceil(lengths / step * (1.0 - 1e-12)).astype(int))
    return np.append(subdivided(breaks, counts)[:-1], piece.length)


def subdivided(points: FloatArray, parts: NDArray[np.intp]) -> FloatArray:
    """Sorted ``points`` (M + 1,) [rad] with interval i cut into ``parts[i]`` (M,), at least 1,
    equal intervals; every one of ``points`` kept exactly."""
    interval = np.repeat(np.arange(len(parts)), parts)
    k = np.arange(len(interval)) - np.repeat(np.cumsum(parts) - parts, parts)
    inner = points[interval] + k / parts[interval] * np.diff(points)[interval]
    return np.append(inner, points[-1])


def grid_data(actuator_path: ActuatorPath, grid: FloatArray) -> GridData:
    """Evaluate every coefficient at once on ``grid`` (N + 1,) [rad]; a grid of the path seen
    before gets the same GridData (``ActuatorPath.grids``), and with it the rows and sets the
    passes derived from it (``GridData.derived``)."""
    key = np.asarray(grid, dtype=float).tobytes()
    known = actuator_path.grids.get(key)
    if known is None:
        known = actuator_path.grids[key] = _grid_data(actuator_path, grid)
    data: GridData = known
    return data


def _grid_data(actuator_path: ActuatorPath, grid: FloatArray) -> GridData:
    coeff, dtheta, ddtheta, d = actuator_path.coefficients(grid)
    coulomb = actuator_path.drive.as_arrays()[2]
    side = np.sign(dtheta)
    flips = side[1:] != side[:-1]  # (N, 2): theta' changes sign within the interval
    beside = np.zeros_like(dtheta, dtype=bool)
    beside[:-1] |= flips
    beside[1:] |= flips
    reversing = np.where(beside, coulomb * side, 0.0)
    return GridData(
        grid,
        coeff.a,
        coeff.b,
        coeff.c,
        dtheta,
        ddtheta,
        d if np.any(d) else None,
        reversing=reversing if np.any(reversing) else None,
        box=actuator_path.box_coefficients(grid),
    )


def static_torque_excess(problem: PlanProblem, rest_only: bool) -> Infeasible | None:
    """The worst point of the path whose static gravity torque exceeds a limit, as an error.

    With ``rest_only`` only the points where the motion must be at rest count (the ends at zero
    speed, every waypoint of a linear path): there no motion can help, so the problem is
    infeasible. Elsewhere a moving platform may be carried through such a point, so this only
    explains a failure.
    """
    if not problem.gravity:
        return None
    tau_max = np.asarray(problem.limits.stall_torque)
    worst: tuple[float, Infeasible] | None = None
    speeds = problem.boundary_speeds()
    for piece, apath, (x0, x1) in zip(
        problem.geometry.pieces, problem.actuator_paths(), speeds, strict=True
    ):
        if rest_only:
            s = np.array([0.0] * (x0 == 0.0) + [piece.length] * (x1 == 0.0))
            if s.size == 0:
                continue
        else:
            s = np.linspace(0.0, piece.length, max(200, int(piece.length / 1e-3)) + 1)
        static = np.abs(apath.torque_coefficients(s).c)
        excess = static / tau_max
        n, i = (int(k) for k in np.unravel_index(int(np.argmax(excess)), excess.shape))
        if excess[n, i] <= 1.0 or (worst is not None and excess[n, i] <= worst[0]):
            continue
        knots = piece.knots
        k = int(np.argmin(np.abs(knots - s[n])))
        if abs(knots[k] - s[n]) < 1e-9:
            where = f"at {_pose_name(piece.first_waypoint + k)}"
        else:
            k = int(np.searchsorted(knots, s[n]) - 1)
            phi, _, _ = piece.evaluate(s[n : n + 1])
            where = (
                f"between {_pose_name(piece.first_waypoint + k)} and "
                f"{_pose_name(piece.first_waypoint + k + 1)}, at phi = "
                f"({np.degrees(phi[0, 0]):.4g}, {np.degrees(phi[0, 1]):.4g}) deg"
            )
        error = Infeasible(
            f"the static gravity torque of actuator {i + 1} {where} is {static[n, i]:.4g} N m, "
            f"above its {tau_max[i]:.4g} N m limit",
            field="limits.torque" if tau_max[i] == problem.limits.torque[i] else TORQUE_SPEED,
            index=i,
        )
        worst = (float(excess[n, i]), error)
    return None if worst is None else worst[1]


def check_rest_points(problem: PlanProblem) -> None:
    """Raise Infeasible where the platform must rest and gravity alone exceeds a torque limit."""
    error = static_torque_excess(problem, rest_only=True)
    if error is not None:
        raise error


def assemble(
    problem: PlanProblem, timings: list[PathTiming], method: str, stats: dict[str, object]
) -> Trajectory:
    """One Trajectory from the timed pieces of ``problem``'s path."""
    motion = timings[0] if len(timings) == 1 else MotionSequence(tuple(timings))
    starts = np.concatenate([[0.0], np.cumsum([t.duration for t in timings])[:-1]])
    waypoint_times = [
        timing.time_at(timing.piece.knots)[: len(timing.piece.knots) - (k < len(timings) - 1)] + t0
        for k, (timing, t0) in enumerate(zip(timings, starts, strict=True))
    ]
    return Trajectory(
        motion=motion,
        method=method,
        objective=problem.objective,
        model=problem.model,
        waypoint_times=np.concatenate(waypoint_times),
        mech=problem.mech,
        mode=problem.mode,
        gravity=problem.gravity,
        drive=problem.drive,
        payload=problem.payload,
        stats=dict(stats),
    )


SLOWDOWN_MARGIN = 1e-4  # the uniform slow-down's factor is this much above what the samples need
SLOWDOWN_ROUNDS = 4  # times the margin is multiplied by 10 when the slowed plan still exceeds


def slowed_uniformly(problem: PlanProblem) -> Callable[[Trajectory], Trajectory | None]:
    """The fallback of ``solve_verified`` for the path methods: ``trajectory`` played k times
    slower, with the smallest k its dense samples allow, or None where slowing cannot help.

    Slowing by k (t -> k t) divides the velocities by k and the accelerations by k^2, and the
    torque's dynamic part ``tau - tau_static`` by k^2 (it is A u + B x, both scaled by 1/k^2),
    or at least by k with the drive's viscous friction (a velocity term), while the static part
    stays (the mechanism's at rest, and the drive's Coulomb friction, whose sign a slow-down
    keeps): every limit then holds for a large enough k wherever that part is inside its
    limit. A path that must start or end moving keeps no boundary
    speed under a slow-down, so there is no fallback for it.
    """

    def fallback(trajectory: Trajectory) -> Trajectory | None:
        if problem.initial_speed or problem.end_speed:
            return None
        parts = timings_of(trajectory)
        if parts is None:
            return None
        limits = problem.limits
        t = trajectory.dense_times()
        need = 1.0
        _, viscous, coulomb = problem.drive.as_arrays()
        for left in (False, True):
            sample = trajectory.at(t, left)
            static = static_torque(problem, sample.phi) + coulomb * np.sign(sample.theta_dot)
            tau_max = np.asarray(limits.torque)
            if np.any(np.abs(static) >= tau_max):
                return None
            dynamic = sample.torque - static
            room = np.where(dynamic > 0, tau_max - static, tau_max + static)
            ratio = float(np.max(np.abs(dynamic) / room))
            need = max(need, ratio**2 if np.any(viscous) else ratio)
            need = max(need, float(np.max(np.abs(sample.theta_dot) / limits.velocity)) ** 2)
            if limits.torque_speed is not None:
                slower = _envelope_slowdown(limits, static, dynamic, sample.theta_dot)
                if slower is None:
                    return None
                need = max(need, slower**2)
            if limits.acceleration is not None:
                need = max(need, float(np.max(np.abs(sample.theta_ddot) / limits.acceleration)))
        margin = SLOWDOWN_MARGIN
        for _ in range(SLOWDOWN_ROUNDS):
            squared = need * (1.0 + margin) ** 2
            timings = [PathTiming(part.piece, part.grid, part.x / squared) for part in parts]
            slowed = assemble(problem, timings, trajectory.method, dict(trajectory.stats))
            slowed.stats["slowdown_factor"] = float(np.sqrt(squared))
            if slowed.verify(limits).ok:
                return slowed
            margin *= 10.0
        return None

    return fallback


def _envelope_slowdown(
    limits: Limits, static: FloatArray, dynamic: FloatArray, theta_dot: FloatArray
) -> float | None:
    """The slow-down k that brings states (N, 2) within the torque-speed envelope, or None
    where the static torque alone is outside it: slowed by k >= 1 the dynamic torque is at most
    ``|dynamic| / k`` and the rate ``|theta_dot| / k``, so each line
    ``|tau| + b |theta_dot| <= a`` holds once ``k >= (|dynamic| + b |theta_dot|) / (a -
    |static|)``."""
    assert limits.torque_speed is not None
    a, b = limits.torque_speed.lines()  # (K, 2)
    room = a[:, None, :] - np.abs(static)[None]
    if np.any(room <= 0.0):
        return None
    need = (np.abs(dynamic)[None] + b[:, None, :] * np.abs(theta_dot)[None]) / room
    return float(need.max())


def static_torque(problem: PlanProblem, phi: FloatArray) -> FloatArray:
    """Actuator torque [N m] (N, 2) that holds the platform still at poses phi (N, 2) [rad]."""
    state = differential_kinematics(phi, problem.mech, problem.mode, field="path")
    zero = np.zeros_like(phi)
    q = generalized_forces(
        dynamics_model(problem.model, problem.mech), phi, zero, zero, problem.gravity
    )
    return actuator_forces(state, q)


def timings_of(trajectory: Trajectory) -> list[PathTiming] | None:
    """The path timings a path method's trajectory plays, or None for any other motion."""
    motion = trajectory.motion
    parts = motion.parts if isinstance(motion, MotionSequence) else (motion,)
    timings = [part for part in parts if isinstance(part, PathTiming)]
    return timings if len(timings) == len(parts) else None


def stretched_to(timings: list[PathTiming], duration: float) -> list[PathTiming]:
    """The timings rescaled uniformly (x times (T / duration)^2) to last ``duration`` [s]."""
    total = sum(t.duration for t in timings)
    factor = (total / duration) ** 2
    return [PathTiming(t.piece, t.grid, t.x * factor) for t in timings]


def _pose_name(index: int) -> str:
    """How a message names the path's pose ``index``: a waypoint, or (-1) the start pose."""
    return "the start pose" if index < 0 else f"waypoint {index}"
