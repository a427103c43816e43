"""Shared test helpers: an independent statement of the geometry and workspace samplers.

The closures here are written straight from ERRATA.md with explicit rotation matrices, so that
tests compare the library's closed forms with a second, independent statement of the geometry.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from planner import Mechanism, WorkingMode, condition_number, reachable
from planner.kinematics import differential_kinematics

TABLE1 = Mechanism()
BOX_DEG = 25.0  # poses are drawn from this square [deg] and kept where reachable
WELL_INSIDE_COND = 50.0  # condition number below which a pose is well inside the workspace


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


EX, EY, EZ = np.eye(3)


def closure(leg: int, theta: float, phi: np.ndarray, mech: Mechanism = TABLE1) -> float:
    """``T_i . P_i - cos(alpha2)`` of one leg, straight from ERRATA.md."""
    r = rot_y(phi[0]) @ rot_x(phi[1])
    if leg == 0:
        t = rot_y(mech.beta) @ rot_x(theta) @ rot_y(-mech.alpha1) @ EX
        p = r @ EX
    else:
        t = rot_x(-mech.beta) @ rot_y(-theta) @ rot_x(mech.alpha1) @ EY
        p = r @ EY
    return float(t @ p - np.cos(mech.alpha2))


def well_inside(phi: np.ndarray, mode: WorkingMode = WorkingMode()) -> bool:
    """Reachable, and far enough from the boundary that finite differences are meaningful."""
    phi = np.atleast_2d(phi)
    if not reachable(phi, TABLE1, mode).all():
        return False
    # a small step in every direction must stay reachable too
    steps = phi + np.radians(0.2) * np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]])
    if not reachable(steps, TABLE1, mode).all():
        return False
    jac = differential_kinematics(phi, TABLE1, mode).jacobian
    return bool(condition_number(jac).max() < WELL_INSIDE_COND)


angles_deg = st.floats(-BOX_DEG, BOX_DEG, allow_nan=False)
poses = st.tuples(angles_deg, angles_deg).map(lambda p: np.radians(np.array(p)))
inner_poses = poses.filter(well_inside)


def random_workspace_poses(
    n: int, seed: int, mode: WorkingMode = WorkingMode(), box_deg: float = BOX_DEG
) -> np.ndarray:
    """``n`` seeded reachable poses (n, 2) [rad] drawn uniformly from a square of ``box_deg``."""
    rng = np.random.default_rng(seed)
    out = np.empty((0, 2))
    while len(out) < n:
        phi = np.radians(rng.uniform(-box_deg, box_deg, (4 * n, 2)))
        out = np.vstack([out, phi[reachable(phi, TABLE1, mode)]])
    return out[:n]
