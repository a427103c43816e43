"""Request and response bodies of the service (JSON), kept apart from the routes.

Angles are in the request's ``angle_unit`` (``"rad"``, the default, or ``"deg"``): every angle,
rate and angular acceleration of a request and of its response, including the mechanism's
alpha1, alpha2 and beta. Other quantities are SI: kg, m, m/s^2, N m. A pose is a pair
``[phi_y, phi_x]`` (platform orientation, ``R = Ry(phi_y) Rx(phi_x)``) or ``[theta1, theta2]``
(actuator angles). Numbers must be finite JSON numbers (``NaN`` and ``Infinity`` are refused);
every list holds 1 to ``MAX_LIST_LENGTH`` items; unknown members are refused.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import ConfigDict, Field, WithJsonSchema, field_validator
from typing_extensions import TypeAliasType

from api.limits import (
    DEFAULT_SAMPLE_PERIOD,
    MAX_DURATION,
    MAX_EFFORT_WEIGHT,
    MAX_LIST_LENGTH,
    MAX_SAMPLE_PERIOD,
    MAX_TIME_LIMIT,
    MAX_WAYPOINTS,
    MIN_SAMPLE_PERIOD,
)
from api.schemas.actuators import PlanDrive, PlanDuty, PlanLimits
from api.schemas.base import Number, _Request, _Response
from api.schemas.mechanism import MechanismOverrides, PlanMechanism
from planner.path import PathKind
from planner.problem import OBJECTIVES, PLAN_DEFAULTS, TOLERANCE_RANGE, FallbackPolicy

__all__ = [
    "AngleUnit",
    "DynamicsRequest",
    "DynamicsResponse",
    "FKRequest",
    "FKResponse",
    "Health",
    "IKRequest",
    "IKResponse",
    "JacobianRequest",
    "JacobianResponse",
    "JointTrajectory",
    "MechanismInfo",
    "MechanismOverrides",
    "MethodName",
    "ModelName",
    "ObjectiveName",
    "OnUnreachable",
    "PlanDrive",
    "PlanDuty",
    "PlanFormat",
    "PlanLimits",
    "PlanMechanism",
    "PlanRequest",
    "PlanResponse",
    "PlanStart",
    "WorkingModeName",
    "WorkspaceRequest",
    "WorkspaceResponse",
]

# The choices that several bodies share are named type aliases: pydantic writes each once, as a
# schema component (#/components/schemas/AngleUnit, ...) that every member refers to, so a
# client generated from /openapi.json has one enum of each. Their values at run time are plain
# strings; ``get_args(X.__value__)`` lists them.
AngleUnit = TypeAliasType("AngleUnit", Literal["rad", "deg"])
# both legs +1, or both legs -1
WorkingModeName = TypeAliasType("WorkingModeName", Literal["positive", "negative"])
ModelName = TypeAliasType("ModelName", Literal["rigid_body", "paper"])  # = MODEL_NAMES
# PlanRequest's alone: the JSON bodies of POST /v1/plan. Every other output is an operation of
# its own (POST /v1/plan.csv, .png, .mcap), so that the JSON operation answers JSON only.
PlanFormat = Literal["default", "joint_trajectory"]
# The planning methods and objectives are the library's: a method listed in
# planner.problem.OBJECTIVES is served without a change here (pydantic reads the Literal at
# runtime). So are PlanRequest's defaults: those of planner.problem.PlanInput (PLAN_DEFAULTS).
ALL_OBJECTIVES = tuple(dict.fromkeys(o for objs in OBJECTIVES.values() for o in objs))
if TYPE_CHECKING:
    MethodName = str
    ObjectiveName = str
else:
    MethodName = TypeAliasType("MethodName", Literal[tuple(OBJECTIVES)])
    ObjectiveName = Literal[ALL_OBJECTIVES]  # PlanRequest's alone

Pair = tuple[Number, Number]
Pairs = Annotated[list[Pair], Field(min_length=1, max_length=MAX_LIST_LENGTH)]
# A pair of a response, as a homogeneous array of 2 numbers: the same constraint as the
# prefixItems form pydantic writes for a tuple, in a form that every OpenAPI tool reads
# (schemathesis 4.32 fails to build a validator for prefixItems in a response schema).
_PAIR_SCHEMA = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
OutPair = Annotated[tuple[float, float], WithJsonSchema(_PAIR_SCHEMA)]
OutMatrix = Annotated[
    tuple[OutPair, OutPair],
    WithJsonSchema({"type": "array", "items": _PAIR_SCHEMA, "minItems": 2, "maxItems": 2}),
]


class _MechanismRequest(_Request):
    angle_unit: AngleUnit = Field("rad", description="unit of every angle, rate, acceleration")
    mechanism: MechanismOverrides | None = Field(None, description="default: paper Table 1")


class _BranchRequest(_MechanismRequest):
    working_mode: WorkingModeName = Field(
        "positive", description="inverse-kinematics branch: both legs +1 or both -1"
    )


OnUnreachable = TypeAliasType("OnUnreachable", Literal["error", "null"])
_ON_UNREACHABLE = (
    "error: an unreachable pose is a 422 for the whole batch; null: its row is null and the "
    "response's reachable mask says which rows are"
)


class IKRequest(_BranchRequest):
    orientations: Pairs = Field(description="[angle_unit] platform orientations (phi_y, phi_x)")
    on_unreachable: OnUnreachable = Field("error", description=_ON_UNREACHABLE)


class FKRequest(_MechanismRequest):
    """Forward kinematics has no working mode: it returns the home pose's assembly mode."""

    actuators: Pairs = Field(description="[angle_unit] actuator angles (theta1, theta2)")


