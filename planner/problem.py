"""The planning problem: what a caller asks (``PlanInput``) and what every method solves
(``PlanProblem``: the input with its path built and its time budget started)."""

from __future__ import annotations

import math
from dataclasses import KW_ONLY, MISSING, dataclass, field, fields, replace
from functools import cached_property
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.duty import NO_DWELL, Duty
from planner.errors import InvalidInput
from planner.model.drive import NO_DRIVE, Drive
from planner.model.dynamics import MODEL_NAMES
from planner.model.kinematics import as_poses
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.model.payload import PayloadRange
from planner.path import PATH_KINDS, ActuatorPath, Path, PathKind, PathStart, make_path
from planner.sampling import require_period, require_sample_count
from planner.start import PlatformStart, StartState, platform_start
from planner.trajectory import Limits
from planner.warm_start import WarmStart

__all__ = [
    "DEFAULT_TIME_LIMIT",
    "DEFAULT_TOLERANCE",
    "DURATION_OBJECTIVES",
    "FALLBACK_POLICIES",
    "JERK_METHODS",
    "OBJECTIVES",
    "PATH_METHODS",
    "PLAN_DEFAULTS",
    "TOLERANCE_RANGE",
    "FallbackPolicy",
    "PlanInput",
    "PlanProblem",
    "validate_objective",
]

