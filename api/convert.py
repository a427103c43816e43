"""Request schemas to planner inputs (SI numpy arrays, Mechanism, WorkingMode) and back.

Degrees exist only here: a request with ``angle_unit = "deg"`` is converted to rad on the way in
and its results back to deg on the way out. The service's limits (``api.limits``) are checked
after conversion, so a huge number in either unit is refused by name and index.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from api.limits import (
    MAX_ABS_ACCELERATION,
    MAX_ABS_ANGLE,
    MAX_ABS_JERK,
    MAX_ABS_RATE,
    MAX_SAMPLES,
)
from api.schemas import AngleUnit, MechanismOverrides, PlanRequest, WorkingModeName
from api.settings import Settings
from planner import InvalidInput, Mechanism, WorkingMode
from planner.model.mechanism import PARAMETERS
from planner.problem import validate_objective
from planner.sampling import require_sample_count as require_samples_within
from planner.sampling import sample_count, sample_times  # re-exported: api.plan.worker, render
from planner.trajectory import Limits

FloatArray = NDArray[np.float64]
# How a plan's response is rendered; the ROS-shaped ones (ROS_OUTPUTS) are SI whatever the unit.
Output = Literal["json", "joint_trajectory", "csv", "png", "mcap"]
ROS_OUTPUTS: tuple[Output, ...] = ("joint_trajectory", "mcap")  # REP 103: rad, rad/s, N m

__all__ = [
    "ANGLE_PARAMETERS",
    "RAD_PER_UNIT",
    "ROS_OUTPUTS",
    "WORKING_MODES",
    "Output",
    "PlanJob",
    "angles_from_si",
    "limit_pair_to_si",
    "mechanism",
    "pairs_to_si",
    "plan_job",
    "require_equal_lengths",
    "require_finite",
    "require_sample_count",
    "sample_count",
    "sample_times",
    "scalar_to_si",
    "working_mode",
]

# The mechanism parameters that are angles (alpha1, alpha2, beta).
ANGLE_PARAMETERS = tuple(name for name, spec in PARAMETERS.items() if spec.unit == "rad")
WORKING_MODES: dict[WorkingModeName, WorkingMode] = {
    "positive": WorkingMode(1, 1),
    "negative": WorkingMode(-1, -1),
}
RAD_PER_UNIT: dict[AngleUnit, float] = {"rad": 1.0, "deg": math.pi / 180.0}  # [rad/unit]


def pairs_to_si(
    values: Sequence[tuple[float, float]], unit: AngleUnit, field: str, limit: float, si: str
) -> FloatArray:
    """``values`` (N, 2) in ``unit`` [-, /s or /s^2] as rad-based SI, each within ``limit``.

    ``si`` names the SI unit of ``limit`` ("rad", "rad/s", "rad/s^2") for the message.
    """
    scale = RAD_PER_UNIT[unit]
    array = np.asarray(values, dtype=float).reshape(-1, 2) * scale
    bad = np.flatnonzero(~(np.abs(array) <= limit).all(axis=1))
    if bad.size:
        i = int(bad[0])
        shown = si.replace("rad", unit, 1)
        raise InvalidInput(
            f"{field}[{i}] = {list(values[i])} {shown} is outside the service's limit "
            f"|value| <= {limit / scale:.6g} {shown}",
            field=field,
            index=i,
        )
    return array


def angles_from_si(array: FloatArray, unit: AngleUnit) -> list[tuple[float, float]]:
    """(N, 2) rad-based values as a list of pairs in ``unit``."""
    scaled = np.asarray(array, dtype=float) / RAD_PER_UNIT[unit]
    return [(float(a), float(b)) for a, b in scaled.tolist()]


def mechanism(overrides: MechanismOverrides | None, unit: AngleUnit) -> Mechanism:
    """Table 1 with the given parameters replaced (alpha1, alpha2, beta in ``unit``).

    Mechanism's own checks raise InvalidInput naming ``mechanism`` or ``mechanism.<name>``.
    """
    if overrides is None:
        return Mechanism()
    values = overrides.model_dump(exclude_none=True)
    for name in ANGLE_PARAMETERS:
        if name in values:
            values[name] *= RAD_PER_UNIT[unit]
    return Mechanism(**values)


def working_mode(name: WorkingModeName) -> WorkingMode:
    return WORKING_MODES[name]


def require_equal_lengths(reference: str, lengths: dict[str, int]) -> None:
    """Every list named in ``lengths`` has as many items as the one named ``reference``."""
    expected = lengths[reference]
    for field, length in lengths.items():
        if length != expected:
            raise InvalidInput(
                f"{field} has {length} items but {reference} has {expected}: "
                "they must have equal lengths",
                field=field,
                index=min(length, expected),
            )


def require_finite(array: FloatArray, what: str, field: str) -> None:
    """Refuse a result with a non-finite row, naming the input row it came from."""
    bad = np.flatnonzero(~np.isfinite(array).reshape(len(array), -1).all(axis=1))
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(
            f"the {what} of {field}[{i}] is not finite: the input is at or too near a "
            "singularity of the mechanism",
            field=field,
            index=i,
        )


def scalar_to_si(value: float, unit: AngleUnit, field: str, limit: float, si: str) -> float:
    """``value`` in ``unit`` (per s, per s^2 ...) as rad-based SI, at most ``limit`` [``si``]."""
    scale = RAD_PER_UNIT[unit]
    converted = float(value) * scale
    if not abs(converted) <= limit:
        shown = si.replace("rad", unit, 1)
        raise InvalidInput(
            f"{field} = {value} {shown} is outside the service's limit "
            f"|value| <= {limit / scale:.6g} {shown}",
            field=field,
        )
    return converted


def limit_pair_to_si(
    values: tuple[float, float], unit: AngleUnit, field: str, limit: float, si: str
) -> tuple[float, float]:
    """A per-actuator limit (2,) in ``unit`` as SI, each at most ``limit`` [``si``]; an error
    names the actuator in ``index`` (0 or 1)."""
    scale = RAD_PER_UNIT[unit]
    converted = (float(values[0]) * scale, float(values[1]) * scale)
    for i, v in enumerate(converted):
        if not abs(v) <= limit:
            shown = si.replace("rad", unit, 1)
            raise InvalidInput(
                f"{field}[{i}] (actuator {i + 1}) = {values[i]} {shown} is outside the "
                f"service's limit {limit / scale:.6g} {shown}",
                field=field,
                index=i,
            )
    return converted


@dataclass(frozen=True)
class PlanJob:
    """One plan, SI units: the arguments of ``planner.plan.plan`` and how to render it."""

    waypoints: FloatArray  # (K, 2) [rad]
    limits: Limits  # [N m], [rad/s], [rad/s^2], [rad/s^3]
    method: str
    objective: str
    model: str
    mech: Mechanism
    mode: WorkingMode
    path: str
    duration: float | None  # [s]
    effort_weight: float  # [1/(N^2 m^2)]
    start_speed: float  # [rad/s]
    end_speed: float  # [rad/s]
    gravity: bool
    time_limit: float  # [s]
    sample_period: float  # [s]
    tolerance: float  # [-] relative accuracy of a path method's duration
    angle_unit: Literal["rad", "deg"]
    output: Output
    joint_names: tuple[str, str] = ("actuator1", "actuator2")  # of the ROS-shaped outputs


def require_sample_count(duration: float, period: float, what: str) -> None:
    """Refuse, naming ``sample_period``, a sampling of more than MAX_SAMPLES samples."""
    require_samples_within(duration, period, what, MAX_SAMPLES)


def plan_job(body: PlanRequest, settings: Settings, output: Output) -> PlanJob:
    """The SI job of a plan request, after the checks that need no solve.

    Checked here: the method's objectives (``planner.problem.validate_objective``),
    ``time_limit`` against the service's setting, a requested duration's sample count, distinct
    joint names, every angle-based number against the service's limits (after conversion), the
    limits and the mechanism.
    """
    validate_objective(body.objective, body.method)
    time_limit = settings.default_time_limit if body.time_limit is None else body.time_limit
    if time_limit > settings.max_time_limit:
        raise InvalidInput(
            f"time_limit = {time_limit:g} s is above this service's limit of "
            f"{settings.max_time_limit:g} s",
            field="time_limit",
        )
    if body.duration is not None:
        require_sample_count(body.duration, body.sample_period, "the requested duration")
    if body.joint_names[0] == body.joint_names[1]:
        raise InvalidInput(
            f"joint_names[1] = {body.joint_names[1]!r} repeats joint_names[0]: the two "
            "actuators need distinct joint names",
            field="joint_names",
            index=1,
        )
    unit = body.angle_unit
    lim = body.limits
    limits = Limits(
        torque=lim.torque,
        velocity=limit_pair_to_si(lim.velocity, unit, "limits.velocity", MAX_ABS_RATE, "rad/s"),
        acceleration=None
        if lim.acceleration is None
        else limit_pair_to_si(
            lim.acceleration, unit, "limits.acceleration", MAX_ABS_ACCELERATION, "rad/s^2"
        ),
        jerk=None
        if lim.jerk is None
        else limit_pair_to_si(lim.jerk, unit, "limits.jerk", MAX_ABS_JERK, "rad/s^3"),
    )
    return PlanJob(
        waypoints=pairs_to_si(body.waypoints, unit, "waypoints", MAX_ABS_ANGLE, "rad"),
        limits=limits,
        method=body.method,
        objective=body.objective,
        model=body.model,
        mech=mechanism(body.mechanism, unit),
        mode=working_mode(body.working_mode),
        path=body.path,
        duration=body.duration,
        effort_weight=body.effort_weight,
        start_speed=scalar_to_si(body.start_speed, unit, "start_speed", MAX_ABS_RATE, "rad/s"),
        end_speed=scalar_to_si(body.end_speed, unit, "end_speed", MAX_ABS_RATE, "rad/s"),
        gravity=body.gravity,
        time_limit=time_limit,
        tolerance=float(body.tolerance),
        sample_period=body.sample_period,
        angle_unit=unit,
        output=output,
        joint_names=body.joint_names,
    )