class JacobianRequest(_BranchRequest):
    orientations: Pairs = Field(description="[angle_unit] platform orientations (phi_y, phi_x)")
    on_unreachable: OnUnreachable = Field("error", description=_ON_UNREACHABLE)


class WorkspaceRequest(_BranchRequest):
    """A grid of platform orientations: phi_y from phi_y[0] to phi_y[1] every step, the same
    for phi_x (the upper bound included when it falls on a step)."""

    phi_y: Pair = Field(description="[angle_unit] (low, high) of phi_y")
    phi_x: Pair = Field(description="[angle_unit] (low, high) of phi_x")
    step: Annotated[Number, Field(gt=0)] = Field(description="[angle_unit] grid spacing")
    max_condition: Annotated[Number, Field(ge=1)] | None = Field(
        None,
        description="[-] the usable region's largest cond(J): the response adds usable (the "
        "reachable poses with cond(J) at most this), its boundary rings and its share; "
        "default: none",
    )


class DynamicsRequest(_BranchRequest):
    model: ModelName = Field("rigid_body", description="dynamics model")
    phi: Pairs = Field(description="[angle_unit] platform orientations (phi_y, phi_x)")
    phi_dot: Pairs = Field(description="[angle_unit/s] platform rates, as many as phi")
    phi_ddot: Pairs = Field(description="[angle_unit/s^2] accelerations, as many as phi")
    gravity: bool = Field(True, strict=True, description="include the gravity torque")


# A ROS joint name as URDF and ros2_control write them.
JointName = Annotated[
    str, Field(strict=True, min_length=1, max_length=128, pattern=r"^[A-Za-z_][A-Za-z0-9_./-]*$")
]


class PlanStart(_Request):
    """The actuators' measured state a plan starts from (a robot in motion)."""

    position: Pair = Field(description="[angle_unit] actuator angles (theta1, theta2)")
    velocity: Pair = Field((0.0, 0.0), description="[angle_unit/s] actuator rates")
    acceleration: Pair = Field(
        (0.0, 0.0),
        description="[angle_unit/s^2] actuator accelerations: matched by the jerk-limited "
        "methods (ruckig, collocation with a jerk limit); the others start with the "
        "acceleration their timing needs",
    )


