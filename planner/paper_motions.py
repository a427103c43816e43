"""The paper's two test motions (Section 5), analytically, and as waypoint lists.

eq. 29: ``phi_y = 5 deg (t - 2)^2 - 10 deg``, ``phi_x = -5 deg (t - 2)^2 + 10 deg``, 0 <= t <= 2 s:
a straight segment from (10, -10) deg to (-10, 10) deg, decelerating to rest.
eq. 30: ``phi_y = 10 deg cos(pi t)``, ``phi_x = 10 deg sin(pi t)``, 0 <= t <= 2 s: a full circle of
radius 10 deg.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["EQ29_WAYPOINTS", "EQ30_WAYPOINTS", "PAPER_DURATION", "eq29", "eq30"]

FloatArray = NDArray[np.float64]

PAPER_DURATION = 2.0  # [s] both motions last 0 <= t <= 2 s
_DEG = np.pi / 180.0

EQ29_WAYPOINTS = np.radians([[10.0, -10.0], [-10.0, 10.0]])  # [rad] (2, 2)
EQ30_WAYPOINTS = np.radians(10.0) * np.stack(  # [rad] (73, 2): every 5 deg round the circle
    [np.cos(np.radians(np.arange(0, 361, 5))), np.sin(np.radians(np.arange(0, 361, 5)))], axis=1
)


def eq29(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """phi [rad], phi_dot [rad/s], phi_ddot [rad/s^2], each (N, 2), of eq. 29 at t (N,) [s]."""
    t = np.asarray(t, dtype=float)
    sign = np.array([1.0, -1.0])
    q = 5 * _DEG * (t - 2) ** 2
    phi = sign * q[:, None] - sign * 10 * _DEG
    phi_dot = sign * (10 * _DEG * (t - 2))[:, None]
    phi_ddot = sign * np.full((len(t), 1), 10 * _DEG)
    return phi, phi_dot, phi_ddot


def eq30(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """phi [rad], phi_dot [rad/s], phi_ddot [rad/s^2], each (N, 2), of eq. 30 at t (N,) [s]."""
    t = np.asarray(t, dtype=float)
    r, w = 10 * _DEG, np.pi
    c, s = np.cos(w * t), np.sin(w * t)
    phi = r * np.stack([c, s], axis=1)
    return phi, r * w * np.stack([-s, c], axis=1), -(w**2) * phi
