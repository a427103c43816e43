"""Sizing the drives: which candidate motor and gearbox can make a plan, and how fast.

A ``Candidate`` is one motor behind one gearbox, the same on both actuators, described at the
motor (SI). Mapped to the joint (``candidate_input``):

    torque limit    = N eta peak_torque          [N m]
    velocity limit  = max_speed / N              [rad/s]
    rms_torque      = N eta continuous_torque    [N m]
    inertia         = N^2 rotor_inertia          [kg m^2], added to the request's drive inertia
    viscous, coulomb: the candidate's own, at the joint, added to the request's drive

Each limit is the smaller of the request's and the candidate's: the request's limits are the
mechanism's own (a joint's speed, a structure's torque), the candidate's its drive's. The plan
is always the time-optimal one of the request's method (``objective="time"``, whatever the
request asks); a request's ``duration`` is then the time the candidate must meet, not an input
of the plan.

``check_request`` raises the request's own errors (an unreachable waypoint, a path that leaves
the workspace), once, for the whole sizing. ``size_candidate`` then plans one candidate and
reports its duration and the ratios of the plan's peak |tau|, peak |theta_dot| and RMS torque
to the candidate's limits (``SizingResult``); a candidate whose plan fails (Infeasible,
SolverFailed, its Coulomb friction at or above its torque limit, a start its limits cannot
take: any PlannerError, the request's own having been raised before) is a result with ``works``
false and the planner's error as ``reason``. ``size`` does both, for 1 to MAX_CANDIDATES.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import Infeasible, InvalidInput, PlannerError
from planner.model.drive import Drive
from planner.planning import plan
from planner.problem import PlanInput, PlanProblem
from planner.trajectory import LIMIT_TOLERANCE, Limits

__all__ = [
    "MAX_CANDIDATES",
    "RPM",
    "Candidate",
    "SizingResult",
    "candidate_input",
    "check_candidates",
    "check_request",
    "size",
    "size_candidate",
]

FloatArray = NDArray[np.float64]
Pair = tuple[float, float]

MAX_CANDIDATES = 16  # [-] candidates of one sizing: each is one plan
RPM = 2.0 * math.pi / 60.0  # [rad/s] per revolution per minute


@dataclass(frozen=True)
class Candidate:
    """One motor behind one gearbox, on both actuators; SI, at the motor unless said."""

    gear_ratio: float  # [-] N: motor turns per joint turn, > 0
    rotor_inertia: float  # [kg m^2] J_m, at the motor, >= 0
    peak_torque: float  # [N m] the motor's peak torque, > 0
    continuous_torque: float  # [N m] the motor's continuous (RMS) torque, > 0
    max_speed: float  # [rad/s] the motor's maximum speed, > 0
    efficiency: float = 1.0  # [-] eta of the gearbox, in (0, 1]
    viscous: float = 0.0  # [N m s/rad] the drive's viscous friction at the joint, >= 0
    coulomb: float = 0.0  # [N m] the drive's Coulomb friction at the joint, >= 0
    name: str = ""  # a label for the tables

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "name":
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InvalidInput(
                    f"candidate {f.name} must be a number, got {value!r}", field=f.name
                )
            positive = f.name in ("gear_ratio", "peak_torque", "continuous_torque", "max_speed")
            if not (math.isfinite(value) and (value > 0 if positive else value >= 0)):
                raise InvalidInput(
                    f"candidate {f.name} must be finite and {'> 0' if positive else '>= 0'}, "
                    f"got {value!r}",
                    field=f.name,
                )
            object.__setattr__(self, f.name, float(value))
        if not 0 < self.efficiency <= 1:
            raise InvalidInput(
                f"candidate efficiency must be in (0, 1], got {self.efficiency!r}",
                field="efficiency",
            )
        if self.continuous_torque > self.peak_torque:
            raise InvalidInput(
                f"candidate continuous_torque = {self.continuous_torque:g} N m is above its "
                f"peak_torque = {self.peak_torque:g} N m",
                field="continuous_torque",
            )

    @property
    def joint_torque(self) -> float:
        """[N m] the peak torque at the joint: N eta peak_torque."""
        return self.gear_ratio * self.efficiency * self.peak_torque

    @property
    def joint_velocity(self) -> float:
        """[rad/s] the joint's maximum speed: max_speed / N."""
        return self.max_speed / self.gear_ratio

    @property
    def joint_rms_torque(self) -> float:
        """[N m] the continuous torque at the joint: N eta continuous_torque."""
        return self.gear_ratio * self.efficiency * self.continuous_torque

    @property
    def joint_inertia(self) -> float:
        """[kg m^2] the rotor's inertia reflected to the joint: N^2 rotor_inertia."""
        return self.gear_ratio**2 * self.rotor_inertia


