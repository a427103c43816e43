"""The service's response bodies (``api.schemas`` re-exports them, imported when first named).

Their own module so that a one-shot ``spm-planner plan``, which validates a request and writes
a body rendered without them (api.plan.render), does not build their classes: 19 pydantic
classes, about 10 ms of its start (``python -X importtime``; benchmarks.perf.cli times it).
"""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field

from api.schemas import _RESPONSES, AngleUnit, OutMatrix, OutPair, WorkingModeName
from api.schemas.base import _Response

__all__ = sorted(_RESPONSES)  # the one list of their names is api.schemas'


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
