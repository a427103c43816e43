"""The bodies of ``POST /v1/sizing``: a plan request and candidate drives in, one answer per
candidate out (planner.sizing). A candidate is always SI, whatever the plan's angle_unit: at the
motor (rotor inertia, torques, speed) except its friction, given at the joint."""

from __future__ import annotations

from typing import Annotated

from pydantic import ConfigDict, Field

from api.limits import MAX_DRIVE_TERM, MAX_GEAR_RATIO, MAX_MOTOR_SPEED, MAX_TORQUE
from api.schemas import OutPair, PlanRequest
from api.schemas.base import Number, _Request, _Response
from planner.sizing import MAX_CANDIDATES

__all__ = [
    "CandidateSizing",
    "JointLimits",
    "SizingCandidate",
    "SizingReason",
    "SizingRequest",
    "SizingResponse",
]

_Torque = Annotated[Number, Field(gt=0, le=MAX_TORQUE)]
_DriveTerm = Annotated[Number, Field(ge=0, le=MAX_DRIVE_TERM)]
_Speed = Annotated[Number, Field(gt=0, le=MAX_MOTOR_SPEED)]


class SizingCandidate(_Request):
    """One motor behind one gearbox, the same on both actuators; give max_speed [rad/s] or
    max_speed_rpm, not both."""

    name: Annotated[str, Field(max_length=64)] | None = Field(
        None, description="a label; default: the candidate's index"
    )
    gear_ratio: Annotated[Number, Field(gt=0, le=MAX_GEAR_RATIO)] = Field(
        description="[-] N, motor turns per joint turn"
    )
    rotor_inertia: _DriveTerm = Field(description="[kg m^2] J_m, at the motor")
    peak_torque: _Torque = Field(description="[N m] the motor's peak torque")
    continuous_torque: _Torque = Field(
        description="[N m] the motor's continuous (RMS) torque, at most its peak"
    )
    max_speed: _Speed | None = Field(None, description="[rad/s] the motor's maximum speed")
    max_speed_rpm: _Speed | None = Field(
        None, description="[rpm] the motor's maximum speed, instead of max_speed"
    )
    efficiency: Annotated[Number, Field(gt=0, le=1)] = Field(
        1.0, description="[-] eta of the gearbox: the joint's torque is N eta motor torque"
    )
    viscous: _DriveTerm = Field(
        0.0, description="[N m s/rad] the drive's viscous friction, at the joint"
    )
    coulomb: _DriveTerm = Field(0.0, description="[N m] the drive's Coulomb friction, at the joint")


class SizingRequest(_Request):
    """A plan to size drives for, and the candidates."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {  # the paper's eq. 29 segment, a motor direct and behind a gearbox of 100
                    "plan": {
                        "waypoints": [[10, -10], [-10, 10]],
                        "angle_unit": "deg",
                        "limits": {"torque": [1000, 1000], "velocity": [10000, 10000]},
                        "duty": {"dwell": 1.0},
                        "sample_period": 0.01,
                    },
                    "candidates": [
                        {
                            "name": "N = 100",
                            "gear_ratio": 100,
                            "rotor_inertia": 3.95e-6,
                            "peak_torque": 0.477,
                            "continuous_torque": 0.159,
                            "max_speed_rpm": 6000,
                            "efficiency": 0.9,
                        }
                    ],
                }
            ]
        }
    )

    plan: PlanRequest = Field(
        description="the body of POST /v1/plan; its limits are the mechanism's own, each "
        "candidate's are added to them (the smaller holds), its drive is the mechanism's own. "
        "Planned time-optimally with its method whatever its objective; its duration, if any, "
        "is the time a candidate must meet"
    )
    candidates: Annotated[list[SizingCandidate], Field(min_length=1, max_length=MAX_CANDIDATES)]


class JointLimits(_Response):
    """A candidate mapped to the joint, SI whatever the plan's angle_unit."""

    torque: float = Field(description="[N m] N eta peak_torque")
    velocity: float = Field(description="[rad/s] max_speed / N")
    rms_torque: float = Field(description="[N m] N eta continuous_torque")
    inertia: float = Field(description="[kg m^2] N^2 rotor_inertia, added to the plan's drive")


class SizingReason(_Response):
    """Why a candidate does not work: the problem its plan answers (as POST /v1/plan would)."""

    type: str
    title: str
    detail: str
    field: str | None = Field(description="the binding limit or input, e.g. limits.torque")
    index: int | None


class CandidateSizing(_Response):
    """One candidate's answer; the ratios are per actuator, to the candidate's own limits."""

    name: str
    gear_ratio: float
    joint: JointLimits
    works: bool = Field(
        description="a plan exists within every limit (RMS included) and, with the plan's "
        "duration, it is at most that"
    )
    duration: float | None = Field(description="[s] the time-optimal duration; null: no plan")
    torque_ratio: OutPair | None = Field(description="[-] peak |tau_i| / joint.torque")
    speed_ratio: OutPair | None = Field(description="[-] peak |theta_dot_i| / joint.velocity")
    rms_ratio: OutPair | None = Field(description="[-] rms_torque_i / joint.rms_torque")
    rms_torque: OutPair | None = Field(
        description="[N m] RMS torque of each actuator over the plan's duty cycle"
    )
    reason: SizingReason | None = Field(description="why it does not work; null if it does")


class SizingResponse(_Response):
    method: str = Field(description="the plan's method, which planned every candidate")
    objective: str = Field(description="time: sizing answers the time-optimal duration")
    required_duration: float | None = Field(description="[s] the plan's duration, if any")
    fastest: int | None = Field(
        description="index of the working candidate with the shortest duration; null if none"
    )
    candidates: list[CandidateSizing]