class PlanRequest(_BranchRequest):
    """A plan through platform-orientation waypoints; see POST /v1/plan."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {  # the paper's eq. 29 segment, time-optimal under 2.5 N m and 2 rad/s
                    "waypoints": [[10, -10], [-10, 10]],
                    "angle_unit": "deg",
                    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
                    "sample_period": 0.05,
                },
                {
                    "waypoints": [[0, 0], [0.1, -0.1], [0.15, 0.05]],
                    "method": "socp",
                    "objective": "peak_torque",
                    "duration": 1.5,
                    "limits": {"torque": [3, 3], "velocity": [2, 2]},
                    "path": "linear",
                    "sample_period": 0.1,
                    "format": "joint_trajectory",
                },
            ]
        }
    )

    waypoints: Annotated[list[Pair], Field(min_length=1, max_length=MAX_WAYPOINTS)] = Field(
        description="[angle_unit] platform orientations (phi_y, phi_x) to pass in order: at "
        "least 2, the first the start; with start, the targets still to reach (at least 1)"
    )
    start: PlanStart | None = Field(
        None,
        description="the actuators' current state: the motion begins at its orientation with "
        "exactly its velocity (and, for the jerk-limited methods, its acceleration); default: "
        "at rest at waypoints[0]",
    )
    method: MethodName = Field(PLAN_DEFAULTS["method"], description="planning method")
    objective: ObjectiveName = Field(
        PLAN_DEFAULTS["objective"],
        description="what the method optimises; each method has its own set",
    )
    duration: Annotated[Number, Field(gt=0, le=MAX_DURATION)] | None = Field(
        None, description="[s] total time, for the objectives that take one (peak_torque, effort)"
    )
    effort_weight: Annotated[Number, Field(ge=0, le=MAX_EFFORT_WEIGHT)] = Field(
        PLAN_DEFAULTS["effort_weight"],
        description="[1/(N^2 m^2)] weight of the integral of |tau|^2 dt in time_effort",
    )
    limits: PlanLimits
    mechanism: PlanMechanism | None = Field(
        None,
        description="default: paper Table 1; mass, radius and cog_height may each be a range "
        "[low, high]",
    )
    model: ModelName = Field(PLAN_DEFAULTS["model"], description="dynamics model")
    drive: PlanDrive | None = Field(
        None,
        description="reflected inertia and friction of each actuator's drive (SI): part of the "
        "returned torque and of what every limit applies to; default: none",
    )
    duty: PlanDuty | None = Field(
        None,
        description="the duty cycle stats.rms_torque and limits.rms_torque are taken over: "
        "the plan, then a rest of dwell at its end pose; default: no rest",
    )
    path: PathKind = Field(
        PLAN_DEFAULTS["path"],
        description="spline: C2 cubic through the waypoints; linear: stop at each",
    )
    sample_period: Annotated[Number, Field(ge=MIN_SAMPLE_PERIOD, le=MAX_SAMPLE_PERIOD)] = Field(
        DEFAULT_SAMPLE_PERIOD, description="[s] period of the returned samples"
    )
    end_on_grid: bool = Field(
        PLAN_DEFAULTS["end_on_grid"],
        strict=True,
        description="round the duration up to a whole number of sample periods by a uniform "
        "slow-down (every limit still holds, verified), so that the last sample lies on a "
        "controller's grid of sample_period; stats.end_on_grid is the factor. Not with a "
        "moving start, start_speed or end_speed",
    )
    gravity: bool = Field(
        PLAN_DEFAULTS["gravity"], strict=True, description="include the gravity torque"
    )
    start_speed: Annotated[Number, Field(ge=0)] = Field(
        PLAN_DEFAULTS["start_speed"],
        description="[angle_unit/s] path speed |d phi / dt| at the first waypoint",
    )
    end_speed: Annotated[Number, Field(ge=0)] = Field(
        PLAN_DEFAULTS["end_speed"], description="[angle_unit/s] path speed at the last waypoint"
    )
    tolerance: Annotated[Number, Field(ge=TOLERANCE_RANGE[0], le=TOLERANCE_RANGE[1])] = Field(
        PLAN_DEFAULTS["tolerance"],
        description="[-] toppra and socp: the returned duration is within this (relative) of "
        "the grid limit of the time-optimal duration along the path; stats.converged_duration "
        "and stats.duration_error_estimate report what was reached",
    )
    time_limit: Annotated[Number, Field(gt=0, le=MAX_TIME_LIMIT)] | None = Field(
        None,
        description="[s] solver budget; default min(30, SPM_MAX_TIME_LIMIT), largest "
        "SPM_MAX_TIME_LIMIT (a server setting, 60 by default: see docs/operations.md)",
    )
    fallback: FallbackPolicy = Field(
        PLAN_DEFAULTS["fallback"],
        description="allow: where the method's own solve fails, another verified motion may be "
        "returned, labelled in the response's fallback member; never: the error instead",
    )
    format: PlanFormat = Field(
        "default",
        description="the JSON body: default (PlanResponse) or joint_trajectory (ROS 2 "
        "trajectory_msgs/msg/JointTrajectory), the latter always SI (REP 103: rad, rad/s, "
        "rad/s^2, N m) whatever angle_unit, the response's Angle-Unit header says rad. CSV, a "
        "picture and a ROS 2 bag are operations of their own: POST /v1/plan.csv, .png, .mcap",
    )
    joint_names: tuple[JointName, JointName] = Field(
        ("actuator1", "actuator2"),
        description="joint names of actuators 1 and 2 in the ROS-shaped outputs "
        "(JointTrajectory, the bag's /joint_trajectory and /joint_states); distinct",
    )

    @field_validator("format", mode="before")
    @classmethod
    def _no_bag_format(cls, value: Any) -> Any:
        """``format: mcap`` refused with where a bag is served: the JSON operation answers JSON
        only, and a schema's refusal of an unknown value would not say where to go."""
        if value == "mcap":
            raise ValueError(
                "format mcap is not a JSON body: a ROS 2 bag is POST /v1/plan.mcap (or POST "
                "/v1/plan with Accept: application/x-mcap)"
            )
        return value


