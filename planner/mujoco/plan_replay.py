"""A plan replayed in MuJoCo with its drive and force range, summarised: the recipe of
docs/simulation.md ("A plan with its drive") as one function, what ``spm-planner replay`` prints.

The model carries the plan's drive and force range (planner.mujoco.actuators.plan_options); a PD
controller tracks the plan's 1 ms reference twice: with the plan's torques as feedforward (the
drive's terms included), and with the mechanism's torques alone (``without_drive``). The run
with the feedforward is checked for saturation against the force range and the plan's own
torque-speed envelope (``saturation``). Tracking errors are per actuator, ``|theta_MuJoCo -
theta_ref|``, and of the platform, the angle between MuJoCo's platform frame and the plan's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.mujoco.actuators import Saturation, plan_options, saturation
from planner.mujoco.replay import (
    DEFAULT_GAINS,
    PdGains,
    TrackingRun,
    reference,
    track,
    without_drive,
)
from planner.mujoco.simulation import Simulation
from planner.problem import PlanInput
from planner.trajectory import Trajectory, TrajectorySample

__all__ = ["PlanReplay", "Tracking", "replay_plan"]

FloatArray = NDArray[np.float64]
Pair = tuple[float, float]


@dataclass(frozen=True)
class Tracking:
    """One run's errors: per actuator the largest and the RMS |theta - theta_ref| [rad] over the
    reference's samples, and the platform's largest orientation error [rad]."""

    max_error: Pair
    rms_error: Pair
    max_orientation_error: float

    @classmethod
    def of(cls, run: TrackingRun, ref: TrajectorySample) -> Tracking:
        error = np.abs(run.theta - ref.theta)
        peak, rms = error.max(axis=0), np.sqrt(np.mean(error**2, axis=0))
        return cls(
            (float(peak[0]), float(peak[1])),
            (float(rms[0]), float(rms[1])),
            float(run.orientation_error.max()),
        )


@dataclass(frozen=True)
class PlanReplay:
    """A plan's replay: ``duration`` [s] of the plan, ``steps`` of ``timestep`` [s];
    ``fed``, the tracking with the plan's feedforward, ``drive_left_out``, with the
    mechanism's torques alone; ``saturation`` of the run with the feedforward; per actuator
    ``peak_torque`` [N m], its largest commanded |tau|, and ``force_range`` [N m] (None:
    unlimited)."""

    duration: float
    timestep: float
    steps: int
    gains: PdGains
    fed: Tracking
    drive_left_out: Tracking
    saturation: Saturation
    peak_torque: Pair
    force_range: Pair | None


def replay_plan(
    inp: PlanInput, trajectory: Trajectory, gains: PdGains = DEFAULT_GAINS
) -> PlanReplay:
    """Replay ``trajectory``, the plan of ``inp``, in a model with ``inp``'s drive and force
    range (see the module's docstring). Needs mujoco (the ``sim`` extra)."""
    options = plan_options(inp)
    sim = Simulation(inp.mech, inp.mode, options)
    ref = reference(trajectory, options.timestep)
    fed = track(sim, ref, gains, drive=inp.drive)
    left_out = track(sim, without_drive(ref, inp.drive), gains)
    peak = np.abs(fed.torque).max(axis=0)
    return PlanReplay(
        duration=float(trajectory.duration),
        timestep=options.timestep,
        steps=len(ref.time) - 1,
        gains=gains,
        fed=Tracking.of(fed, ref),
        drive_left_out=Tracking.of(left_out, ref),
        saturation=saturation(fed.torque, fed.theta_dot, options, inp.limits.torque_speed),
        peak_torque=(float(peak[0]), float(peak[1])),
        force_range=options.force_range,
    )
