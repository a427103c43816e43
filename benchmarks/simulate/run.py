"""The plans replayed in MuJoCo: ``python -m benchmarks.simulate --out DIR [--quick]``.

On the paper's eq. 29 and eq. 30 motions and on a plan of every method (``--quick``: eq. 30
and the toppra plan), three checks (planner.mujoco.replay) and one what-if:

1. kinematics: MuJoCo assembles the loops at our IK actuator angles; the platform orientation
   it reaches against the requested one (``kinematics_max_error`` [rad], at most 1e-6);
2. inverse dynamics: the torques for which MuJoCo's forward dynamics (rigid limit) gives the
   planned actuator accelerations, against our ``rigid_body`` torques
   (``torque_agreement_max_abs`` [N m], at most 1e-3) and the ``paper`` model's; also the
   soft engine as it steps;
3. tracking: PD on the actuator angles, with and without our torques as feedforward, same gains
   (``tracking_error_max_feedforward`` at least 10 times below ``tracking_error_max_pd_only``,
   [rad]); open loop (torques only) drift reported;
4. links with real masses (LINK_MASS_REAL each): what the massless-link model leaves out;
5. every plan made with a drive and replayed in the model with it (benchmarks.simulate.drive):
   inverse dynamics, tracking against the no-drive plan's and with the drive left out of the
   feedforward, saturation of the force range.

Writes ``DIR/simulate.json`` (the four keys at the top level, worst case over the motions, SI
units; per-motion details under ``motions``, the drive's under ``drive``), ``DIR/simulate.md``
and the figures.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.simulate.drive import DRIVE_OMITTED_RATIO, DRIVE_TRACKING_FACTOR, measure_drives
from benchmarks.simulate.plans import PLAN_WAYPOINTS_DEG, PLANS, plan_input
from planner.model.dynamics import actuator_torque
from planner.model.mechanism import TABLE1
from planner.mujoco.mjcf import DAMPING_RATIO, IMPEDANCE, REFERENCE_STEPS, MjcfOptions
from planner.mujoco.replay import (
    DEFAULT_GAINS,
    check_inverse_dynamics,
    check_kinematics,
    motion_reference,
    reference,
    track,
)
from planner.mujoco.simulation import Simulation
from planner.paper_motions import PAPER_DURATION, eq29, eq30
from planner.trajectory import TrajectorySample

__all__ = [
    "KINEMATICS_THRESHOLD",
    "LINK_MASS_REAL",
    "PLANS",
    "TORQUE_THRESHOLD",
    "TRACKING_RATIO",
    "main",
    "measure_motion",
    "motions",
    "run",
]

KINEMATICS_THRESHOLD = 1e-6  # [rad] largest |phi_MuJoCo - phi| allowed
TORQUE_THRESHOLD = 1e-3  # [N m] largest |tau_MuJoCo - tau_rigid_body| allowed
TRACKING_RATIO = 10.0  # PD-only error over feedforward error, at least
LINK_MASS_REAL = 0.2  # [kg] of each link in the what-if model
ID_STRIDE = 1  # inverse dynamics on every sample of the full run ...
QUICK_ID_STRIDE = 10  # ... and on every 10th of --quick
PHI_X_ZERO = 1e-12  # [rad] samples with |phi_x| below this are where the paper model is exact


@dataclass(frozen=True)
class ReferenceMotion:
    """A named reference, sampled at the simulation's time step."""

    name: str
    source: str
    ref: TrajectorySample


def _plan(method: str, period: float) -> ReferenceMotion:
    from planner.planning import plan

    inp = plan_input(method)
    return ReferenceMotion(
        f"plan_{method}",
        f"{method} ({inp.objective}) through {list(PLAN_WAYPOINTS_DEG)} deg",
        reference(plan(inp), period),
    )


def motions(quick: bool, period: float) -> list[ReferenceMotion]:
    """The motions checked: eq. 29, eq. 30 and a plan of every method (quick: eq. 30 and the
    toppra plan)."""
    paper: dict[str, tuple[Callable[..., Any], str]] = {
        "eq29": (eq29, "paper eq. 29: straight segment, decelerating to rest"),
        "eq30": (eq30, "paper eq. 30: circle of radius 10 deg in 2 s"),
    }
    names = ("eq30",) if quick else ("eq29", "eq30")
    out = [
        ReferenceMotion(n, paper[n][1], motion_reference(paper[n][0], PAPER_DURATION, period))
        for n in names
    ]
    methods = ("toppra",) if quick else tuple(PLANS)
    return out + [_plan(m, period) for m in methods]


def _max(values: np.ndarray) -> float:
    return float(np.max(np.abs(values)))