class IKResponse(_Response):
    actuators: list[OutPair | None] = Field(
        description="[angle_unit] (theta1, theta2) of each pose; null where unreachable "
        "(on_unreachable null)"
    )
    angle_unit: AngleUnit
    reachable: list[bool] | None = Field(
        None, description="with on_unreachable null: whether each pose is reachable"
    )


class FKResponse(_Response):
    orientations: list[OutPair] = Field(description="[angle_unit] (phi_y, phi_x) of each pose")
    angle_unit: AngleUnit


class JacobianResponse(_Response):
    jacobian: list[OutMatrix | None] = Field(
        description="[-] J[n][i][j] = d theta_i / d phi_j, the same in rad and deg; null where "
        "unreachable (on_unreachable null)"
    )
    condition_number: list[float | None] = Field(
        description="[-] 2-norm condition number of each J"
    )
    reachable: list[bool] | None = Field(
        None, description="with on_unreachable null: whether each pose is reachable"
    )


class WorkspaceResponse(_Response):
    """The grid's poses, row j and column i being (phi_y[i], phi_x[j])."""

    angle_unit: AngleUnit
    working_mode: WorkingModeName
    phi_y: list[float] = Field(description="[angle_unit] the grid's phi_y, (M,)")
    phi_x: list[float] = Field(description="[angle_unit] the grid's phi_x, (L,)")
    reachable: list[list[bool]] = Field(description="(L, M) whether each pose is reachable")
    condition_number: list[list[float | None]] = Field(
        description="[-] (L, M) 2-norm condition number of J; null where unreachable"
    )
    reason: list[list[str | None]] = Field(
        description="(L, M) why each pose is unreachable (a key of reasons); null where reachable"
    )
    reasons: dict[str, str] = Field(description="what each reason means")
    boundary: list[list[OutPair]] = Field(
        description="[angle_unit] closed rings of (phi_y, phi_x) around the reachable region, "
        "clipped to the grid's box; a hole is a ring of its own (fill them even-odd)"
    )
    reachable_fraction: float = Field(description="[-] share of the grid's poses reachable")
    condition_range: OutPair | None = Field(
        description="[-] least and largest condition number on the grid; null if none reachable"
    )
    max_condition: float | None = Field(
        None, description="[-] the request's max_condition; null without one"
    )
    usable: list[list[bool]] | None = Field(
        None,
        description="(L, M) reachable with cond(J) at most max_condition; null without one",
    )
    usable_boundary: list[list[OutPair]] | None = Field(
        None,
        description="[angle_unit] closed rings around the usable region, like boundary; null "
        "without a max_condition",
    )
    usable_fraction: float | None = Field(
        None, description="[-] share of the grid's poses usable; null without a max_condition"
    )


