"""The RMS torque over a duty cycle: its exactness, and the limit on it with every method."""

from __future__ import annotations

import dataclasses
import functools
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import Infeasible, InvalidInput, duty
from planner.duty import Duty, TorqueParts, holding_torque, rms_torque
from planner.model.drive import NO_DRIVE, Drive
from planner.model.dynamics import actuator_torque
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS
from planner.planning import plan
from planner.problem import PlanInput
from planner.start import StartState
from planner.trajectory import LIMIT_TOLERANCE, Limits, Trajectory

TORQUE, VELOCITY = (2.5, 2.5), (2.0, 2.0)
KINEMATIC = {"acceleration": (20.0, 20.0), "jerk": (200.0, 200.0)}  # ruckig's
DWELL = 0.5  # [s]
DRIVE = Drive(inertia=(0.01, 0.02), viscous=(0.1, 0.1), coulomb=(0.1, 0.05))
RMS_RTOL = 1e-4  # Simpson on the dense check's segments against Gauss-Legendre: 1e-10 without a
# drive, 1e-5 with Coulomb friction, whose jump where an actuator leaves rest a segment smears
GAUSS_NODES = 16  # per interval between two knots: exact for the smooth torque there


def limits(method: str, rms: tuple[float, float] | None = None) -> Limits:
    extra = KINEMATIC if method == "ruckig" else {}
    return Limits(TORQUE, VELOCITY, rms_torque=rms, **extra)  # type: ignore[arg-type]


@functools.cache
def planned(
    method: str, rms: tuple[float, float] | None = None, drive: Drive = NO_DRIVE, **kw: object
) -> Trajectory:
    return plan(
        PlanInput(
            EQ29_WAYPOINTS, limits(method, rms), method=method, drive=drive, duty=Duty(DWELL), **kw
        )  # type: ignore[arg-type]
    )


def gauss_squares(trajectory: Trajectory) -> np.ndarray:
    """Integral of tau_i^2 dt (2,) by Gauss-Legendre on every interval between two knots, and
    on every stretch where an actuator's rate keeps its sign (a drive's Coulomb term jumps
    where it changes): an independent quadrature of the same integral."""
    cuts = np.unique(np.concatenate([[0.0, trajectory.duration], trajectory.motion.knots()]))
    fine = np.linspace(0.0, trajectory.duration, 20001)
    rate = trajectory.at(fine).theta_dot
    flips = np.flatnonzero(np.any(np.diff(np.sign(rate), axis=0) != 0, axis=1))
    cuts = np.unique(np.concatenate([cuts, fine[flips], fine[flips + 1]]))
    x, w = np.polynomial.legendre.leggauss(GAUSS_NODES)
    lo, hi = cuts[:-1, None], cuts[1:, None]
    t = 0.5 * (lo + hi) + 0.5 * (hi - lo) * x
    weights = (0.5 * (hi - lo) * w).ravel()
    torque = trajectory.at(t.ravel()).torque
    result: np.ndarray = weights @ torque**2
    return result


@pytest.mark.parametrize(
    ("method", "drive"),
    [("toppra", NO_DRIVE), ("toppra", DRIVE), ("ruckig", DRIVE), ("collocation", NO_DRIVE)],
)
def test_rms_is_exact_to_a_dense_quadrature(method: str, drive: Drive) -> None:
    trajectory = planned(method, drive=drive)
    reference = gauss_squares(trajectory)
    np.testing.assert_allclose(trajectory.torque_squared(), reference, rtol=RMS_RTOL)
    end = trajectory.at([trajectory.duration])
    held = actuator_torque(end.phi, np.zeros((1, 2)), np.zeros((1, 2)), trajectory.model)[0]
    np.testing.assert_allclose(holding_torque(trajectory), held, rtol=1e-12)
    expected = np.sqrt((reference + held**2 * DWELL) / (trajectory.duration + DWELL))
    np.testing.assert_allclose(trajectory.stats["rms_torque"], expected, rtol=RMS_RTOL)
    np.testing.assert_allclose(rms_torque(trajectory, DWELL), expected, rtol=RMS_RTOL)
    # without a dwell: the plan's own RMS
    bare = np.sqrt(reference / trajectory.duration)
    np.testing.assert_allclose(rms_torque(trajectory), bare, rtol=RMS_RTOL)


