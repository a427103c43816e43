"""The service's documented input limits, in SI units (reported by ``GET /v1/mechanism``).

They bound what one request may ask for, so that every accepted request has a finite answer
computed in bounded time and memory; they are not limits of the mechanism.
"""

from __future__ import annotations

import math

__all__ = [
    "DEFAULT_MAX_BODY_BYTES",
    "MAX_ABS_ACCELERATION",
    "MAX_ABS_ANGLE",
    "MAX_ABS_RATE",
    "MAX_COG_HEIGHT",
    "MAX_GRAVITY",
    "MAX_LIST_LENGTH",
    "MAX_MASS",
    "MAX_RADIUS",
]

MAX_LIST_LENGTH = 10_000  # [-] poses (or states) in one list of one request
DEFAULT_MAX_BODY_BYTES = 4 * 1024 * 1024  # [B] request body; 3 lists of 10000 pairs fit easily

MAX_ABS_ANGLE = 2.0 * math.pi  # [rad] |phi_y|, |phi_x|, |theta_i| (360 deg)
MAX_ABS_RATE = 1.0e3  # [rad/s] |phi_dot| componentwise
MAX_ABS_ACCELERATION = 1.0e5  # [rad/s^2] |phi_ddot| componentwise

MAX_MASS = 1.0e6  # [kg] platform mass
MAX_RADIUS = 1.0e2  # [m] platform radius
MAX_COG_HEIGHT = 1.0e2  # [m] height of the centre of gravity above the pivot
MAX_GRAVITY = 1.0e2  # [m/s^2] magnitude of gravity
