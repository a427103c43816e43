"""The plans with a drive, replayed in MuJoCo with it (``benchmarks.simulate``'s drive table).

For every method, the plan of benchmarks.simulate.plans made with BENCH_DRIVE, in the model
with that drive and the plan's torque limit as force range (planner.mujoco.actuators), against
the same plan made and replayed without a drive:

1. inverse dynamics: MuJoCo's torques for the planned accelerations against the plan's (the
   mechanism's and the drive's), apart from the samples of the friction band
   (planner.mujoco.replay.friction_band), where MuJoCo's dry friction takes the other side;
2. tracking with the same PD: the drive's plan with its torques as feedforward (max and RMS of
   the orientation error), against the no-drive plan without a drive, and with the
   mechanism's torques alone as feedforward (the drive left out);
3. saturation: steps whose commanded torque exceeds the force range (planner.mujoco.actuators).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from benchmarks.simulate.plans import PLANS, plan_input
from planner.model.drive import Drive
from planner.mujoco.actuators import plan_options, saturation
from planner.mujoco.mjcf import MjcfOptions
from planner.mujoco.replay import (
    DEFAULT_GAINS,
    TrackingRun,
    check_inverse_dynamics,
    friction_band,
    friction_rate,
    reference,
    track,
    without_drive,
)
from planner.mujoco.simulation import Simulation
from planner.trajectory import TrajectorySample

__all__ = [
    "BENCH_DRIVE",
    "DRIVE_OMITTED_RATIO",
    "DRIVE_TRACKING_FACTOR",
    "measure_drive",
    "measure_drives",
]

# Reflected to the joint, both actuators: a 1e-4 kg m^2 rotor behind a 22:1 gearbox, its
# viscous and dry friction; at the plans' 2 rad/s and 20 rad/s^2, 1, 1 and 0.2 N m of 5.
BENCH_DRIVE = Drive(inertia=0.05, viscous=0.5, coulomb=0.2)  # [kg m^2], [N m s/rad], [N m]
DRIVE_TRACKING_FACTOR = 10.0  # the drive's plan tracks within this times the no-drive error
DRIVE_OMITTED_RATIO = 10.0  # leaving the drive out of the feedforward: at least this worse


def _every(ref: TrajectorySample, stride: int) -> TrajectorySample:
    rows = np.arange(0, len(ref.time), stride)
    return TrajectorySample(*(getattr(ref, f)[rows] for f in ref.__dataclass_fields__))


def _errors(run: TrackingRun) -> tuple[float, float]:
    error = run.orientation_error
    return float(error.max()), float(np.sqrt(np.mean(error**2)))


def measure_drive(method: str, drive: Drive, stride: int) -> dict[str, Any]:
    """The three checks of one method's plan (module docstring), SI units."""
    from planner.planning import plan

    bare_input, drive_input = plan_input(method), plan_input(method, drive)
    bare_options, options = plan_options(bare_input), plan_options(drive_input)
    period = options.timestep
    bare_plan, drive_plan = plan(bare_input), plan(drive_input)
    bare_ref, ref = reference(bare_plan, period), reference(drive_plan, period)
    bare_sim, sim = Simulation(options=bare_options), Simulation(options=options)

    sub = _every(ref, stride)
    ident = check_inverse_dynamics(sim, sub)
    band = friction_band(sub, period)
    difference = np.abs(ident.rigid - sub.torque)
    bare = track(bare_sim, bare_ref, DEFAULT_GAINS)
    fed = track(sim, ref, DEFAULT_GAINS, drive=drive)
    omitted = track(sim, without_drive(ref, drive), DEFAULT_GAINS)
    bare_sat = saturation(bare.torque, bare.theta_dot, bare_options)
    fed_sat = saturation(fed.torque, fed.theta_dot, options)
    figures: dict[str, Any] = {
        "duration": drive_plan.duration,
        "duration_no_drive": bare_plan.duration,
        "torque_agreement_max_abs": float(difference[~band].max()),
        "friction_band_samples": int(band.sum()),
        "friction_band_max_abs": float(difference[band].max()) if band.any() else None,
        "inverse_dynamics_samples": len(sub.time),
        "saturated_steps": fed_sat.count,
        "saturated_steps_no_drive": bare_sat.count,
        "max_torque_ratio": max(fed_sat.max_ratio),
    }
    for key, run in (("no_drive", bare), ("feedforward", fed), ("omitted", omitted)):
        figures[f"tracking_error_max_{key}"], figures[f"tracking_error_rms_{key}"] = _errors(run)
    figures["tracking_factor"] = figures["tracking_error_max_feedforward"] / max(
        figures["tracking_error_max_no_drive"], 1e-300
    )
    figures["omitted_ratio"] = figures["tracking_error_max_omitted"] / max(
        figures["tracking_error_max_feedforward"], 1e-300
    )
    return figures


def measure_drives(quick: bool, stride: int, drive: Drive = BENCH_DRIVE) -> dict[str, Any]:
    """``measure_drive`` of every method (quick: toppra), the worst figures and the verdict."""
    methods = ("toppra",) if quick else tuple(PLANS)
    plans = {m: measure_drive(m, drive, stride) for m in methods}
    worst = {
        "torque_agreement_max_abs": max(p["torque_agreement_max_abs"] for p in plans.values()),
        "tracking_factor_max": max(p["tracking_factor"] for p in plans.values()),
        "omitted_ratio_min": min(p["omitted_ratio"] for p in plans.values()),
        "saturated_steps": sum(p["saturated_steps"] for p in plans.values()),
    }
    return {
        **worst,
        "drive": {"inertia": drive.inertia, "viscous": drive.viscous, "coulomb": drive.coulomb},
        "friction_rate": friction_rate(MjcfOptions().timestep),
        "thresholds": {
            "tracking_factor": DRIVE_TRACKING_FACTOR,
            "omitted_ratio": DRIVE_OMITTED_RATIO,
            "saturated_steps": 0,
        },
        "plans": plans,
    }
