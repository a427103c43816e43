"""The planning problem: what a caller asks (``PlanInput``) and what every method solves
(``PlanProblem``: the input with its path built and its time budget started), with the
tightening loops that keep a discretised method's answer within the limits."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import KW_ONLY, MISSING, dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput, SolverFailed, SolverTimeout
from planner.model.dynamics import MODEL_NAMES
from planner.model.kinematics import as_poses
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.path import PATH_KINDS, ActuatorPath, Path, PathKind
from planner.sampling import require_period, require_sample_count
from planner.start import StartState
from planner.trajectory import LIMIT_TOLERANCE, Limits, Trajectory, Verification

__all__ = [
    "DEFAULT_TIME_LIMIT",
    "DEFAULT_TOLERANCE",
    "DURATION_OBJECTIVES",
    "JERK_METHODS",
    "OBJECTIVES",
    "PATH_METHODS",
    "PLAN_DEFAULTS",
    "TOLERANCE_RANGE",
    "Deadline",
    "PlanInput",
    "PlanProblem",
    "sampled_within_limits",
    "solve_verified",
    "tighten",
    "validate_objective",
]

FloatArray = NDArray[np.float64]
DEFAULT_TIME_LIMIT = 30.0  # [s] wall-clock budget of one plan
DEFAULT_TOLERANCE = 1e-3  # relative accuracy of a path method's duration
TOLERANCE_RANGE = (1e-6, 0.1)  # the relative accuracies a plan may ask for
# The methods and the objectives each takes (``validate_objective``, the one check of them)
OBJECTIVES: dict[str, tuple[str, ...]] = {
    "toppra": ("time",),
    "socp": ("time", "time_effort", "peak_torque"),
    "collocation": ("effort", "time", "peak_torque"),
    "ruckig": ("time",),
}
JERK_METHODS = ("collocation", "ruckig")  # the methods whose trajectories keep jerk limits
# The methods whose motion, or whose initial guess (collocation), runs along the platform-space
# path: for them the path must stay in the workspace. ruckig moves in actuator space and checks
# the workspace along its own motion, by forward kinematics (planner.planners.ruckig).
PATH_METHODS = ("toppra", "socp", "collocation")
DURATION_OBJECTIVES = ("peak_torque", "effort")  # the objectives that take a duration


@dataclass(frozen=True)
class PlanInput:
    """Everything a plan is asked for, in SI units, checked when it is made.

    The one input of ``planner.plan`` (as ruckig's ``InputParameter``): the service maps its
    request to it in one function (api.plan.request). A value that cannot be planned raises
    InvalidInput naming the field; what needs the mechanism's geometry (waypoints in the
    workspace, a path that stays in it) is checked when the path is built
    (``PlanProblem.of``). ``waypoints`` and ``limits`` may be given by position, the rest by
    name.
    """

    waypoints: FloatArray  # (K, 2) [rad] platform orientations (phi_y, phi_x), in order
    limits: Limits  # per actuator: [N m], [rad/s], [rad/s^2], [rad/s^3]
    _: KW_ONLY
    # -- the method and what it optimises
    method: str = "toppra"  # a key of OBJECTIVES
    objective: str = "time"  # one of OBJECTIVES[method]
    duration: float | None = None  # [s] total time, for DURATION_OBJECTIVES only
    effort_weight: float = 0.0  # [1/(N^2 m^2)] weight of the integral of |tau|^2 dt (time_effort)
    tolerance: float = DEFAULT_TOLERANCE  # [-] a path method's duration against its grid limit
    time_limit: float = DEFAULT_TIME_LIMIT  # [s] wall-clock budget of the whole plan
    # -- the mechanism and its dynamics
    model: str = "rigid_body"  # one of planner.model.dynamics.MODEL_NAMES
    mech: Mechanism = TABLE1
    mode: WorkingMode = DEFAULT_WORKING_MODE  # the inverse-kinematics branch
    gravity: bool = True  # include the gravity torque
    # -- where the motion starts: at rest at waypoints[0], or from a measured actuator state
    # (then ``waypoints`` lists the targets still to reach, one or more)
    start: StartState | None = None
    # -- the path through the waypoints (path methods)
    path: PathKind = "spline"  # spline: C2 cubic through them; linear: stop at each
    start_speed: float = 0.0  # [rad/s] path speed |d phi/dt| at waypoints[0] (without start)
    end_speed: float = 0.0  # [rad/s] path speed at the last waypoint
    # -- the samples returned (``Trajectory.samples``), each checked against the limits
    sample_period: float | None = None  # [s]; None: no samples
    max_samples: int | None = None  # refuse a sampling of more than this many samples

    def __post_init__(self) -> None:
        object.__setattr__(self, "waypoints", as_poses(self.waypoints, "waypoints"))
        self._check_method()
        if self.model not in MODEL_NAMES:
            raise InvalidInput(
                f"unknown dynamics model {self.model!r}: choose one of {', '.join(MODEL_NAMES)}",
                field="model",
            )
        if self.path not in PATH_KINDS:
            raise InvalidInput(
                f"unknown path {self.path!r}: choose one of {', '.join(PATH_KINDS)}",
                field="path",
            )
        for name in ("effort_weight", "start_speed", "end_speed"):
            _require_positive(self, name, allow_zero=True)
        if self.start is not None and self.start_speed:
            raise InvalidInput(
                "start_speed goes with a plan from rest at waypoints[0]: with start, the path "
                "leaves the start pose at the speed of start.velocity; leave start_speed out",
                field="start_speed",
            )
        _require_positive(self, "time_limit")
        low, high = TOLERANCE_RANGE
        if not (math.isfinite(self.tolerance) and low <= self.tolerance <= high):
            raise InvalidInput(
                f"tolerance must be between {low:g} and {high:g}, got {self.tolerance!r}",
                field="tolerance",
            )
        self._check_sampling()

    def _check_method(self) -> None:
        if self.method not in OBJECTIVES:
            raise InvalidInput(
                f"unknown method {self.method!r}: choose one of {', '.join(OBJECTIVES)}",
                field="method",
            )
        validate_objective(self.objective, self.method)
        if self.limits.jerk is not None and self.method not in JERK_METHODS:
            raise InvalidInput(
                f"method {self.method!r} cannot keep jerk limits (its path acceleration jumps "
                f"between gridpoints): use one of {', '.join(JERK_METHODS)}, or leave "
                "limits.jerk out",
                field="limits.jerk",
            )
        if self.duration is not None:
            if self.objective not in DURATION_OBJECTIVES:
                raise InvalidInput(
                    f"objective {self.objective!r} takes no duration (it is the result, or "
                    "traded against effort): duration goes with "
                    f"{', '.join(DURATION_OBJECTIVES)}",
                    field="duration",
                )
            _require_positive(self, "duration")

    def _check_sampling(self) -> None:
        if self.sample_period is None:
            return
        require_period(self.sample_period)
        if self.max_samples is not None and self.duration is not None:
            require_sample_count(
                self.duration, self.sample_period, "the requested duration", self.max_samples
            )


def _require_positive(request: PlanInput, name: str, allow_zero: bool = False) -> None:
    """Refuse ``request.<name>`` unless finite and > 0 (>= 0 with ``allow_zero``)."""
    value = getattr(request, name)
    if not (math.isfinite(value) and (value >= 0 if allow_zero else value > 0)):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInput(f"{name} must be finite and {bound}, got {value!r}", field=name)


# The defaults of PlanInput's options, by name: the one statement of them (the service's schema
# reads its defaults from here).
PLAN_DEFAULTS: dict[str, Any] = {
    f.name: f.default for f in fields(PlanInput) if f.default is not MISSING
}


@dataclass(frozen=True)
class PlanProblem:
    """Everything that defines a plan, in SI units.

    ``start_speed``/``end_speed``: path speed |d phi/dt| [rad/s] at the first and last waypoint
    (interior waypoints of a linear path are always passed at rest). ``duration`` [s] is required
    by ``peak_torque`` and optional otherwise. ``time_limit`` [s] bounds the whole solve.
    ``tolerance``: how close the duration of a path method's plan must come to its grid limit
    (relative), the accuracy asked of the discretisation.
    """

    path: Path
    limits: Limits
    model: str = "rigid_body"
    mech: Mechanism = TABLE1
    mode: WorkingMode = DEFAULT_WORKING_MODE
    gravity: bool = True
    objective: str = "time"
    duration: float | None = None
    effort_weight: float = 0.0
    start_speed: float = 0.0
    end_speed: float = 0.0
    time_limit: float = DEFAULT_TIME_LIMIT
    tolerance: float = DEFAULT_TOLERANCE

    def actuator_paths(self) -> list[ActuatorPath]:
        """The model's view of each path piece."""
        return [
            ActuatorPath(piece, self.mech, self.mode, self.model, self.gravity)
            for piece in self.path.pieces
        ]

    def boundary_speeds(self) -> list[tuple[float, float]]:
        """(start, end) squared path speed [rad^2/s^2] of each piece."""
        n = len(self.path.pieces)
        return [
            (self.start_speed**2 if k == 0 else 0.0, self.end_speed**2 if k == n - 1 else 0.0)
            for k in range(n)
        ]