class DynamicsResponse(_Response):
    torque: list[OutPair] = Field(description="[N m] (tau1, tau2) of each state")


class ActuatorSamples(_Response):
    position: list[OutPair] = Field(description="[angle_unit] (theta1, theta2)")
    velocity: list[OutPair] = Field(description="[angle_unit/s]")
    acceleration: list[OutPair] = Field(description="[angle_unit/s^2]")
    torque: list[OutPair] = Field(description="[N m] (tau1, tau2)")


class PlatformSamples(_Response):
    orientation: list[OutPair] = Field(description="[angle_unit] (phi_y, phi_x)")
    velocity: list[OutPair] = Field(description="[angle_unit/s]")
    acceleration: list[OutPair] = Field(description="[angle_unit/s^2]")


class PlanVerification(_Response):
    """The returned trajectory checked against the request's limits over its whole duration,
    the response's own samples included: every returned value is within these ratios."""

    ok: bool = Field(description="every ratio <= 1 + 1e-6")
    max_torque_ratio: OutPair = Field(description="[-] largest |tau_i| / torque limit_i")
    max_velocity_ratio: OutPair = Field(description="[-] largest |theta_dot_i| / limit_i")
    max_acceleration_ratio: OutPair | None = Field(description="[-] null without the limit")
    max_jerk_ratio: OutPair | None = Field(description="[-] null without the limit")
    max_envelope_ratio: OutPair | None = Field(
        None,
        description="[-] only with limits.torque_speed: per actuator the largest of "
        "(|tau_i| + b |theta_dot_i|) / a over the envelope's segments |tau| <= a - b |theta_dot| "
        "(<= 1: within the envelope)",
    )
    sample_period: float = Field(
        description="[s] largest gap between the times the check evaluates: every knot (both "
        "one-sided values), segments between them at most twice this long, each segment's "
        "midpoint, the peak of the parabola through those three, and every returned sample"
    )
    samples: int = Field(description="[-] states checked, the returned samples included")
    returned_samples: int = Field(description="[-] of those, the samples of this response")
    worst_payload: list[dict[str, float]] | None = Field(
        None,
        description="only with a range of the mechanism's mass, radius or cog_height: per "
        "actuator, the values {mass [kg], radius [m], cog_height [m]} in the ranges where its "
        "torque is largest; the torque ratios are over the whole box",
    )


class PlanStats(_Response):
    """The solver's statistics as the method reports them, and the method's extras: times in s,
    angle-based ones (grid_step, ruckig's kinematic_limits) in the request's angle_unit."""

    model_config = ConfigDict(extra="allow")

    solve_time: float | None = Field(description="[s] wall-clock time of the solve")
    gridpoints: int | None = Field(description="[-] of the discretisation the method used")
    iterations: int | None = Field(description="[-] of the solver")
    objective_value: float | None = Field(description="the objective at the solution")
    solver_status: str | None
    rms_torque: OutPair = Field(
        description="[N m] RMS torque of each actuator over the duty cycle (the plan, then "
        "duty.dwell at rest at its end pose): sqrt((integral of tau^2 dt + tau_static^2 "
        "dwell) / (duration + dwell)); with a payload range, the largest over the whole box"
    )
    rms_worst_payload: list[dict[str, float]] | None = Field(
        None,
        description="with a payload range (mechanism.mass, radius or cog_height as [low, "
        "high]): per actuator, the parameter values (mass [kg], radius [m], cog_height [m]) "
        "where the RMS torque over the box is largest; absent without a range",
    )


