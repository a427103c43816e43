"""A plan's result (``api.plan.result.PlanResult``, SI) as the bodies of ``POST /v1/plan``.

Three shapes here: ``as_json`` (the default, ``api.schemas.PlanResponse``),
``as_joint_trajectory`` (ROS 2 ``trajectory_msgs/msg/JointTrajectory``,
``api.schemas.JointTrajectory``) and ``as_csv`` (``Accept: text/csv``: one row per sample, a
header naming each column and its unit); the ROS 2 bag is api.plan.rosbag's ``as_mcap``.

Units: the JSON and the CSV give every angle, rate and angular acceleration in the request's
``angle_unit``, statistics included (ANGLE_STATS); time [s], torque [N m] and effort
[N^2 m^2 s] are SI in every unit. ROS-shaped outputs (JointTrajectory, the bag) are SI whatever
the request's unit (REP 103): rad, rad/s, rad/s^2, N m. Numbers print shortest-exact: the
fewest digits that parse back to the very double (Python's repr, or orjson's, which writes the
same digits and differs only in writing |x| < 1e-4 without an exponent, 0.00001 for 1e-05); sample
k's time is k x sample_period exactly (planner.sampling.sample_times), the last the duration.

Speed (eq. 30 circle, 1227 samples at 1 kHz, on a loaded 2-core machine; see json_bytes and
as_csv): the JSON body in 2.0 ms with orjson instead of 18 ms with json.dumps, the CSV in
about 2 ms instead of 16 ms (repr of every float in Python).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np
import orjson
from numpy.typing import ArrayLike, NDArray

from api.convert import RAD_PER_UNIT
from api.plan.result import PlanResult
from api.schemas import AngleUnit

__all__ = [
    "ANGLE_STATS",
    "CSV_COLUMNS",
    "CSV_MEDIA_TYPE",
    "JOINT_NAMES",
    "MCAP_MEDIA_TYPE",
    "NANOSECONDS",
    "PNG_MEDIA_TYPE",
    "STATS_KEYS",
    "as_csv",
    "as_joint_trajectory",
    "as_json",
    "csv_header",
    "json_bytes",
    "ros_times",
]

FloatArray = NDArray[np.float64]
PNG_MEDIA_TYPE = "image/png"
MCAP_MEDIA_TYPE = "application/x-mcap"  # a ROS 2 bag, written by api.plan.rosbag
CSV_MEDIA_TYPE = "text/csv; charset=utf-8"
JOINT_NAMES = ("actuator1", "actuator2")
NANOSECONDS = 1_000_000_000  # per second
STATS_KEYS = ("solve_time", "gridpoints", "iterations", "objective_value", "solver_status")
_INTEGER_STATS = ("gridpoints", "iterations")
# The statistics that are angle-based, by key path, and their SI unit: in the request's unit in
# the JSON like every other angle ("rad" becomes angle_unit).
ANGLE_STATS: tuple[tuple[tuple[str, ...], str], ...] = (
    (("grid_step",), "rad"),  # path-parameter step, s being chord length in phi
    (("kinematic_limits", "velocity"), "rad/s"),  # ruckig's, after torque scaling
    (("kinematic_limits", "acceleration"), "rad/s^2"),
    (("kinematic_limits", "jerk"), "rad/s^3"),
)

# (column name, TrajectorySample field, its column or None, SI unit; "rad" becomes angle_unit)
CSV_COLUMNS: tuple[tuple[str, str, int | None, str], ...] = (
    ("time", "time", None, "s"),
    ("theta1", "theta", 0, "rad"),
    ("theta2", "theta", 1, "rad"),
    ("theta1_dot", "theta_dot", 0, "rad/s"),
    ("theta2_dot", "theta_dot", 1, "rad/s"),
    ("theta1_ddot", "theta_ddot", 0, "rad/s^2"),
    ("theta2_ddot", "theta_ddot", 1, "rad/s^2"),
    ("tau1", "torque", 0, "N m"),
    ("tau2", "torque", 1, "N m"),
    ("phi_y", "phi", 0, "rad"),
    ("phi_x", "phi", 1, "rad"),
    ("phi_y_dot", "phi_dot", 0, "rad/s"),
    ("phi_x_dot", "phi_dot", 1, "rad/s"),
    ("phi_y_ddot", "phi_ddot", 0, "rad/s^2"),
    ("phi_x_ddot", "phi_ddot", 1, "rad/s^2"),
)


def _angles(values: FloatArray, unit: AngleUnit) -> FloatArray:
    return np.asarray(values, dtype=float) / RAD_PER_UNIT[unit]


def _pairs(values: FloatArray, unit: AngleUnit | None = None) -> list[list[float]]:
    """(N, 2) values as lists, angle-based ones in ``unit``; ValueError if one is not finite
    (a huge angle in rad can overflow in deg)."""
    array = _angles(values, unit) if unit is not None else np.asarray(values, dtype=float)
    if not np.isfinite(array).all():
        raise ValueError("Out of range float values are not JSON compliant")
    rows: list[list[float]] = array.tolist()
    return rows


def _pair(values: tuple[float, float] | None) -> list[float] | None:
    return None if values is None else [float(values[0]), float(values[1])]


def _stats_in_unit(stats: dict[str, Any], unit: AngleUnit) -> None:
    """Convert, in place, the ANGLE_STATS present in ``stats`` from SI to ``unit``."""
    for path, _ in ANGLE_STATS:
        holder: Any = stats
        for key in path[:-1]:
            holder = holder.get(key) if isinstance(holder, dict) else None
        if not isinstance(holder, dict) or holder.get(path[-1]) is None:
            continue
        value = _angles(np.asarray(holder[path[-1]], dtype=float), unit)
        holder[path[-1]] = value.tolist()


def _stats(stats: dict[str, Any], unit: AngleUnit) -> dict[str, Any]:
    """The library's stats with the common keys always present (null when a method has none),
    angle-based ones in ``unit``."""
    stats = copy.deepcopy(stats)
    _stats_in_unit(stats, unit)
    out = {key: stats.get(key) for key in STATS_KEYS}
    for key in _INTEGER_STATS:
        value = out[key]
        if isinstance(value, float):
            out[key] = int(value)
    if out["solver_status"] is not None:
        out["solver_status"] = str(out["solver_status"])
    out.update((k, v) for k, v in stats.items() if k not in STATS_KEYS)
    return out


def _require_finite(result: PlanResult) -> None:
    """Refuse (ValueError, as ``json.dumps(allow_nan=False)`` did) a NaN or an infinity among
    the numbers that do not pass through _pairs (which checks its own): JSON has none, and
    json_bytes would write them as null. The statistics are finite by construction
    (planner.plain makes non-finite floats None)."""
    v = result.verification
    ratios = (
        v.max_torque_ratio,
        v.max_velocity_ratio,
        v.max_acceleration_ratio,
        v.max_jerk_ratio,
        v.max_envelope_ratio,
    )
    arrays: list[ArrayLike] = [result.sample.time, result.waypoint_times]
    arrays += [[result.duration, result.sample_period, result.effort, v.sample_period]]
    arrays += [pair for pair in ratios if pair is not None]
    for values in arrays:
        if not np.isfinite(np.asarray(values, dtype=float)).all():
            raise ValueError("Out of range float values are not JSON compliant")


def json_bytes(body: Any) -> bytes:
    """``body`` (plain data: dict, list, str, int, float, bool, None) as compact JSON, UTF-8.

    orjson, not json.dumps: the eq. 30 circle's 1227-sample body in 0.6 ms instead of 16.8 ms
    (json.dumps formats each float through Python's repr; measured in one run). Floats are
    shortest round-trip exact, like repr; non-ASCII text is written as UTF-8, not \\u escapes.
    orjson writes a NaN or an infinity as null: the renderers refuse those first
    (_require_finite).
    """
    return orjson.dumps(body)


def as_json(result: PlanResult, unit: AngleUnit) -> dict[str, Any]:
    """The default body: ``api.schemas.PlanResponse``. ValueError if a number is not finite."""
    _require_finite(result)
    s, v = result.sample, result.verification
    return {
        "method": result.method,
        "objective": result.objective,
        "model": result.model,
        "angle_unit": unit,
        "duration": result.duration,
        "waypoint_times": np.asarray(result.waypoint_times, dtype=float).tolist(),
        "sample_period": result.sample_period,
        "time": np.asarray(s.time, dtype=float).tolist(),
        "actuators": {
            "position": _pairs(s.theta, unit),
            "velocity": _pairs(s.theta_dot, unit),
            "acceleration": _pairs(s.theta_ddot, unit),
            "torque": _pairs(s.torque),
        },
        "platform": {
            "orientation": _pairs(s.phi, unit),
            "velocity": _pairs(s.phi_dot, unit),
            "acceleration": _pairs(s.phi_ddot, unit),
        },
        "verification": {
            "ok": bool(v.ok),
            "max_torque_ratio": _pair(v.max_torque_ratio),
            "max_velocity_ratio": _pair(v.max_velocity_ratio),
            "max_acceleration_ratio": _pair(v.max_acceleration_ratio),
            "max_jerk_ratio": _pair(v.max_jerk_ratio),
            "sample_period": float(v.sample_period),
            "samples": int(v.samples),
            "returned_samples": int(v.returned_samples),
            **({} if v.worst_payload is None else {"worst_payload": list(v.worst_payload)}),
            **(
                {}
                if v.max_envelope_ratio is None
                else {"max_envelope_ratio": _pair(v.max_envelope_ratio)}
            ),
        },
        "stats": _stats(result.stats, unit),
        "effort": result.effort,
        "fallback": None
        if result.fallback is None
        else {"returned": result.fallback, "reason": str(result.stats.get("fallback_reason", ""))},
    }


def ros_times(seconds: FloatArray) -> NDArray[np.int64]:
    """Times (N,) [s] as integer nanoseconds (N,), rounded to the nearest: ROS time's
    resolution (builtin_interfaces Time and Duration: sec + nanosec)."""
    return np.rint(np.asarray(seconds, dtype=float) * NANOSECONDS).astype(np.int64)


def as_joint_trajectory(
    result: PlanResult, joint_names: Sequence[str] = JOINT_NAMES
) -> dict[str, Any]:
    """``format: joint_trajectory``: the samples as a trajectory_msgs/msg/JointTrajectory, SI
    whatever the request's unit (REP 103): positions [rad], velocities [rad/s], accelerations
    [rad/s^2], effort [N m], ``time_from_start`` the sample's time in sec + nanosec; stamp 0.
    ValueError if a number is not finite."""
    _require_finite(result)
    s = result.sample
    sec, nanosec = np.divmod(ros_times(s.time), NANOSECONDS)
    columns = zip(
        _pairs(s.theta),
        _pairs(s.theta_dot),
        _pairs(s.theta_ddot),
        _pairs(s.torque),
        sec.tolist(),
        nanosec.tolist(),
        strict=True,
    )
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
        "joint_names": list(joint_names),
        "points": [
            {
                "positions": p,
                "velocities": v,
                "accelerations": a,
                "effort": e,
                "time_from_start": {"sec": t_sec, "nanosec": t_ns},
            }
            for p, v, a, e, t_sec, t_ns in columns
        ],
    }


def csv_header(unit: AngleUnit) -> str:
    """``time [s],theta1 [rad],...``: every column with its unit."""
    return ",".join(f"{name} [{si.replace('rad', unit)}]" for name, _, _, si in CSV_COLUMNS)


def as_csv(result: PlanResult, unit: AngleUnit) -> str:
    """``Accept: text/csv``: the header, then one row per sample (CSV_COLUMNS), LF line ends.

    Each number shortest round-trip exact. The rows are orjson's (N, 15) array, "[[a,b],[c,d]]",
    with its brackets turned into line ends (a float's text has neither brackets nor commas):
    about 2 ms for the circle's 1227 rows instead of 16 ms of repr per float. A non-finite value
    (which orjson would write as null) keeps the repr path: nan, inf.
    """
    s = result.sample
    columns = []
    for _, field, index, si in CSV_COLUMNS:
        values = np.asarray(getattr(s, field), dtype=float)
        column = values if index is None else values[:, index]
        columns.append(column / RAD_PER_UNIT[unit] if "rad" in si else column)
    table = np.ascontiguousarray(np.stack(columns, axis=1), dtype=np.float64)
    if not np.isfinite(table).all():
        lines = [csv_header(unit), *(",".join(map(repr, row)) for row in table.tolist())]
        return "\n".join(lines) + "\n"
    text = orjson.dumps(table, option=orjson.OPT_SERIALIZE_NUMPY)
    rows = text[2:-2].replace(b"],[", b"\n").decode("ascii") if len(table) else ""
    return f"{csv_header(unit)}\n{rows}\n" if rows else f"{csv_header(unit)}\n"
