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
from api.schemas.base import Number, _Request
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
if TYPE_CHECKING:  # for the type checker; at run time ``__getattr__`` imports them
    from api.schemas.responses import (
        DynamicsResponse,
        FKResponse,
        Health,
        IKResponse,
        JacobianResponse,
        JointTrajectory,
        MechanismInfo,
        PlanResponse,
        WorkspaceResponse,
    )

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


# The response bodies live in api.schemas.responses, imported when one is first named here:
# their names, the one list of them (that module's ``__all__``).
_RESPONSES = frozenset(
    {
        "ActuatorSamples",
        "DynamicsResponse",
        "FKResponse",
        "Header",
        "Health",
        "IKResponse",
        "JacobianResponse",
        "JointTrajectory",
        "JointTrajectoryPoint",
        "MechanismInfo",
        "ParameterInfo",
        "PlanFallback",
        "PlanResponse",
        "PlanStats",
        "PlanVerification",
        "PlatformSamples",
        "ServiceMaxima",
        "Time",
        "WorkingModeInfo",
        "WorkspaceResponse",
    }
)


def __getattr__(name: str) -> Any:
    """A response body's class (api.schemas.responses, imported at the first asked for)."""
    if name in _RESPONSES:
        from api.schemas import responses

        return getattr(responses, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