@pytest.mark.parametrize(
    ("method", "drive"), [("toppra", NO_DRIVE), ("toppra", DRIVE), ("ruckig", DRIVE)]
)
@pytest.mark.parametrize("dwell", [0.0, DWELL])
@pytest.mark.parametrize("sample_period", [None, 0.007])
def test_one_mechanism_rms_is_the_split_torques_rms(
    method: str, drive: Drive, dwell: float, sample_period: float | None
) -> None:
    """Without a payload range the RMS comes from the trajectory's own torques on the Simpson
    nodes of its dense check's segments (the check's own integral): the same sums as the
    static, inertial and viscous split of TorqueParts (what a payload box and the RMS limit's
    slow-down use) at k = 1."""
    trajectory = planned(method, drive=drive, sample_period=sample_period)
    split, _ = TorqueParts.of(trajectory).rms(np.ones(1), dwell)
    np.testing.assert_allclose(rms_torque(trajectory, dwell), split[0], rtol=1e-12)


@pytest.mark.parametrize("method", ["toppra", "socp", "ruckig"])
def test_an_rms_limit_slows_the_plan_down_just_enough(method: str) -> None:
    free = planned(method, drive=DRIVE)
    rms = tuple(0.8 * np.asarray(free.stats["rms_torque"]))
    limited = planned(method, rms, drive=DRIVE, sample_period=0.01)  # type: ignore[arg-type]
    got = np.asarray(limited.stats["rms_torque"])
    assert np.all(got <= np.asarray(rms) * (1 + LIMIT_TOLERANCE))
    assert np.max(got / rms) >= 1 - 1e-4  # the smallest slow-down: the limit is reached
    assert limited.duration > free.duration * 1.05
    assert limited.stats["rms_slowdown"] == pytest.approx(limited.duration / free.duration)
    assert limited.verification is not None and limited.verification.ok
    np.testing.assert_allclose(got, rms_torque(limited, DWELL), rtol=1e-12)


def test_collocation_imposes_the_rms_limit_in_its_solve() -> None:
    free = planned("collocation")
    rms = tuple(0.8 * np.asarray(free.stats["rms_torque"]))
    limited = planned("collocation", rms, fallback="never")  # type: ignore[arg-type]
    got = np.asarray(limited.stats["rms_torque"])
    assert "rms_slowdown" not in limited.stats and limited.stats.get("fallback") is None
    assert np.all(got <= np.asarray(rms) * (1 + LIMIT_TOLERANCE))
    assert np.max(got / rms) >= 1 - 1e-6  # active in the NLP
    # the free shape does better than a uniform slow-down of the same plan
    slowed = planned("toppra", rms)  # type: ignore[arg-type]
    assert limited.duration < slowed.duration


def test_end_on_grid_with_an_rms_limit_ends_on_the_grid() -> None:
    free = planned("toppra")
    rms = tuple(0.8 * np.asarray(free.stats["rms_torque"]))
    limited = planned("toppra", rms, sample_period=0.01, end_on_grid=True)  # type: ignore[arg-type]
    assert limited.duration / 0.01 == pytest.approx(round(limited.duration / 0.01), abs=1e-9)
    assert np.all(np.asarray(limited.stats["rms_torque"]) <= np.asarray(rms) * (1 + 1e-6))
    assert limited.stats["end_on_grid"] == pytest.approx(limited.duration / free.duration)


def test_an_rms_limit_below_the_static_torque_names_the_field_and_the_smallest_rms() -> None:
    # eq. 30 ends tilted: its end pose's holding torque dominates a long dwell
    request = PlanInput(
        EQ30_WAYPOINTS, Limits(TORQUE, VELOCITY, rms_torque=(0.05, 0.05)), duty=Duty(10.0)
    )
    with pytest.raises(Infeasible) as raised:
        plan(request)
    error = raised.value
    assert error.field == "limits.rms_torque" and error.index in (0, 1)
    assert "static torque alone" in error.message
    smallest = float(re.search(r"reaches is ([0-9.e+-]+) N m", error.message).group(1))  # type: ignore[union-attr]
    free = plan(PlanInput(EQ30_WAYPOINTS, Limits(TORQUE, VELOCITY), duty=Duty(10.0)))
    assert 0.05 < smallest <= free.stats["rms_torque"][error.index] * (1 + 1e-9)


