"""The torque-speed envelope (planner.torque_speed): its checks, its rows in every method, and
the plans that keep it."""

from __future__ import annotations

import functools
import itertools
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.errors import InvalidInput
from planner.model.drive import NO_DRIVE, Drive
from planner.planners import toppra as toppra_module
from planner.planners.path_problem import GridData
from planner.planning import plan
from planner.problem import PlanInput
from planner.torque_speed import TorqueSpeed, torque_speed
from planner.trajectory import LIMIT_TOLERANCE, Limits, Trajectory

WAYPOINTS = np.radians([[0.0, 0.0], [20.0, -10.0], [30.0, 5.0]])
# flat to 1 rad/s, then falling ever faster to 1 N m at 3 rad/s: it binds on this path
CURVE = [[0.0, 6.0], [1.0, 5.0], [3.0, 1.0]]
ENVELOPE = torque_speed(CURVE)
KINEMATIC = {"acceleration": (200.0, 200.0), "jerk": (5000.0, 5000.0)}  # ruckig's
METHODS = ("toppra", "socp", "collocation", "ruckig")
PERIOD = 0.005  # [s] of the samples checked


def limits_for(method: str, envelope: TorqueSpeed | None) -> Limits:
    extra: dict[str, Any] = KINEMATIC if method == "ruckig" else {}
    return Limits((6.0, 6.0), (3.0, 3.0), **extra, torque_speed=envelope)


@functools.cache
def planned(method: str, with_envelope: bool, drive: Drive = NO_DRIVE) -> Trajectory:
    envelope = ENVELOPE if with_envelope else None
    return plan(
        PlanInput(
            WAYPOINTS,
            limits_for(method, envelope),
            method=method,
            drive=drive,
            sample_period=PERIOD,
        )
    )


# -- the curve's checks


@pytest.mark.parametrize(
    ("curve", "index", "says"),
    [
        ([[0.5, 6.0], [2.0, 3.0]], 0, "first speed must be 0"),
        ([[0.0, 6.0], [2.0, 4.0], [2.0, 3.0]], 2, "increase strictly"),
        ([[0.0, 6.0], [2.0, 4.0], [1.0, 3.0]], 2, "increase strictly"),
        ([[0.0, 6.0], [1.0, 6.5]], 1, "must not rise"),
        ([[0.0, 6.0], [1.0, 0.0]], 1, "> 0"),
        ([[0.0, 6.0]], 1, "2 to 64"),
        ([[0.0, 6.0], [1.0, float("nan")]], 1, "finite"),
        ([[0.0, 6.0], [float("inf"), 1.0]], 1, "finite"),
        ([[0.0, 6.0], [1.0, True]], 1, "two finite numbers"),
        ([[0.0, 6.0], [1.0, 2.0, 3.0]], 1, "[speed, torque]"),
        # convex kink at point 1: falls 3 N m per rad/s before it, 0.5 after
        ([[0.0, 6.0], [1.0, 3.0], [3.0, 2.0]], 1, "concave"),
        ([[0.0, 6.0], [1.0, 6.0], [2.0, 3.0], [3.0, 2.0]], 2, "concave"),
    ],
)
def test_a_malformed_curve_is_refused_naming_the_point(
    curve: list[list[float]], index: int, says: str
) -> None:
    with pytest.raises(InvalidInput) as refused:
        torque_speed(curve)
    assert (refused.value.field, refused.value.index) == ("limits.torque_speed", index)
    assert says in refused.value.message


def test_a_pair_of_curves_names_the_actuator_of_a_bad_one() -> None:
    with pytest.raises(InvalidInput) as refused:
        torque_speed([CURVE, [[0.0, 6.0], [1.0, 7.0]]])
    assert (refused.value.field, refused.value.index) == ("limits.torque_speed", 1)
    assert "actuator 2" in refused.value.message
    with pytest.raises(InvalidInput, match="one curve for both actuators or two"):
        torque_speed([CURVE, CURVE, CURVE])


def test_speeds_are_converted_and_the_last_speed_is_a_velocity_limit() -> None:
    pair = torque_speed([CURVE, [[0.0, 4.0], [100.0, 2.0]]], np.pi / 180.0, "deg/s")
    assert pair.top_speed == pytest.approx([3.0 * np.pi / 180.0, 100.0 * np.pi / 180.0])
    assert pair.peak.tolist() == [6.0, 4.0]
    limits = Limits((5.0, 5.0), (1.0, 1.0), torque_speed=pair)
    assert limits.velocity == pytest.approx((3.0 * np.pi / 180.0, 1.0))
    assert limits.stall_torque == (5.0, 4.0)
    assert pair == torque_speed([CURVE, [[0.0, 4.0], [100.0, 2.0]]], np.pi / 180.0)
    assert pair != ENVELOPE