class PlanFallback(_Response):
    """What a plan returned instead of its method's own optimum, and why."""

    returned: str = Field(
        description="toppra or toppra_slowed (the toppra plan of the path, as it is or slowed "
        "to the duration), ruckig or ruckig_slowed (the jerk-limited ruckig chain), "
        "uniform_slowdown (the method's plan played slower until every limit held)"
    )
    reason: str = Field(description="why the method's own solve was not returned")


class PlanResponse(_Response):
    """A planned trajectory, sampled every sample_period from 0 and at its end."""

    method: str
    objective: str
    model: str
    angle_unit: AngleUnit
    duration: float = Field(description="[s]")
    waypoint_times: list[float] = Field(description="[s] when each waypoint is passed")
    sample_period: float = Field(description="[s]")
    time: list[float] = Field(description="[s] of each sample")
    actuators: ActuatorSamples
    platform: PlatformSamples
    verification: PlanVerification
    stats: PlanStats
    effort: float = Field(description="[N^2 m^2 s] integral of |tau|^2 dt")
    fallback: PlanFallback | None = Field(
        description="null: the plan is the method's own optimum for the objective; otherwise "
        "the method's solve failed and another verified motion was returned, named here (and "
        "in the X-Plan-Fallback header); stats and the objective's value describe it. A "
        'request with "fallback": "never" gets the error instead (docs/planners.md#fallbacks)'
    )


class Time(_Response):
    """builtin_interfaces/Time: sec + nanosec * 1e-9 [s]."""

    sec: int
    nanosec: int = Field(ge=0, lt=1_000_000_000)


class Header(_Response):
    stamp: Time
    frame_id: str


class JointTrajectoryPoint(_Response):
    positions: OutPair = Field(description="[rad] (theta1, theta2), always SI (REP 103)")
    velocities: OutPair = Field(description="[rad/s], always SI")
    accelerations: OutPair = Field(description="[rad/s^2], always SI")
    effort: OutPair = Field(description="[N m] actuator torques")
    time_from_start: Time = Field(description="the sample's time, to the nanosecond")


class JointTrajectory(_Response):
    """The plan as ROS 2 trajectory_msgs/msg/JointTrajectory (stamp 0: start on receipt),
    always SI (REP 103) whatever the request's angle_unit."""

    header: Header
    joint_names: list[str]
    points: list[JointTrajectoryPoint]


class Health(_Response):
    status: Literal["ok"]


class ParameterInfo(_Response):
    """One mechanism parameter: default (paper Table 1), unit and accepted range, SI."""

    default: float
    default_deg: float | None = Field(description="the default in deg, for angles; else null")
    unit: str
    minimum: float
    maximum: float
    exclusive_minimum: bool
    exclusive_maximum: bool
    description: str


class WorkingModeInfo(_Response):
    leg1: int
    leg2: int


class ServiceMaxima(_Response):
    """The service's maxima for one request (angles, rates, accelerations in SI): not the
    mechanism's physical limits (``planner.trajectory.Limits``, given in a plan request)."""

    max_list_length: int = Field(description="[-] items in each list")
    max_body_bytes: int = Field(description="[B] request body; larger gets 413")
    max_abs_angle: float = Field(description="[rad] |angle| of any pose component")
    max_abs_angle_deg: float = Field(description="[deg] the same in deg")
    max_abs_rate: float = Field(description="[rad/s] |phi_dot| componentwise")
    max_abs_acceleration: float = Field(description="[rad/s^2] |phi_ddot| componentwise")


class MechanismInfo(_Response):
    parameters: dict[str, ParameterInfo]
    units: dict[str, str] = Field(description="SI unit of each request and response member")
    units_deg: dict[str, str] = Field(description="their units with angle_unit = deg")
    angle_units: list[AngleUnit]
    models: list[str]
    default_model: str
    working_modes: dict[str, WorkingModeInfo]
    default_working_mode: WorkingModeName
    limits: ServiceMaxima
