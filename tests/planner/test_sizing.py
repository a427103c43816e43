"""Sizing the drives: a candidate's plan is the plan with its joint limits and drive, its
ratios are that plan's, and it works, or does not with a reason, on either side of a limit."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from planner import Infeasible, InvalidInput, Unreachable
from planner.duty import Duty
from planner.model.drive import Drive
from planner.paper_motions import EQ29_WAYPOINTS
from planner.planning import plan
from planner.problem import PlanInput
from planner.sizing import (
    MAX_CANDIDATES,
    RPM,
    Candidate,
    SizingResult,
    candidate_input,
    size,
    size_candidate,
)
from planner.trajectory import Limits

SAME = 1e-9  # [-] relative: a candidate's plan against the same plan made by hand
WIDE = Limits((1e4, 1e4), (1e3, 1e3))  # the request's own limits, far from binding
# the request's own drive; no viscous term: the path methods reserve viscous * velocity limit
# of the torque (planner.model.drive), which a low gear ratio's joint speed makes large
OWN_DRIVE = Drive(inertia=(0.001, 0.002), coulomb=(0.02, 0.01))
DWELL = 1.0  # [s]
# a 50 W-class servo motor behind a gearbox of ratio 50 (illustrative figures)
MOTOR = {"rotor_inertia": 0.0395e-4, "peak_torque": 0.477, "continuous_torque": 0.159}
CANDIDATE = Candidate(
    50, **MOTOR, max_speed=6000 * RPM, efficiency=0.9, viscous=0.05, coulomb=0.03, name="N=50"
)
HOLD = 0.5780  # [N m] about the torque that holds eq. 29's end pose (actuator 1)


def request(**kw: object) -> PlanInput:
    values: dict[str, object] = {"drive": OWN_DRIVE, "duty": Duty(DWELL), "sample_period": 0.01}
    limits = kw.pop("limits", WIDE)
    return PlanInput(EQ29_WAYPOINTS, limits, **{**values, **kw})  # type: ignore[arg-type]


@functools.cache
def sized(candidate: Candidate = CANDIDATE) -> SizingResult:
    return size_candidate(request(), candidate)


def test_a_candidates_plan_is_the_plan_with_its_joint_limits_and_drive() -> None:
    n, eta = CANDIDATE.gear_ratio, CANDIDATE.efficiency
    torque, speed, rms = n * eta * 0.477, 6000 * RPM / n, n * eta * 0.159
    inertia = n**2 * 0.0395e-4
    by_hand = plan(
        request(
            limits=Limits((torque, torque), (speed, speed), rms_torque=(rms, rms)),
            drive=Drive(
                inertia=(0.001 + inertia, 0.002 + inertia),
                viscous=0.05,
                coulomb=(0.02 + 0.03, 0.01 + 0.03),
            ),
        )
    )
    mapped = candidate_input(request(), CANDIDATE)
    assert mapped.limits.torque == pytest.approx((torque, torque), rel=1e-15)
    assert mapped.drive.inertia == pytest.approx(by_hand.drive.inertia, rel=1e-15)
    result = sized()
    assert result.duration == pytest.approx(by_hand.duration, rel=SAME)
    # the ratios, recomputed from that plan against the candidate's own limits
    check = by_hand.verify(Limits((torque, torque), (speed, speed)))
    assert result.torque_ratio == pytest.approx(check.max_torque_ratio, rel=SAME)
    assert result.speed_ratio == pytest.approx(check.max_velocity_ratio, rel=SAME)
    rms_torque = np.asarray(by_hand.stats["rms_torque"])
    assert result.rms_torque == pytest.approx(rms_torque, rel=SAME)
    assert result.rms_ratio == pytest.approx(rms_torque / rms, rel=SAME)
    assert result.works and result.reason is None
    assert max(*result.torque_ratio, *result.speed_ratio, *result.rms_ratio) <= 1 + 1e-6  # type: ignore[misc]


def test_the_request_keeps_its_own_smaller_limits_and_asks_for_time() -> None:
    slow = request(
        limits=Limits((1e4, 1e4), (0.5, 0.5)),
        method="socp",
        objective="peak_torque",
        duration=3.0,
    )
    mapped = candidate_input(slow, CANDIDATE)
    assert mapped.limits.velocity == (0.5, 0.5)  # the request's, below 6000 rpm / 50
    assert mapped.objective == "time" and mapped.duration is None
    result = size_candidate(slow, CANDIDATE)
    assert result.works and result.duration is not None and result.duration <= 3.0
    assert result.speed_ratio is not None
    assert max(result.speed_ratio) == pytest.approx(0.5 / CANDIDATE.joint_velocity, rel=1e-6)


def test_a_gear_ratio_too_small_for_the_torque_does_not_work() -> None:
    # joint torque N eta peak: 0.429 N m at N = 1, below what holds the first pose; 0.86 at 2
    # (the continuous torque as the peak: the RMS limit does not bind)
    motor = {**MOTOR, "continuous_torque": MOTOR["peak_torque"]}
    weak = sized(Candidate(1, **motor, max_speed=6000 * RPM, efficiency=0.9))
    assert not weak.works and weak.duration is None and weak.torque_ratio is None
    assert isinstance(weak.reason, Infeasible)
    assert weak.reason.field == "limits.torque"
    strong = sized(Candidate(2, **motor, max_speed=6000 * RPM, efficiency=0.9))
    assert strong.works, strong.reason


def test_a_continuous_torque_below_the_holding_torque_does_not_work() -> None:
    # at N = 3: peak 1.29 N m at the joint, continuous 0.429 N m: the rest alone exceeds it
    candidate = Candidate(3, **MOTOR, max_speed=6000 * RPM, efficiency=0.9)
    assert candidate.joint_rms_torque < HOLD < candidate.joint_torque
    result = sized(candidate)
    assert not result.works and isinstance(result.reason, Infeasible)
    assert result.reason.field == "limits.rms_torque"


def test_the_requested_duration_is_met_or_named() -> None:
    fastest = sized().duration
    assert fastest is not None
    for duration, works in ((fastest, True), (fastest * (1 - 1e-3), False)):
        asked = request(method="socp", objective="peak_torque", duration=duration)
        result = size_candidate(asked, CANDIDATE)
        assert result.works is works, result.reason
        assert result.duration == pytest.approx(fastest, rel=2e-3)  # socp against toppra
        if not works:
            assert isinstance(result.reason, Infeasible) and result.reason.field == "duration"


def test_friction_above_the_torque_limit_is_a_candidate_that_does_not_work() -> None:
    stuck = Candidate(1, **MOTOR, max_speed=6000 * RPM, coulomb=1.0)  # 0.477 N m at the joint
    result = sized(stuck)
    assert not result.works and isinstance(result.reason, InvalidInput)
    assert result.reason.field == "drive.coulomb"


def test_the_requests_own_errors_are_raised() -> None:
    far = np.radians([[10.0, -10.0], [-60.0, 10.0]])
    with pytest.raises(Unreachable):
        size(PlanInput(far, WIDE), [CANDIDATE])


@pytest.mark.parametrize(
    ("values", "field"),
    [
        ({"gear_ratio": 0}, "gear_ratio"),
        ({"rotor_inertia": -1e-6}, "rotor_inertia"),
        ({"peak_torque": math.nan}, "peak_torque"),
        ({"max_speed": True}, "max_speed"),
        ({"efficiency": 1.2}, "efficiency"),
        ({"continuous_torque": 0.6}, "continuous_torque"),  # above the peak
        ({"coulomb": -0.1}, "coulomb"),
    ],
)
def test_a_candidate_names_the_field_it_refuses(values: dict[str, object], field: str) -> None:
    given = {"gear_ratio": 50, **MOTOR, "max_speed": 600.0, **values}
    with pytest.raises(InvalidInput) as error:
        Candidate(**given)  # type: ignore[arg-type]
    assert error.value.field == field


def test_the_number_of_candidates_is_bounded() -> None:
    for count in (0, MAX_CANDIDATES + 1):
        with pytest.raises(InvalidInput) as error:
            size(request(), [CANDIDATE] * count)
        assert error.value.field == "candidates"