def measure_motion(
    motion: ReferenceMotion, sim: Simulation, heavy: Simulation, stride: int
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The checks on one motion: its figures, and the series the plots draw."""
    ref = motion.ref
    start = time.perf_counter()
    kin = check_kinematics(sim, ref)
    rows = np.arange(0, len(ref.time), stride)
    sub = TrajectorySample(*(getattr(ref, f)[rows] for f in ref.__dataclass_fields__))
    ident = check_inverse_dynamics(sim, sub)
    with_links = check_inverse_dynamics(heavy, sub)
    paper = actuator_torque(sub.phi, sub.phi_dot, sub.phi_ddot, "paper", sim.mech, sim.mode)
    ff = track(sim, ref, DEFAULT_GAINS)
    pd = track(sim, ref, DEFAULT_GAINS, feedforward=False)
    open_loop = track(sim, ref, DEFAULT_GAINS, feedback=False)
    figures = {
        "kinematics_max_error": _max(kin),
        "torque_agreement_max_abs": _max(ident.rigid - sub.torque),
        "torque_agreement_paper_max_abs": _max(ident.rigid - paper),
        "torque_soft_engine_max_abs": _max(ident.soft - sub.torque),
        "link_mass_effect_max_abs": _max(with_links.rigid - sub.torque),
        "tracking_error_max_feedforward": float(ff.orientation_error.max()),
        "tracking_error_max_pd_only": float(pd.orientation_error.max()),
        "open_loop_drift_max": float(open_loop.orientation_error.max()),
        "open_loop_drift_final": float(open_loop.orientation_error[-1]),
        "torque_agreement_paper_at_phi_x_zero": _max(
            (ident.rigid - paper)[np.abs(sub.phi[:, 1]) <= PHI_X_ZERO]
        )
        if np.any(np.abs(sub.phi[:, 1]) <= PHI_X_ZERO)
        else None,
        "peak_torque": _max(ref.torque),
        "max_abs_phi_x": _max(ref.phi[:, 1]),
        "duration": float(ref.time[-1]),
        "samples": len(ref.time),
        "inverse_dynamics_samples": len(rows),
        "source": motion.source,
        "seconds": time.perf_counter() - start,
    }
    figures["tracking_ratio"] = figures["tracking_error_max_pd_only"] / max(
        figures["tracking_error_max_feedforward"], 1e-300
    )
    series = {
        "time": ref.time,
        "error_feedforward": ff.orientation_error,
        "error_pd_only": pd.orientation_error,
        "error_open_loop": open_loop.orientation_error,
        "id_time": sub.time,
        "torque_ours": sub.torque,
        "torque_mujoco": ident.rigid,
        "torque_paper": paper,
    }
    return figures, series


def run(quick: bool = False, out: Path | None = None) -> dict[str, Any]:
    """Every check on every motion; writes the JSON, markdown and figures into ``out``."""
    options = MjcfOptions()
    sim = Simulation(TABLE1, options=options)
    heavy = Simulation(TABLE1, options=MjcfOptions(link_mass=LINK_MASS_REAL))
    stride = QUICK_ID_STRIDE if quick else ID_STRIDE
    per_motion: dict[str, dict[str, Any]] = {}
    series: dict[str, dict[str, np.ndarray]] = {}
    for motion in motions(quick, options.timestep):
        per_motion[motion.name], series[motion.name] = measure_motion(motion, sim, heavy, stride)
    worst = {
        key: max(m[key] for m in per_motion.values())
        for key in (
            "kinematics_max_error",
            "torque_agreement_max_abs",
            "tracking_error_max_feedforward",
            "tracking_error_max_pd_only",
        )
    }
    ratio = min(m["tracking_ratio"] for m in per_motion.values())
    drive = measure_drives(quick, stride)
    results: dict[str, Any] = {
        **worst,
        "open_loop_drift_max": max(m["open_loop_drift_max"] for m in per_motion.values()),
        "tracking_ratio_min": ratio,
        "passed": {
            "kinematics": worst["kinematics_max_error"] <= KINEMATICS_THRESHOLD,
            "inverse_dynamics": worst["torque_agreement_max_abs"] <= TORQUE_THRESHOLD,
            "tracking": ratio >= TRACKING_RATIO,
            "drive": drive["torque_agreement_max_abs"] <= TORQUE_THRESHOLD
            and drive["tracking_factor_max"] <= DRIVE_TRACKING_FACTOR
            and drive["omitted_ratio_min"] >= DRIVE_OMITTED_RATIO
            and drive["saturated_steps"] == 0,
        },
        "thresholds": {
            "kinematics_max_error": KINEMATICS_THRESHOLD,
            "torque_agreement_max_abs": TORQUE_THRESHOLD,
            "tracking_ratio": TRACKING_RATIO,
        },
        "settings": {
            "quick": quick,
            "timestep": options.timestep,
            "integrator": options.integrator,
            "solref": [REFERENCE_STEPS * options.timestep, DAMPING_RATIO],
            "solimp_d": IMPEDANCE,
            "kp": list(DEFAULT_GAINS.kp),
            "kd": list(DEFAULT_GAINS.kd),
            "link_mass_real": LINK_MASS_REAL,
            "inverse_dynamics_stride": stride,
            "mujoco": sim.mujoco.__version__,
        },
        "motions": per_motion,
        "drive": drive,
        "figures": {},
    }
    if out is not None:
        from benchmarks.simulate.figures import write_figures
        from benchmarks.simulate.report import render_markdown

        out.mkdir(parents=True, exist_ok=True)
        results["figures"] = write_figures(series, out)
        (out / "simulate.json").write_text(json.dumps(results, indent=2) + "\n")
        (out / "simulate.md").write_text(render_markdown(results) + "\n")
    return results


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.simulate", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--out", type=Path, required=True, help="folder of the outputs")
    parser.add_argument("--quick", action="store_true", help="eq. 30 and one plan only")
    args = parser.parse_args(argv)
    results = run(args.quick, args.out)
    summary = {k: v for k, v in results.items() if k not in ("motions", "figures", "drive")}
    sys.stdout.write(json.dumps(summary, indent=2) + "\n")
    return 0 if all(results["passed"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