@st.composite
def concave_curves(draw: st.DrawFn) -> list[list[float]]:
    """A flat stretch, then segments falling ever faster, ending above 0. Each fall is flat or
    at least 1e-3 N m per rad/s: two falls of 6e-8 that differ by the torques' rounding alone
    read as not concave (the validator's tolerance is relative to the fall)."""
    n = draw(st.integers(1, 5))
    widths = draw(st.lists(st.floats(0.05, 3.0), min_size=n, max_size=n))
    fall = st.one_of(st.just(0.0), st.floats(1e-3, 4.0))
    drops = sorted(draw(st.lists(fall, min_size=n, max_size=n)))
    start = draw(st.floats(1.0, 20.0))
    speeds = np.concatenate([[0.0], np.cumsum(widths)])
    falls = np.concatenate([[0.0], np.cumsum(np.array(drops) * widths)])
    torques = start + falls[-1] + 0.1 - falls  # the last torque 0.1 + start above 0
    return [[float(s), float(t)] for s, t in zip(speeds, torques, strict=True)]


@settings(max_examples=60, deadline=None)
@given(concave_curves(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20))
def test_the_lines_minimum_is_the_curve(curve: list[list[float]], where: list[float]) -> None:
    envelope = torque_speed(curve)
    speed = np.array(where)[:, None] * envelope.top_speed[None]  # (N, 2) within the curve
    at = envelope.torque_at(speed)
    a, b = envelope.lines()
    lines = (a[:, None, :] - b[:, None, :] * speed[None]).min(axis=0)
    np.testing.assert_allclose(lines, at, rtol=1e-9, atol=1e-9)
    # the ratio is 1 on the curve, below inside it, above outside it
    np.testing.assert_allclose(envelope.ratio(at, speed), 1.0, rtol=1e-9)
    assert np.all(envelope.ratio(0.9 * at, speed) < 1.0)
    assert np.all(envelope.ratio(1.1 * at, speed) > 1.0)


# -- the path methods' linearised rows imply the exact envelope


@settings(max_examples=100, deadline=None)
@given(
    curve=concave_curves(),
    coefficients=st.lists(st.floats(-5.0, 5.0), min_size=10, max_size=10),
    x=st.floats(0.0, 1.0),
    x0=st.floats(0.0, 1.0),
    u=st.floats(-20.0, 20.0),
    viscous=st.floats(0.0, 0.5),
)
def test_linearised_rows_imply_the_exact_envelope(
    curve: list[list[float]],
    coefficients: list[float],
    x: float,
    x0: float,
    u: float,
    viscous: float,
) -> None:
    envelope = torque_speed(curve)
    a, b, c, dtheta, d = (np.array([coefficients[2 * k : 2 * k + 2]]) for k in range(5))
    d = d * viscous
    dtheta = np.where(dtheta < 0.0, -1.0, 1.0) * np.maximum(np.abs(dtheta), 0.1)
    limits = Limits((25.0, 25.0), (1e6, 1e6), torque_speed=envelope)
    data = GridData(
        np.zeros(1), a, b, c, dtheta, np.zeros((1, 2)), d if viscous else None, np.array([0.0])
    )
    # where the rows are built: x0 at most the fastest x, and x within it (the viscous bound)
    fastest = float(data.max_x(limits)[0])
    x, x0 = x * fastest, x0 * fastest
    data = replace(data, tangent=np.array([x0]))
    act, offset, slope, bound = data.envelope_rows(limits)  # type: ignore[misc]
    row = np.abs(a[:, act] * u + (b[:, act] + slope) * x + c[:, act] + offset) - bound  # (1, R)
    tau = a * u + b * x + c + d * np.sqrt(x)
    line_a, line_b = envelope.lines()
    exact = np.abs(tau)[0] + line_b * np.abs(dtheta[0]) * np.sqrt(x) - line_a  # (K, 2)
    excess = row[0].reshape(-1, 2, 2)  # (K, sign, actuator)
    # each line's two rows together exceed their bounds at least as far as the exact line does
    assert np.all(excess.max(axis=1) >= exact - 1e-9 * (1.0 + np.abs(exact)))
    torque_offset, torque_bound = data.torque_rows(limits)
    held = np.all(np.abs(tau - d * np.sqrt(x) + torque_offset) <= torque_bound)
    if held and np.all(row <= 0.0):
        assert np.all(exact <= 1e-9)


def test_the_tangent_is_exact_at_its_own_speed() -> None:
    data = GridData(
        np.zeros(1),
        np.array([[1.0, -1.0]]),
        np.array([[0.5, 0.2]]),
        np.array([[0.3, -0.4]]),
        np.array([[0.8, -1.2]]),
        np.zeros((1, 2)),
        None,
        np.array([1.5]),
    )
    limits = Limits((25.0, 25.0), (10.0, 10.0), torque_speed=ENVELOPE)
    act, offset, slope, bound = data.envelope_rows(limits)  # type: ignore[misc]
    x, u = 1.5, 2.0
    tau = data.a * u + data.b * x + data.c
    row = np.abs(data.a[:, act] * u + (data.b[:, act] + slope) * x + data.c[:, act] + offset)
    line_a, line_b = ENVELOPE.lines()
    exact = np.abs(tau)[0] + line_b * np.abs(data.dtheta[0]) * np.sqrt(x) - line_a
    np.testing.assert_allclose((row - bound)[0].reshape(-1, 2, 2).max(axis=1), exact, atol=1e-12)


