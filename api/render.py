"""A plan's result (``api.result.PlanResult``, SI) as the bodies of ``POST /v1/plan``.

Three shapes here: ``as_json`` (the default, ``api.schemas.PlanResponse``),
``as_joint_trajectory`` (ROS 2 ``trajectory_msgs/msg/JointTrajectory``,
``api.schemas.JointTrajectory``) and ``as_csv`` (``Accept: text/csv``: one row per sample, a
header naming each column and its unit); the ROS 2 bag is api.rosbag's ``as_mcap``.

Units: the JSON and the CSV give every angle, rate and angular acceleration in the request's
``angle_unit``, statistics included (ANGLE_STATS); time [s], torque [N m] and effort
[N^2 m^2 s] are SI in every unit. ROS-shaped outputs (JointTrajectory, the bag) are SI whatever
the request's unit (REP 103): rad, rad/s, rad/s^2, N m. Numbers print shortest-exact (repr):
sample k's time is k x sample_period exactly (api.convert.sample_times), the last the duration.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from api.convert import RAD_PER_UNIT
from api.result import PlanResult
from api.schemas import AngleUnit

__all__ = [
    "ANGLE_STATS",
    "CSV_COLUMNS",
    "CSV_MEDIA_TYPE",
    "JOINT_NAMES",
    "NANOSECONDS",
    "PNG_MEDIA_TYPE",
    "STATS_KEYS",
    "as_csv",
    "as_joint_trajectory",
    "as_json",
    "csv_header",
    "ros_times",
]

FloatArray = NDArray[np.float64]
PNG_MEDIA_TYPE = "image/png"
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
    """(N, 2) values as lists, angle-based ones in ``unit``."""
    array = _angles(values, unit) if unit is not None else np.asarray(values, dtype=float)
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


def as_json(result: PlanResult, unit: AngleUnit) -> dict[str, Any]:
    """The default body: ``api.schemas.PlanResponse``."""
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
        },
        "stats": _stats(result.stats, unit),
        "effort": result.effort,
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
    [rad/s^2], effort [N m], ``time_from_start`` the sample's time in sec + nanosec; stamp 0."""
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
    """``Accept: text/csv``: the header, then one row per sample (CSV_COLUMNS), LF line ends."""
    s = result.sample
    columns = []
    for _, field, index, si in CSV_COLUMNS:
        values = np.asarray(getattr(s, field), dtype=float)
        column = values if index is None else values[:, index]
        columns.append(column / RAD_PER_UNIT[unit] if "rad" in si else column)
    rows = np.stack(columns, axis=1).tolist()
    lines = [csv_header(unit), *(",".join(map(repr, row)) for row in rows)]
    return "\n".join(lines) + "\n"