def test_a_fixed_duration_is_not_slowed_for_the_rms_limit() -> None:
    with pytest.raises(Infeasible, match="keeps the requested duration") as raised:
        plan(
            PlanInput(
                EQ29_WAYPOINTS,
                Limits(TORQUE, VELOCITY, rms_torque=(0.5, 0.5)),
                method="socp",
                objective="peak_torque",
                duration=0.8,
            )
        )
    assert raised.value.field == "limits.rms_torque"


@pytest.mark.parametrize(
    ("make", "field", "index"),
    [
        (lambda: Duty(-1.0), "duty.dwell", None),
        (lambda: Duty(float("nan")), "duty.dwell", None),
        (lambda: Limits(TORQUE, VELOCITY, rms_torque=(1.0, 0.0)), "limits.rms_torque", None),
    ],
)
def test_bad_duty_options_name_the_field(make: object, field: str, index: int | None) -> None:
    with pytest.raises(InvalidInput) as raised:
        make()  # type: ignore[operator]
    assert (raised.value.field, raised.value.index) == (field, index)


@settings(max_examples=8, deadline=None)
@given(st.floats(0.55, 1.2), st.floats(0.0, 2.0))
def test_any_rms_limit_within_reach_holds(fraction: float, dwell: float) -> None:
    free = plan(PlanInput(EQ29_WAYPOINTS, Limits(TORQUE, VELOCITY), duty=Duty(dwell)))
    rms = tuple(fraction * np.asarray(free.stats["rms_torque"]))
    limited = plan(
        PlanInput(EQ29_WAYPOINTS, Limits(TORQUE, VELOCITY, rms_torque=rms), duty=Duty(dwell))  # type: ignore[arg-type]
    )
    got = np.asarray(limited.stats["rms_torque"])
    assert np.all(got <= np.asarray(rms) * (1 + LIMIT_TOLERANCE))
    assert limited.duration >= free.duration * (1 - 1e-12)
    if fraction >= 1.0:
        assert limited.duration == free.duration


def _not_evaluated(*args: object) -> None:
    raise AssertionError("the RMS evaluated the trajectory again")


@pytest.mark.parametrize(
    ("method", "drive"),
    [("toppra", DRIVE), ("socp", DRIVE), ("ruckig", DRIVE), ("collocation", NO_DRIVE)],
)
def test_the_rms_takes_the_dense_checks_own_integral(
    method: str, drive: Drive, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The dense check's integral per actuator (``Verification.torque_squared``) is the sum
    the RMS would evaluate again on the same nodes, to rounding; the RMS takes it."""
    trajectory = planned(method, drive=drive, sample_period=0.007)
    check = trajectory.verification
    assert check is not None and check.torque_squared is not None
    np.testing.assert_allclose(check.torque_squared, trajectory.torque_squared(), rtol=1e-13)
    evaluated = rms_torque(dataclasses.replace(trajectory, verification=None), DWELL)
    monkeypatch.setattr(duty, "_simpson_nodes", _not_evaluated)
    np.testing.assert_allclose(rms_torque(trajectory, DWELL), evaluated, rtol=1e-13)
    np.testing.assert_allclose(trajectory.stats["rms_torque"], evaluated, rtol=1e-13)


@pytest.mark.parametrize("targets", [1, 3])
def test_a_replans_rms_is_its_own_motions(targets: int) -> None:
    """From a moving start, ruckig's check of one head (one target) is the motion's own; of a
    head and a tail (three), two parts' checks combined, which the RMS does not take: either
    way the RMS is the whole motion's on its own nodes."""
    source = planned("ruckig")
    state = source.at([0.3 * source.duration])
    start = StartState(tuple(state.theta[0]), tuple(state.theta_dot[0]), tuple(state.theta_ddot[0]))
    ahead = EQ30_WAYPOINTS[:: 73 // 4][1 : 1 + targets]
    trajectory = plan(
        PlanInput(ahead, limits("ruckig"), method="ruckig", start=start, sample_period=0.01)
    )
    check = trajectory.verification
    assert check is not None
    evaluated = rms_torque(dataclasses.replace(trajectory, verification=None))
    np.testing.assert_allclose(trajectory.stats["rms_torque"], evaluated, rtol=1e-13)
    assert np.all(evaluated > 0.0)
