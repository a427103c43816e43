"""Shared test helpers: an independent statement of the geometry and workspace samplers.

The closures here are written from the errata of docs/model.md, with explicit rotation
matrices, so that tests compare the library's closed forms with a second, independent
statement of the geometry.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from planner import Mechanism, WorkingMode, condition_number, reachable
from planner.model.kinematics import differential_kinematics

TABLE1 = Mechanism()
BOX_DEG = 25.0  # poses are drawn from this square [deg] and kept where reachable


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


EX, EY, EZ = np.eye(3)


def closure(leg: int, theta: float, phi: np.ndarray, mech: Mechanism = TABLE1) -> float:
    """``T_i . P_i - cos(alpha2)`` of one leg, straight from the errata."""
    r = rot_y(phi[0]) @ rot_x(phi[1])
    if leg == 0:
        t = rot_y(mech.beta) @ rot_x(theta) @ rot_y(-mech.alpha1) @ EX
        p = r @ EX
    else:
        t = rot_x(-mech.beta) @ rot_y(-theta) @ rot_x(mech.alpha1) @ EY
        p = r @ EY
    return float(t @ p - np.cos(mech.alpha2))


def interior_margin(phi: np.ndarray, mode: WorkingMode = WorkingMode()) -> tuple[bool, float]:
    """Whether every pose of ``phi`` (N, 2) [rad] is reachable, and their largest cond(J)."""
    phi = np.atleast_2d(phi)
    if not reachable(phi, TABLE1, mode).all():
        return False, math.inf
    return True, float(condition_number(differential_kinematics(phi, TABLE1, mode).jacobian).max())


# The interior is a square proven by test_kinematics.test_interior_square_is_well_inside: every
# pose of it is reachable with cond(J) < INTERIOR_COND, so finite differences with steps up to
# 1e-3 rad are meaningful at every pose drawn from it; no filter, nothing rejected by chance.
INTERIOR_DEG = 15.0  # [deg] half-width of the interior square of the default working mode
INTERIOR_COND = 10.0  # cond(J) bound over the interior square (measured 7.06)

angles_deg = st.floats(-BOX_DEG, BOX_DEG, allow_nan=False)
poses = st.tuples(angles_deg, angles_deg).map(lambda p: np.radians(np.array(p)))
interior_angles_deg = st.floats(-INTERIOR_DEG, INTERIOR_DEG, allow_nan=False)
interior_poses = st.tuples(interior_angles_deg, interior_angles_deg).map(
    lambda p: np.radians(np.array(p))
)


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