@dataclass
class Deadline:
    """Wall-clock budget of a solve [s]; ``check`` raises SolverTimeout once it is spent."""

    seconds: float
    start: float = field(default_factory=time.perf_counter)

    def remaining(self) -> float:
        return self.seconds - (time.perf_counter() - self.start)

    def check(self, what: str) -> None:
        if self.remaining() <= 0:
            raise SolverTimeout(
                f"{what} ran out of its time budget of {self.seconds:g} s", field="time_limit"
            )


def validate_objective(objective: str, method: str) -> None:
    """Raise InvalidInput unless ``objective`` is one of ``OBJECTIVES[method]``: the check of
    planner.planning, of every planner's entry point and of the service (api.convert)."""
    allowed = OBJECTIVES[method]
    if objective not in allowed:
        raise InvalidInput(
            f"method {method!r} does not support objective {objective!r}: "
            f"choose one of {', '.join(allowed)}",
            field="objective",
        )


MAX_TIGHTENINGS = 8  # re-solves with tightened limits before the fallback
TIGHTEN_MARGIN = 1e-4  # extra relative tightening beyond the measured excess


def tighten(factors: np.ndarray, check: Verification) -> None:
    """Divide, in place, each limit's factor (4, 2) (rows torque, velocity, acceleration, jerk)
    that ``check`` found exceeded by the measured ratio, times 1 + TIGHTEN_MARGIN."""
    ratios = [
        check.max_torque_ratio,
        check.max_velocity_ratio,
        check.max_acceleration_ratio,
        check.max_jerk_ratio,
    ]
    for row, ratio in enumerate(ratios):
        if ratio is None:
            continue
        for i in range(2):
            if ratio[i] > 1.0 + LIMIT_TOLERANCE:
                factors[row, i] /= ratio[i] * (1.0 + TIGHTEN_MARGIN)