@dataclass(frozen=True)
class SizingResult:
    """One candidate's answer. The ratios are per actuator, to the candidate's own limits;
    None where no plan exists."""

    candidate: Candidate
    works: bool  # a plan exists within every limit, and within the request's duration if any
    duration: float | None  # [s] the time-optimal duration
    torque_ratio: Pair | None  # [-] peak |tau_i| / (N eta peak_torque)
    speed_ratio: Pair | None  # [-] peak |theta_dot_i| / (max_speed / N)
    rms_ratio: Pair | None  # [-] stats.rms_torque_i / (N eta continuous_torque)
    rms_torque: Pair | None  # [N m] over the request's duty cycle
    reason: PlannerError | None  # why there is no plan, or why it does not work; else None


def _smaller(request: Pair | None, candidate: float) -> Pair:
    return (
        (candidate, candidate)
        if request is None
        else (
            min(request[0], candidate),
            min(request[1], candidate),
        )
    )


def candidate_input(request: PlanInput, candidate: Candidate) -> PlanInput:
    """``request`` with ``candidate``'s joint limits and drive (module docstring), time-optimal.

    Raises InvalidInput (field drive.coulomb) when the candidate's friction leaves no torque.
    """
    limits = request.limits
    mapped = Limits(
        torque=_smaller(limits.torque, candidate.joint_torque),
        velocity=_smaller(limits.velocity, candidate.joint_velocity),
        acceleration=limits.acceleration,
        jerk=limits.jerk,
        rms_torque=_smaller(limits.rms_torque, candidate.joint_rms_torque),
        torque_speed=limits.torque_speed,  # the plan's own, at the joint, kept with them
    )
    own = request.drive
    drive = Drive(
        inertia=(
            own.inertia[0] + candidate.joint_inertia,
            own.inertia[1] + candidate.joint_inertia,
        ),
        viscous=(own.viscous[0] + candidate.viscous, own.viscous[1] + candidate.viscous),
        coulomb=(own.coulomb[0] + candidate.coulomb, own.coulomb[1] + candidate.coulomb),
    )
    return replace(
        request, limits=mapped, drive=drive, objective="time", duration=None, effort_weight=0.0
    )


def _ratio(values: Pair, used: Pair, limit: float) -> Pair:
    """Ratios to the limits ``used`` rescaled to the candidate's ``limit``."""
    return (values[0] * used[0] / limit, values[1] * used[1] / limit)


def size_candidate(request: PlanInput, candidate: Candidate) -> SizingResult:
    """The time-optimal plan of ``request`` with ``candidate`` (module docstring); any
    PlannerError of its plan is its ``reason``: check the request first (``check_request``)."""
    try:
        mapped = candidate_input(request, candidate)
        trajectory = plan(mapped)
    except PlannerError as exc:
        return SizingResult(candidate, False, None, None, None, None, None, exc)
    check = trajectory.verification
    assert check is not None and mapped.limits.rms_torque is not None
    rms = (float(trajectory.stats["rms_torque"][0]), float(trajectory.stats["rms_torque"][1]))
    torque = _ratio(check.max_torque_ratio, mapped.limits.torque, candidate.joint_torque)
    speed = _ratio(check.max_velocity_ratio, mapped.limits.velocity, candidate.joint_velocity)
    rms_ratio = (rms[0] / candidate.joint_rms_torque, rms[1] / candidate.joint_rms_torque)
    duration = float(trajectory.duration)
    reason: PlannerError | None = None
    if request.duration is not None and duration > request.duration * (1 + LIMIT_TOLERANCE):
        reason = Infeasible(
            f"the time-optimal duration {duration:g} s is above the requested duration of "
            f"{request.duration:g} s",
            field="duration",
        )
    for name, ratios in (("torque", torque), ("velocity", speed), ("rms_torque", rms_ratio)):
        if reason is None and max(ratios) > 1 + LIMIT_TOLERANCE:  # kept by every method
            reason = Infeasible(
                f"the plan reaches {max(ratios):.6g} of the candidate's {name} limit",
                field=f"limits.{name}",
                index=int(np.argmax(ratios)),
            )
    works = reason is None
    return SizingResult(candidate, works, duration, torque, speed, rms_ratio, rms, reason)


def size(request: PlanInput, candidates: Sequence[Candidate]) -> list[SizingResult]:
    """``size_candidate`` of each of ``candidates`` (1 to MAX_CANDIDATES), in order, after
    ``check_candidates`` and ``check_request``."""
    check_candidates(candidates)
    check_request(request)
    return [size_candidate(request, candidate) for candidate in candidates]


def check_request(request: PlanInput) -> None:
    """Raise the request's own errors, which no candidate changes: its path built and checked
    against the workspace (``PlanProblem.of``)."""
    PlanProblem.of(request)


def check_candidates(candidates: Sequence[Candidate]) -> None:
    """Refuse (InvalidInput naming candidates) no candidate or more than MAX_CANDIDATES."""
    if not 1 <= len(candidates) <= MAX_CANDIDATES:
        raise InvalidInput(
            f"a sizing takes 1 to {MAX_CANDIDATES} candidates (each is one plan), got "
            f"{len(candidates)}",
            field="candidates",
        )
    for i, candidate in enumerate(candidates):
        if not isinstance(candidate, Candidate):
            raise InvalidInput(
                f"candidates[{i}] must be a planner.sizing.Candidate, got {candidate!r}",
                field="candidates",
                index=i,
            )