FloatArray = NDArray[np.float64]
FallbackPolicy = Literal["allow", "never"]
FALLBACK_POLICIES: tuple[FallbackPolicy, ...] = ("allow", "never")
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
    # what a method may return when its own solve fails: another, verified motion (labelled
    # in ``stats["fallback"]`` and ``stats["fallback_reason"]``), or ("never") the error
    fallback: FallbackPolicy = "allow"
    # -- the mechanism and its dynamics
    model: str = "rigid_body"  # one of planner.model.dynamics.MODEL_NAMES
    mech: Mechanism = TABLE1
    mode: WorkingMode = DEFAULT_WORKING_MODE  # the inverse-kinematics branch
    # the mass, radius and cog height as intervals: every limit holds over the whole box, the
    # plan made for its upper corner and verified over it (planner.model.payload)
    payload: PayloadRange | None = None
    gravity: bool = True  # include the gravity torque
    # reflected inertia and friction behind each actuator (planner.model.drive): part of the
    # torque every limit applies to
    drive: Drive = NO_DRIVE
    # -- the duty cycle: the plan repeated with a rest at its end pose; its RMS torque is
    # ``stats["rms_torque"]``, bounded by ``limits.rms_torque`` (planner.duty)
    duty: Duty = NO_DWELL
    # -- where the motion starts: at rest at waypoints[0], or from a measured actuator state
    # (then ``waypoints`` lists the targets still to reach, one or more)
    start: StartState | None = None
    # a previous plan's ``Trajectory.warm_start``: where a solver that can use it starts
    # (planner.warm_start; ``stats["initial_point"]`` says whether it did)
    warm_start: WarmStart | None = None
    # -- the path through the waypoints (path methods)
    path: PathKind = "spline"  # spline: C2 cubic through them; linear: stop at each
    start_speed: float = 0.0  # [rad/s] path speed |d phi/dt| at waypoints[0] (without start)
    end_speed: float = 0.0  # [rad/s] path speed at the last waypoint
    # -- the samples returned (``Trajectory.samples``), each checked against the limits
    sample_period: float | None = None  # [s]; None: no samples
    max_samples: int | None = None  # refuse a sampling of more than this many samples
    # round the duration up to a whole number of sample periods by a uniform slow-down, so that
    # the last sample lies on the sample grid (planner.time_scaling); needs a sample_period
    end_on_grid: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "waypoints", as_poses(self.waypoints, "waypoints"))
        self._check_method()
        self._check_drive()
        self._check_payload()
        if self.warm_start is not None and not isinstance(self.warm_start, WarmStart):
            raise InvalidInput(
                f"warm_start must be a planner.warm_start.WarmStart (a plan's "
                f"Trajectory.warm_start), got {type(self.warm_start).__name__}",
                field="warm_start",
            )
        if not isinstance(self.duty, Duty):
            raise InvalidInput(f"duty must be a planner.duty.Duty, got {self.duty!r}", field="duty")
        if self.model not in MODEL_NAMES:
            raise InvalidInput(
                f"unknown dynamics model {self.model!r}: choose one of {', '.join(MODEL_NAMES)}",
                field="model",
            )
        if self.fallback not in FALLBACK_POLICIES:
            raise InvalidInput(
                f"unknown fallback {self.fallback!r}: choose one of {', '.join(FALLBACK_POLICIES)}",
                field="fallback",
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

    def _check_payload(self) -> None:
        if self.payload is None:
            return
        if not isinstance(self.payload, PayloadRange):
            raise InvalidInput(
                f"payload must be a planner.model.payload.PayloadRange, got {self.payload!r}",
                field="payload",
            )

    def _check_drive(self) -> None:
        """A drive's Coulomb friction must leave room under the torque limit: at or above it,
        the actuator could not move at all."""
        if not isinstance(self.drive, Drive):
            raise InvalidInput(
                f"drive must be a planner.model.drive.Drive, got {self.drive!r}", field="drive"
            )
        for i, (friction, limit) in enumerate(
            zip(self.drive.coulomb, self.limits.torque, strict=True)
        ):
            if friction >= limit:
                raise InvalidInput(
                    f"drive.coulomb[{i}] (actuator {i + 1}) = {friction:g} N m is not below "
                    f"limits.torque[{i}] = {limit:g} N m: the actuator could not move",
                    field="drive.coulomb",
                    index=i,
                )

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
        self._check_end_on_grid()
        if self.sample_period is None:
            return
        require_period(self.sample_period)
        if self.max_samples is not None and self.duration is not None:
            require_sample_count(
                self.duration, self.sample_period, "the requested duration", self.max_samples
            )

    def _check_end_on_grid(self) -> None:
        """end_on_grid needs a sample period and a motion that a slow-down keeps: it would
        change a moving start's velocity and a path speed at either end."""
        if not isinstance(self.end_on_grid, bool):
            raise InvalidInput(
                f"end_on_grid must be true or false, got {self.end_on_grid!r}", field="end_on_grid"
            )
        if not self.end_on_grid:
            return
        if self.sample_period is None:
            raise InvalidInput(
                "end_on_grid rounds the duration up to a whole number of sample periods: give a "
                "sample_period",
                field="end_on_grid",
            )
        moving = {
            "start": self.start is not None and not self.start.at_rest,
            "start_speed": bool(self.start_speed),
            "end_speed": bool(self.end_speed),
        }
        for name, refused in moving.items():
            if refused:
                raise InvalidInput(
                    f"end_on_grid slows the whole plan down, which would change the {name} it "
                    f"must keep ({'a moving start' if name == 'start' else 'a path speed'}): "
                    f"leave end_on_grid out, or {name} out",
                    field="end_on_grid",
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


@dataclass(frozen=True, kw_only=True)
class PlanProblem(PlanInput):
    """What every method solves: a ``PlanInput`` with its path built and its time budget
    started (``PlanProblem.of``).

    ``geometry``: the path through the waypoints (from the start pose, when there is one);
    ``platform``: the platform's state at the start pose, when the input has a start;
    ``deadline``: the wall-clock budget of the whole plan, shared by every solve made for it
    (a copy made with ``dataclasses.replace`` keeps it).
    """

    geometry: Path
    platform: PlatformStart | None = None
    deadline: Deadline = field(compare=False)

    @classmethod
    def of(cls, request: PlanInput) -> PlanProblem:
        """``request`` with its path built (planner.path.make_path, which checks it against
        the workspace for the methods that follow it, PATH_METHODS, and from a moving start
        leaves along its velocity for them; ruckig, in actuator space, takes only the path's
        waypoints, the start pose first) and its deadline started."""
        deadline = Deadline(request.time_limit)
        platform = (
            None
            if request.start is None
            else platform_start(request.start, request.mech, request.mode)
        )
        follows = request.method in PATH_METHODS
        start = None
        if platform is not None:
            start = (
                PathStart.moving(platform.phi, platform.phi_dot, platform.phi_ddot)
                if follows
                else PathStart(platform.phi)
            )
        geometry = make_path(
            request.waypoints,
            request.path,
            request.mech,
            request.mode,
            check_workspace=follows,
            start=start,
        )
        values = {f.name: getattr(request, f.name) for f in fields(PlanInput) if f.init}
        if request.payload is not None:  # the box's upper corner is planned, the box verified
            values["mech"] = request.payload.nominal(request.mech)
        return cls(**values, geometry=geometry, platform=platform, deadline=deadline)

    def restarted(self) -> PlanProblem:
        """This problem with a new deadline of ``time_limit``, to be solved again."""
        return replace(self, deadline=Deadline(self.time_limit))

    @property
    def initial_speed(self) -> float:
        """The path speed |d phi/dt| [rad/s] where the path begins: the start state's, or
        ``start_speed``."""
        return self.start_speed if self.platform is None else self.platform.speed

    def actuator_paths(self) -> list[ActuatorPath]:
        """The model's view of each path piece, the same objects at every call (each keeps
        the coefficients it computed: ``ActuatorPath``)."""
        return list(self._actuator_paths)

    @cached_property
    def _actuator_paths(self) -> tuple[ActuatorPath, ...]:
        return tuple(
            ActuatorPath(
                piece, self.mech, self.mode, self.model, self.gravity, self.drive, self.payload
            )
            for piece in self.geometry.pieces
        )

    def boundary_speeds(self) -> list[tuple[float, float]]:
        """(start, end) squared path speed [rad^2/s^2] of each piece."""
        n = len(self.geometry.pieces)
        return [
            (self.initial_speed**2 if k == 0 else 0.0, self.end_speed**2 if k == n - 1 else 0.0)
            for k in range(n)
        ]


def validate_objective(objective: str, method: str) -> None:
    """Raise InvalidInput unless ``objective`` is one of ``OBJECTIVES[method]``: the one check
    of it, made when a ``PlanInput`` is built."""
    allowed = OBJECTIVES[method]
    if objective not in allowed:
        raise InvalidInput(
            f"method {method!r} does not support objective {objective!r}: "
            f"choose one of {', '.join(allowed)}",
            field="objective",
        )
