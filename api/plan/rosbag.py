"""A plan as a ROS 2 bag: one MCAP file (rosbag2, CDR), for ``ros2 bag play``, Foxglove, RViz.

``as_mcap(result)`` writes, with rosbags (its MCAP writer and its typestore of the standard ROS 2
message definitions, STORE):

    /joint_trajectory  trajectory_msgs/msg/JointTrajectory   the whole plan, one message at t = 0
    /joint_states      sensor_msgs/msg/JointState            one per sample, stamped at its time
    /tf                tf2_msgs/msg/TFMessage                 BASE_FRAME -> PLATFORM_FRAME, one per
                                                              sample: R = Ry(phi_y) Rx(phi_x)

Everything is SI (REP 103) whatever the request's angle_unit: rad, rad/s, rad/s^2, N m. Stamps
(``header.stamp``, ``time_from_start``) and log times are the sample times rounded to the
nanosecond (ROS time's resolution, api.plan.render.ros_times), counted from ``start`` [ns];
JointTrajectory's own ``header.stamp`` is 0 ("start on receipt"). Sample k's time is exactly
k x sample_period, the last one the duration (planner.sampling.sample_times).
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from api.plan.render import JOINT_NAMES, MCAP_MEDIA_TYPE, NANOSECONDS, ros_times
from api.plan.result import PlanResult

__all__ = [
    "BASE_FRAME",
    "JOINT_STATES_TOPIC",
    "JOINT_TRAJECTORY_TOPIC",
    "MCAP_MEDIA_TYPE",
    "PLATFORM_FRAME",
    "STORE",
    "TF_TOPIC",
    "as_mcap",
    "platform_quaternions",
    "typestore",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]  # [ns]

STORE = Stores.ROS2_HUMBLE  # message definitions of Humble, unchanged through Jazzy for these
JOINT_TRAJECTORY_TOPIC = "/joint_trajectory"
JOINT_STATES_TOPIC = "/joint_states"
TF_TOPIC = "/tf"
BASE_FRAME = "base"  # fixed frame at the spherical centre, Z up
PLATFORM_FRAME = "platform"  # the moving platform, rotated by R = Ry(phi_y) Rx(phi_x)

_TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
_POINT = "trajectory_msgs/msg/JointTrajectoryPoint"
_JOINT_STATE = "sensor_msgs/msg/JointState"
_TF = "tf2_msgs/msg/TFMessage"


def typestore() -> Typestore:
    """The standard ROS 2 message definitions (STORE) the bag is written with."""
    return get_typestore(STORE)


def platform_quaternions(phi: FloatArray) -> FloatArray:
    """Unit quaternions (N, 4) ``(x, y, z, w)`` of R = Ry(phi_y) Rx(phi_x), phi (N, 2) [rad].

    q = q_y(phi_y) q_x(phi_x), the Hamilton product of the two axis rotations; w >= 0.
    """
    half = np.asarray(phi, dtype=float).reshape(-1, 2) / 2.0
    cy, sy = np.cos(half[:, 0]), np.sin(half[:, 0])
    cx, sx = np.cos(half[:, 1]), np.sin(half[:, 1])
    return np.stack([cy * sx, sy * cx, -sy * sx, cy * cx], axis=1)


def _stamp(store: Typestore, kind: str, ns: int) -> Any:
    """builtin_interfaces/msg/Time or Duration of ``ns`` nanoseconds."""
    sec, nanosec = divmod(int(ns), NANOSECONDS)
    return store.types[f"builtin_interfaces/msg/{kind}"](sec=sec, nanosec=nanosec)


def _header(store: Typestore, ns: int, frame_id: str = "") -> Any:
    return store.types["std_msgs/msg/Header"](stamp=_stamp(store, "Time", ns), frame_id=frame_id)


def _trajectory(
    store: Typestore, result: PlanResult, names: Sequence[str], offsets: IntArray
) -> Any:
    """The whole plan as one JointTrajectory: SI, ``time_from_start`` of each sample."""
    s = result.sample
    point = store.types[_POINT]
    points = [
        point(
            positions=np.array(p),
            velocities=np.array(v),
            accelerations=np.array(a),
            effort=np.array(e),
            time_from_start=_stamp(store, "Duration", t),
        )
        for p, v, a, e, t in zip(
            s.theta, s.theta_dot, s.theta_ddot, s.torque, offsets.tolist(), strict=True
        )
    ]
    return store.types[_TRAJECTORY](
        header=_header(store, 0), joint_names=list(names), points=points
    )


def as_mcap(
    result: PlanResult,
    joint_names: Sequence[str] = JOINT_NAMES,
    start: int = 0,
) -> bytes:
    """The plan as the bytes of one rosbag2 MCAP file (zstd chunks): the topics above.

    ``joint_names``: the two actuators' joint names; ``start`` [ns]: the time of sample 0 in
    the stamps and log times (default 0, the epoch: players replay relative times).
    """
    store = typestore()
    s = result.sample
    offsets = ros_times(s.time)
    stamps = (offsets + int(start)).tolist()
    names = list(joint_names)
    quaternions = platform_quaternions(s.phi).tolist()
    joint_state = store.types[_JOINT_STATE]
    transform_stamped = store.types["geometry_msgs/msg/TransformStamped"]
    transform = store.types["geometry_msgs/msg/Transform"]
    vector = store.types["geometry_msgs/msg/Vector3"]
    quaternion = store.types["geometry_msgs/msg/Quaternion"]
    tf_message = store.types[_TF]
    origin = vector(x=0.0, y=0.0, z=0.0)
    with tempfile.TemporaryDirectory(prefix="spm-bag-") as folder:
        path = Path(folder) / "plan"
        writer = Writer(path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in (
            ("method", result.method),
            ("objective", result.objective),
            ("model", result.model),
            ("duration", repr(result.duration)),
            ("sample_period", repr(result.sample_period)),
        ):
            writer.set_custom_data(f"spm_planner.{key}", value)
        with writer:
            trajectory = writer.add_connection(JOINT_TRAJECTORY_TOPIC, _TRAJECTORY, typestore=store)
            states = writer.add_connection(JOINT_STATES_TOPIC, _JOINT_STATE, typestore=store)
            tf = writer.add_connection(TF_TOPIC, _TF, typestore=store)
            message = _trajectory(store, result, names, offsets)
            writer.write(trajectory, int(start), store.serialize_cdr(message, _TRAJECTORY))
            for n, ns in enumerate(stamps):
                state = joint_state(
                    header=_header(store, ns),
                    name=names,
                    position=s.theta[n].copy(),
                    velocity=s.theta_dot[n].copy(),
                    effort=s.torque[n].copy(),
                )
                writer.write(states, ns, store.serialize_cdr(state, _JOINT_STATE))
                x, y, z, w = quaternions[n]
                pose = transform_stamped(
                    header=_header(store, ns, BASE_FRAME),
                    child_frame_id=PLATFORM_FRAME,
                    transform=transform(
                        translation=origin, rotation=quaternion(x=x, y=y, z=z, w=w)
                    ),
                )
                writer.write(tf, ns, store.serialize_cdr(tf_message(transforms=[pose]), _TF))
        return (path / "plan.mcap").read_bytes()