def solve_verified(
    problem: PlanProblem,
    solve: Callable[[Limits], Trajectory],
    method: str,
    deadline: Deadline,
    factors: np.ndarray | None = None,
    fallback: Callable[[Trajectory], Trajectory | None] | None = None,
) -> Trajectory:
    """Solve, verify densely, and tighten-and-resolve until every limit holds.

    A discretised method imposes its limits at gridpoints only. ``solve`` is first called with
    the problem's limits scaled by ``factors`` (4, 2) (default 1: a margin the caller predicted);
    where the verified trajectory still exceeds a limit, that limit's factor is divided by the
    measured ratio (times 1 + TIGHTEN_MARGIN) and the problem solved again. After
    MAX_TIGHTENINGS rounds, ``fallback(last)`` may give a trajectory that is certainly within
    the limits (a uniformly slowed timing); it is verified too and ``stats["fallback"]`` says so.
    The returned trajectory carries its check (``Trajectory.verification``).
    """
    factors = np.ones((4, 2)) if factors is None else np.array(factors, dtype=float)
    trajectory: Trajectory | None = None
    for round_ in range(MAX_TIGHTENINGS + 1):
        deadline.check(f"{method} planner")
        trajectory = solve(problem.limits.scaled(factors))
        check = trajectory.verify(problem.limits)
        if check.ok:
            trajectory.stats.update(tightenings=round_, limit_scale=factors.tolist())
            return replace(trajectory, verification=check)
        tighten(factors, check)
    slowed = None if fallback is None or trajectory is None else fallback(trajectory)
    if slowed is not None:
        check = slowed.verify(problem.limits)
        if check.ok:
            slowed.stats.update(
                tightenings=MAX_TIGHTENINGS,
                limit_scale=factors.tolist(),
                fallback="uniform_slowdown",
            )
            return replace(slowed, verification=check)
    raise SolverFailed(
        f"{method} planner: the trajectory still exceeded a limit between gridpoints after "
        f"{MAX_TIGHTENINGS} tightenings",
        field="limits",
    )


SAMPLE_TIGHTENINGS = 3  # re-solves for samples above a limit before giving up


def sampled_within_limits(
    problem: PlanProblem,
    solve: Callable[[PlanProblem], Trajectory],
    trajectory: Trajectory,
    period: float,
    deadline: Deadline,
    max_samples: int | None = None,
) -> Trajectory:
    """``trajectory`` with its samples every ``period`` [s] (``Trajectory.samples``: what a
    caller returns), every one within the limits.

    The dense check places a peak between its evaluations by parabolas, and a sample can fall
    nearer the peak than they do, above a limit by a few 1e-6 that the check did not see. Where a
    sample exceeds a limit, that limit is tightened by the sample's excess and ``solve`` run on
    the tightened problem again, at most SAMPLE_TIGHTENINGS times, each answer checked densely
    against the problem's own limits. The returned verification covers the samples; a sampling
    of more than ``max_samples`` is refused (InvalidInput naming ``sample_period``).
    """
    factors = np.ones((4, 2))
    for round_ in range(SAMPLE_TIGHTENINGS + 1):
        if max_samples is not None:
            require_sample_count(trajectory.duration, period, "the planned trajectory", max_samples)
        sample = trajectory.resample(period)
        check = trajectory.verification or trajectory.verify(problem.limits)
        covered = check.covering(sample, problem.limits)
        if covered.ok:
            return replace(trajectory, verification=covered, samples=sample)
        if round_ == SAMPLE_TIGHTENINGS:
            break
        deadline.check("re-solving for the samples")
        tighten(factors, covered)
        tightened = replace(
            problem, limits=problem.limits.scaled(factors), time_limit=deadline.remaining()
        )
        again = solve(tightened)
        again.stats.update(sample_tightenings=round_ + 1, sample_limit_scale=factors.tolist())
        trajectory = replace(again, verification=again.verify(problem.limits))
    raise SolverFailed(
        f"the samples every {period:g} s still exceeded a limit after {SAMPLE_TIGHTENINGS} "
        "re-solves with it tightened",
        field="limits",
    )
