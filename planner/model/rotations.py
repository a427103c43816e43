"""Rotation matrices about the coordinate axes and their derivatives, vectorised.

``R(a) = I + sin(a) K + (1 - cos(a)) K^2`` with ``K`` the cross-product matrix of the axis, so
``dR/da = cos(a) K + sin(a) K^2`` and ``d2R/da2 = -sin(a) K + cos(a) K^2``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["AXIS_X", "AXIS_Y", "axis_rotation"]

FloatArray = NDArray[np.float64]

AXIS_X = 0
AXIS_Y = 1


def _cross_matrix(axis: int) -> FloatArray:
    e = np.zeros(3)
    e[axis] = 1.0
    return np.array([[0.0, -e[2], e[1]], [e[2], 0.0, -e[0]], [-e[1], e[0], 0.0]])


def axis_rotation(axis: int, angle: FloatArray | float, order: int = 0) -> FloatArray:
    """The ``order``-th derivative (0, 1 or 2) of the rotation by ``angle`` [rad] about ``axis``.

    ``angle``: shape (...,); returns shape (..., 3, 3).
    """
    a = np.asarray(angle, dtype=float)[..., None, None]
    k = _cross_matrix(axis)
    k2 = k @ k
    s, c = np.sin(a), np.cos(a)
    if order == 0:
        return np.eye(3) + s * k + (1.0 - c) * k2
    if order == 1:
        return c * k + s * k2
    if order == 2:
        return -s * k + c * k2
    raise ValueError(f"order must be 0, 1 or 2, got {order}")
