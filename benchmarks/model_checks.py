"""The model's accuracy, measured: ``python -m benchmarks.model_checks [--out DIR]``.

- the IK/FK round trip, max |FK(IK(phi)) - phi| over a dense grid of the reachable workspace;
- the largest error of the Jacobian against central finite differences of IK, Richardson-
  extrapolated (steps h and h/2, so the truncation error is O(h^4)), relative to the Jacobian's
  largest entry at that pose, over the poses well inside the workspace;
- the rigid-body energy balance: max |E(t) - E(0) - integral of tau . theta_dot| relative to the
  largest |E(t) - E(0)|, along a smooth motion, the integral by Simpson's rule.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.integrate import cumulative_simpson

from planner import (
    actuator_torque,
    condition_number,
    differential_kinematics,
    forward_kinematics,
    inverse_kinematics,
    reachable,
)
from planner.model.dynamics import RigidBodyModel, potential_energy
from planner.model.kinematics import actuator_rates
from planner.model.mechanism import TABLE1

__all__ = ["main", "measure"]

GRID_STEP_DEG = 0.1  # [deg] of the workspace grid
FD_STEP = 2e-6  # [rad] central-difference step h (h/2 too, then extrapolated)
WELL_INSIDE_COND = 50.0  # poses with a larger condition number are left out of the FD check
ENERGY_SAMPLES = 20001  # time samples of the 2 s energy-balance motion


def _central_difference(phi: np.ndarray, h: float) -> np.ndarray:
    """d theta / d phi by central differences of IK with step h [rad], shape (N, 2, 2)."""
    out = np.empty((len(phi), 2, 2))
    for j in range(2):
        step = np.zeros(2)
        step[j] = h
        out[:, :, j] = (inverse_kinematics(phi + step) - inverse_kinematics(phi - step)) / (2 * h)
    return out


def measure(step_deg: float = GRID_STEP_DEG) -> dict[str, float | int]:
    """The three accuracy figures, and how many poses each was measured on."""
    axis = np.radians(np.arange(-25.0, 25.0 + step_deg / 2, step_deg))
    phi = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
    phi = phi[reachable(phi, TABLE1)]
    round_trip = float(np.abs(forward_kinematics(inverse_kinematics(phi)) - phi).max())
    jac = differential_kinematics(phi).jacobian
    inside = phi[condition_number(jac) < WELL_INSIDE_COND]
    inside = inside[reachable(inside + FD_STEP, TABLE1) & reachable(inside - FD_STEP, TABLE1)]
    jac = differential_kinematics(inside).jacobian
    fd = (4 * _central_difference(inside, FD_STEP / 2) - _central_difference(inside, FD_STEP)) / 3
    jac_error = float((np.abs(jac - fd).max(axis=(1, 2)) / np.abs(jac).max(axis=(1, 2))).max())
    t = np.linspace(0.0, 2.0, ENERGY_SAMPLES)
    amp, freq = np.radians([9.0, 8.0]), np.array([4.0, 5.0])
    motion = amp * np.sin(np.outer(t, freq))
    rate, accel = amp * freq * np.cos(np.outer(t, freq)), -amp * freq**2 * np.sin(np.outer(t, freq))
    tau = actuator_torque(motion, rate, accel, "rigid_body")
    theta_dot, _ = actuator_rates(differential_kinematics(motion), rate, accel)
    work = cumulative_simpson(np.sum(tau * theta_dot, axis=1), x=t, initial=0.0)
    mass = RigidBodyModel(TABLE1).mass_matrix(motion)
    energy = 0.5 * np.einsum("ni,nij,nj->n", rate, mass, rate) + potential_energy(motion, TABLE1)
    change = energy - energy[0]
    return {
        "ik_fk_round_trip_max_rad": round_trip,
        "round_trip_poses": len(phi),
        "jacobian_fd_max_relative_error": jac_error,
        "jacobian_fd_poses": len(inside),
        "energy_balance_relative_residual": float(
            np.abs(work - change).max() / np.abs(change).max()
        ),
        "energy_balance_samples": ENERGY_SAMPLES,
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="directory for model_checks.json")
    parser.add_argument("--step", type=float, default=GRID_STEP_DEG, help="grid step [deg]")
    args = parser.parse_args(argv)
    numbers = measure(args.step)
    text = json.dumps(numbers, indent=2)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "model_checks.json").write_text(text + "\n")
    sys.stdout.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
