"""api.plan.rosbag: the plan as a ROS 2 MCAP bag, read back with rosbags' reader and typestore.

One small plan (3 waypoints, toppra, 10 ms samples) is written once; every message is
deserialized with the standard ROS 2 definitions and compared with the plan's arrays.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from api.plan.render import ros_times
from api.plan.result import PlanResult
from api.plan.rosbag import (
    BASE_FRAME,
    JOINT_STATES_TOPIC,
    JOINT_TRAJECTORY_TOPIC,
    PLATFORM_FRAME,
    TF_TOPIC,
    as_mcap,
    platform_quaternions,
    typestore,
)
from planner.model.rotations import AXIS_X, AXIS_Y, axis_rotation
from planner.plain import plain
from planner.planning import plan
from planner.problem import PlanInput
from planner.sampling import sample_times
from planner.trajectory import Limits

WAYPOINTS = np.radians([[10.0, -10.0], [0.0, 5.0], [-10.0, 10.0]])  # [rad]
LIMITS = Limits(torque=(2.5, 2.5), velocity=(2.0, 2.0))
PERIOD = 0.01  # [s]
SAME = 1e-12  # the bag holds the plan's own doubles: equal to this (absolute, SI)
HALF_NANOSECOND = 0.5e-9  # [s] a stamp is its time rounded to the nanosecond
NAMES = ("spm_joint_a", "spm_joint_b")


@pytest.fixture(scope="module")
def result() -> PlanResult:
    trajectory = plan(PlanInput(WAYPOINTS, LIMITS, method="toppra"))
    return PlanResult(
        method=trajectory.method,
        objective=trajectory.objective,
        model=trajectory.model,
        duration=trajectory.duration,
        waypoint_times=np.asarray(trajectory.waypoint_times),
        sample_period=PERIOD,
        sample=trajectory.at(sample_times(trajectory.duration, PERIOD)),
        verification=trajectory.verify(LIMITS),
        stats=plain(trajectory.stats),
        effort=trajectory.effort(),
    )


def read_bag(data: bytes, folder: Path) -> dict[str, list[tuple[int, Any]]]:
    """Every message of an MCAP file, deserialized, by topic: (log time [ns], message)."""
    path = folder / "plan.mcap"
    path.write_bytes(data)
    store = typestore()
    out: dict[str, list[tuple[int, Any]]] = {}
    with Reader(path) as reader:
        for connection, timestamp, raw in reader.messages():
            message = store.deserialize_cdr(raw, connection.msgtype)
            out.setdefault(connection.topic, []).append((timestamp, message))
    return out


@pytest.fixture(scope="module")
def bag(result: PlanResult, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    return read_bag(as_mcap(result, NAMES), tmp_path_factory.mktemp("bag"))


def stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def test_topics_types_and_counts(result: PlanResult, tmp_path: Path) -> None:
    path = tmp_path / "plan.mcap"
    path.write_bytes(as_mcap(result))
    with Reader(path) as reader:
        found = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        assert reader.start_time == 0  # end_time is exclusive: one past the last stamp
        assert reader.end_time == ros_times(np.array([result.duration]))[0] + 1
    n = len(result.sample.time)
    assert found == {
        JOINT_TRAJECTORY_TOPIC: ("trajectory_msgs/msg/JointTrajectory", 1),
        JOINT_STATES_TOPIC: ("sensor_msgs/msg/JointState", n),
        TF_TOPIC: ("tf2_msgs/msg/TFMessage", n),
    }


def test_joint_trajectory_round_trips(result: PlanResult, bag: dict[str, Any]) -> None:
    ((timestamp, message),) = bag[JOINT_TRAJECTORY_TOPIC]
    s = result.sample
    assert timestamp == 0 and stamp_ns(message.header.stamp) == 0
    assert message.joint_names == list(NAMES)
    assert len(message.points) == len(s.time)
    for name, values in [
        ("positions", s.theta),
        ("velocities", s.theta_dot),
        ("accelerations", s.theta_ddot),
        ("effort", s.torque),
    ]:
        got = np.array([getattr(p, name) for p in message.points])
        np.testing.assert_allclose(got, values, rtol=0, atol=SAME)
    stamps = np.array([stamp_ns(p.time_from_start) for p in message.points])
    np.testing.assert_array_equal(stamps, ros_times(s.time))


def test_joint_states_round_trip(result: PlanResult, bag: dict[str, Any]) -> None:
    s = result.sample
    states = bag[JOINT_STATES_TOPIC]
    log_times = np.array([t for t, _ in states])
    stamps = np.array([stamp_ns(m.header.stamp) for _, m in states])
    np.testing.assert_array_equal(log_times, stamps)
    np.testing.assert_array_equal(stamps, ros_times(s.time))
    assert np.abs(stamps * 1e-9 - s.time).max() <= HALF_NANOSECOND
    # samples on the grid (all but the last) are whole milliseconds: their stamps are exact
    np.testing.assert_allclose(stamps[:-1] * 1e-9, s.time[:-1], rtol=0, atol=SAME)
    assert all(m.name == list(NAMES) for _, m in states)
    for field, values in [("position", s.theta), ("velocity", s.theta_dot), ("effort", s.torque)]:
        got = np.array([getattr(m, field) for _, m in states])
        np.testing.assert_allclose(got, values, rtol=0, atol=SAME)


def test_tf_is_the_platform_orientation(result: PlanResult, bag: dict[str, Any]) -> None:
    s = result.sample
    frames = bag[TF_TOPIC]
    assert len(frames) == len(s.time)
    transforms = [m.transforms for _, m in frames]
    assert all(len(t) == 1 for t in transforms)
    poses = [t[0] for t in transforms]
    assert {(p.header.frame_id, p.child_frame_id) for p in poses} == {(BASE_FRAME, PLATFORM_FRAME)}
    np.testing.assert_array_equal([stamp_ns(p.header.stamp) for p in poses], ros_times(s.time))
    q = np.array(
        [
            [
                p.transform.rotation.x,
                p.transform.rotation.y,
                p.transform.rotation.z,
                p.transform.rotation.w,
            ]
            for p in poses
        ]
    )
    np.testing.assert_allclose(q, platform_quaternions(s.phi), rtol=0, atol=SAME)
    translation = [
        (p.transform.translation.x, p.transform.translation.y, p.transform.translation.z)
        for p in poses
    ]
    assert set(translation) == {(0.0, 0.0, 0.0)}
    expected = axis_rotation(AXIS_Y, s.phi[:, 0]) @ axis_rotation(AXIS_X, s.phi[:, 1])
    np.testing.assert_allclose(rotation_matrices(q), expected, rtol=0, atol=SAME)


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """R (N, 3, 3) of unit quaternions (N, 4) ``(x, y, z, w)``, the textbook formula."""
    x, y, z, w = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def test_quaternions_over_the_workspace() -> None:
    rng = np.random.default_rng(20261216)
    phi = rng.uniform(-np.pi, np.pi, size=(200, 2))
    q = platform_quaternions(phi)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=0, atol=SAME)
    assert (q[:, 3] >= 0).all()  # |phi| <= pi: the w >= 0 hemisphere
    expected = axis_rotation(AXIS_Y, phi[:, 0]) @ axis_rotation(AXIS_X, phi[:, 1])
    np.testing.assert_allclose(rotation_matrices(q), expected, rtol=0, atol=SAME)
    np.testing.assert_array_equal(platform_quaternions(np.zeros((1, 2))), [[0, 0, 0, 1]])


def test_start_offsets_every_stamp(result: PlanResult, tmp_path: Path) -> None:
    start = 1_765_000_000 * 1_000_000_000  # [ns] some date in 2025
    shifted = read_bag(as_mcap(result, start=start), tmp_path)
    times = ros_times(result.sample.time)
    ((log_time, message),) = shifted[JOINT_TRAJECTORY_TOPIC]
    assert log_time == start and stamp_ns(message.header.stamp) == 0  # start on receipt
    states = shifted[JOINT_STATES_TOPIC]
    np.testing.assert_array_equal([t for t, _ in states], times + start)
    np.testing.assert_array_equal([stamp_ns(m.header.stamp) for _, m in states], times + start)
    assert states[0][1].name == ["actuator1", "actuator2"]  # the default names