# -- every method keeps the envelope


# collocation builds an NLP of its own for the envelope's rows: a few seconds
@pytest.mark.parametrize(
    "method",
    [pytest.param(m, marks=pytest.mark.slow) if m == "collocation" else m for m in METHODS],
)
def test_every_method_holds_the_envelope_on_its_samples(method: str) -> None:
    trajectory = planned(method, True)
    check, samples = trajectory.verification, trajectory.samples
    assert check is not None and samples is not None and check.ok
    assert check.max_envelope_ratio is not None
    assert max(check.max_envelope_ratio) <= 1.0 + LIMIT_TOLERANCE
    # independently of the ratio: |tau| within the curve at |theta_dot|, below the top speed
    allowed = ENVELOPE.torque_at(samples.theta_dot)
    assert np.all(np.abs(samples.torque) <= allowed * (1.0 + LIMIT_TOLERANCE) + 1e-12)
    assert np.all(np.abs(samples.theta_dot) <= ENVELOPE.top_speed * (1.0 + LIMIT_TOLERANCE))
    # and it binds: every method reaches the envelope somewhere
    assert max(check.max_envelope_ratio) > 0.999


@pytest.mark.parametrize("method", ["toppra", "socp", "ruckig"])
def test_a_binding_envelope_makes_the_plan_slower(method: str) -> None:
    free, bound = planned(method, False), planned(method, True)
    assert free.verification is not None and free.verification.max_envelope_ratio is None
    assert bound.duration > free.duration * 1.01
    # the free plan leaves the envelope: the check of it against the envelope says so
    check = free.verify(limits_for(method, ENVELOPE))
    assert check.max_envelope_ratio is not None and max(check.max_envelope_ratio) > 1.01
    assert not check.ok


@pytest.mark.slow
def test_collocation_imposes_the_curve_exactly_and_is_tight_on_it() -> None:
    trajectory = planned("collocation", True)
    assert trajectory.stats.get("fallback") is None  # its own solve, not another method's
    samples = trajectory.at(trajectory.dense_times(1e-4))
    ratio = ENVELOPE.ratio(samples.torque, samples.theta_dot)
    assert ratio.max() > 0.9999  # the exact rows are active somewhere
    # not held by the top speed or the torque limit alone: a falling segment binds
    tight = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    assert 1.0 < abs(samples.theta_dot[tight]) < ENVELOPE.top_speed[tight[1]]
    # and it is faster than toppra's linearised plan along its fixed path (collocation's path
    # is free), by as much as without the envelope at most plus 1%
    gap = planned("toppra", True).duration / trajectory.duration
    assert gap < 1.05


def test_toppra_s_relinearisations_only_shorten_the_plan(monkeypatch: pytest.MonkeyPatch) -> None:
    durations = []
    for rounds in (1, 2, toppra_module.ENVELOPE_ROUNDS, 12):
        monkeypatch.setattr(toppra_module, "ENVELOPE_ROUNDS", rounds)
        trajectory = plan(PlanInput(WAYPOINTS, limits_for("toppra", ENVELOPE)))
        assert trajectory.verification is not None and trajectory.verification.ok
        durations.append(trajectory.duration)
    assert all(b <= a * (1.0 + 1e-9) for a, b in itertools.pairwise(durations))
    assert durations[0] > durations[-1]  # the first tangent, at the relaxation's speeds, costs time
    assert durations[2] <= durations[-1] * (1.0 + 1e-3)  # the default rounds: near the fixed point


@pytest.mark.parametrize("method", ["toppra", "socp"])
def test_the_envelope_holds_with_an_acceleration_limit(method: str) -> None:
    # the acceleration rows come after the envelope's among a path method's rows
    limits = Limits((6.0, 6.0), (3.0, 3.0), (40.0, 40.0), torque_speed=ENVELOPE)
    trajectory = plan(PlanInput(WAYPOINTS, limits, method=method, sample_period=PERIOD))
    check, samples = trajectory.verification, trajectory.samples
    assert check is not None and samples is not None and check.ok
    assert check.max_acceleration_ratio is not None and max(check.max_acceleration_ratio) > 0.999
    allowed = ENVELOPE.torque_at(samples.theta_dot)
    assert np.all(np.abs(samples.torque) <= allowed * (1.0 + LIMIT_TOLERANCE) + 1e-12)


def test_the_envelope_holds_with_a_drive() -> None:
    drive = Drive(inertia=(0.002, 0.002), viscous=(0.2, 0.1), coulomb=(0.1, 0.1))
    trajectory = planned("toppra", True, drive)
    check, samples = trajectory.verification, trajectory.samples
    assert check is not None and samples is not None and check.ok
    allowed = ENVELOPE.torque_at(samples.theta_dot)
    assert np.all(np.abs(samples.torque) <= allowed * (1.0 + LIMIT_TOLERANCE) + 1e-12)
