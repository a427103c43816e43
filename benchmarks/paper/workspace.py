"""Fig. 18's data: the workspace square, its reachable part and the condition number of J.

``workspace_map`` samples the square; ``workspace_numbers`` sums it up. Used by benchmarks.paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.model.kinematics import condition_number, differential_kinematics, reachable
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode

__all__ = [
    "INNER_HALF_WIDTH",
    "QUICK_WORKSPACE_STEP",
    "WORKSPACE_HALF_WIDTH",
    "WORKSPACE_STEP",
    "WorkspaceMap",
    "workspace_map",
    "workspace_numbers",
]

FloatArray = NDArray[np.float64]

WORKSPACE_HALF_WIDTH = math.radians(20.0)  # [rad] Fig. 18 covers |phi_y|, |phi_x| <= this
WORKSPACE_STEP = math.radians(0.25)  # [rad] Fig. 18 grid step of the full run
QUICK_WORKSPACE_STEP = math.radians(2.0)  # [rad] Fig. 18 grid step of --quick
INNER_HALF_WIDTH = math.radians(15.0)  # [rad] a smaller square, away from the singular corner


@dataclass(frozen=True)
class WorkspaceMap:
    """Fig. 18 data on a square grid: axes (M,) [rad], values (M, M) indexed [phi_x, phi_y]."""

    phi_y: FloatArray
    phi_x: FloatArray
    condition: FloatArray  # NaN where unreachable
    closure1: NDArray[np.bool_]  # leg 1's closure has a real solution
    closure2: NDArray[np.bool_]
    reachable: NDArray[np.bool_]


def workspace_map(
    half_width: float,
    step: float,
    mech: Mechanism = TABLE1,
    mode: WorkingMode = DEFAULT_WORKING_MODE,
) -> WorkspaceMap:
    """Condition number of J over the square |phi_y|, |phi_x| <= half_width, unreachable masked.

    Closure i has a real solution iff the angle alpha3i between B_i and P_i (eqs. 10, 12) lies in
    ``[|alpha1 - alpha2|, alpha1 + alpha2]``; ``reachable`` also excludes the poses beyond the
    forward-kinematic singularity (docs/model.md, the errata's last note).
    """
    axis = np.linspace(-half_width, half_width, round(2 * half_width / step) + 1)
    phi_y, phi_x = np.meshgrid(axis, axis, indexing="xy")
    phi = np.column_stack([phi_y.ravel(), phi_x.ravel()])
    b = mech.beta
    cos_a31 = np.cos(phi[:, 0]) * math.cos(b) + np.sin(phi[:, 0]) * math.sin(b)  # eq. 10
    cos_a32 = np.cos(phi[:, 1]) * math.cos(b) - np.cos(phi[:, 0]) * np.sin(phi[:, 1]) * math.sin(
        b
    )  # eq. 12
    lo, hi = abs(mech.alpha1 - mech.alpha2), mech.alpha1 + mech.alpha2

    def solvable(cosine: FloatArray) -> NDArray[np.bool_]:
        angle = np.arccos(np.clip(cosine, -1.0, 1.0))
        return (angle >= lo) & (angle <= hi)

    inside = reachable(phi, mech, mode)
    cond = np.full(len(phi), np.nan)
    cond[inside] = condition_number(differential_kinematics(phi[inside], mech, mode).jacobian)
    shape = phi_y.shape
    return WorkspaceMap(
        axis, axis, cond.reshape(shape), solvable(cos_a31).reshape(shape),
        solvable(cos_a32).reshape(shape), inside.reshape(shape),
    )  # fmt: skip


def workspace_numbers(ws: WorkspaceMap, mech: Mechanism = TABLE1) -> dict[str, Any]:
    """Ranges of the condition number and the parts of the square that cannot be reached."""
    py, px = np.meshgrid(ws.phi_y, ws.phi_x, indexing="xy")
    inner = (np.abs(py) <= INNER_HALF_WIDTH + 1e-12) & (np.abs(px) <= INNER_HALF_WIDTH + 1e-12)
    cond = ws.condition
    k = np.unravel_index(np.nanargmax(cond), cond.shape)
    beyond = ws.closure1 & ws.closure2 & ~ws.reachable
    out: dict[str, Any] = {
        "half_width": float(ws.phi_y[-1]),
        "step": float(ws.phi_y[1] - ws.phi_y[0]),
        "poses": int(cond.size),
        "reachable_fraction": float(np.mean(ws.reachable)),
        "closure1_unsolvable": int(np.sum(~ws.closure1)),
        "closure2_unsolvable": int(np.sum(~ws.closure2)),
        "beyond_singularity": int(np.sum(beyond)),
        "condition_min": float(np.nanmin(cond)),
        "condition_max": float(np.nanmax(cond)),
        "condition_max_pose": [float(py[k]), float(px[k])],
        "inner_half_width": INNER_HALF_WIDTH,
        "inner_reachable_fraction": float(np.mean(ws.reachable[inner])),
        "inner_condition_min": float(np.nanmin(cond[inner])),
        "inner_condition_max": float(np.nanmax(cond[inner])),
        "leg1_min_phi_y": mech.beta - (mech.alpha1 + mech.alpha2),  # at any phi_x, from eq. 10
        "leg2_max_phi_x_at_phi_y_0": mech.alpha1 + mech.alpha2 - mech.beta,  # from eq. 12
    }
    if beyond.any():
        out["beyond_singularity_box"] = {
            "phi_y": [float(py[beyond].min()), float(py[beyond].max())],
            "phi_x": [float(px[beyond].min()), float(px[beyond].max())],
        }
    return out
