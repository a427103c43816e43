"""The service's documented input limits, in SI units (reported by ``GET /v1/mechanism``).

They bound what one request may ask for, so that every accepted request has a finite answer
computed in bounded time and memory; they are not limits of the mechanism.
"""

from __future__ import annotations

import math

__all__ = [
    "DEFAULT_CACHE_BYTES",
    "DEFAULT_MAX_BODY_BYTES",
    "DEFAULT_MAX_TIME_LIMIT",
    "DEFAULT_QUEUE_TIMEOUT",
    "DEFAULT_RATE_BURST_FACTOR",
    "DEFAULT_SAMPLE_PERIOD",
    "DEFAULT_SOLVE_MARGIN",
    "DEFAULT_WORKERS",
    "DEFAULT_WORKER_MAX_RSS_MB",
    "MAX_ABS_ACCELERATION",
    "MAX_ABS_ANGLE",
    "MAX_ABS_JERK",
    "MAX_ABS_RATE",
    "MAX_COG_HEIGHT",
    "MAX_DEFAULT_DRAIN_TIMEOUT",
    "MAX_DRIVE_TERM",
    "MAX_DURATION",
    "MAX_EFFORT_WEIGHT",
    "MAX_GEAR_RATIO",
    "MAX_GRAVITY",
    "MAX_LIST_LENGTH",
    "MAX_MASS",
    "MAX_MOTOR_SPEED",
    "MAX_RADIUS",
    "MAX_SAMPLES",
    "MAX_SAMPLE_PERIOD",
    "MAX_TIME_LIMIT",
    "MAX_TORQUE",
    "MAX_WAYPOINTS",
    "MIN_MECHANISM_ANGLE",
    "MIN_SAMPLE_PERIOD",
    "RETRY_AFTER",
    "RETRY_AFTER_IN_FLIGHT",
]

MAX_LIST_LENGTH = 10_000  # [-] poses (or states) in one list of one request
DEFAULT_MAX_BODY_BYTES = 4 * 1024 * 1024  # [B] request body; 3 lists of 10000 pairs fit easily

MAX_ABS_ANGLE = 2.0 * math.pi  # [rad] |phi_y|, |phi_x|, |theta_i| (360 deg)
MAX_ABS_RATE = 1.0e3  # [rad/s] |phi_dot| componentwise; also velocity limits and path speeds
MAX_ABS_ACCELERATION = 1.0e5  # [rad/s^2] |phi_ddot| componentwise; also acceleration limits
MAX_ABS_JERK = 1.0e7  # [rad/s^3] jerk limits

MIN_MECHANISM_ANGLE = 1.0e-6  # [angle_unit] alpha1, alpha2, beta (sines below ~1e-154 underflow)
MAX_MASS = 1.0e6  # [kg] platform mass
MAX_RADIUS = 1.0e2  # [m] platform radius
MAX_COG_HEIGHT = 1.0e2  # [m] height of the centre of gravity above the pivot
MAX_GRAVITY = 1.0e2  # [m/s^2] magnitude of gravity

# POST /v1/plan
MAX_WAYPOINTS = 1000  # [-] waypoints of one plan
MAX_TORQUE = 1.0e4  # [N m] torque limits
MAX_DRIVE_TERM = 1.0e4  # [kg m^2], [N m s/rad], [N m] each term of a drive
# POST /v1/sizing
MAX_GEAR_RATIO = 1.0e4  # [-] a candidate's gear ratio
MAX_MOTOR_SPEED = 1.0e5  # [rad/s] or [rpm] a candidate motor's maximum speed
MAX_DURATION = 3600.0  # [s] requested duration
MAX_EFFORT_WEIGHT = 1.0e6  # [1/(N^2 m^2)] weight of the effort term of time_effort
MIN_SAMPLE_PERIOD = 1.0e-4  # [s] of the returned samples (10 kHz)
MAX_SAMPLE_PERIOD = 1.0  # [s]
DEFAULT_SAMPLE_PERIOD = 1.0e-3  # [s] (1 kHz)
MAX_SAMPLES = 100_000  # [-] samples of one returned trajectory: duration / sample_period + 1
MAX_TIME_LIMIT = 600.0  # [s] the largest time_limit the service can be configured to accept
DEFAULT_MAX_TIME_LIMIT = 60.0  # [s] the largest time_limit a request may ask for, by default
DEFAULT_SOLVE_MARGIN = 10.0  # [s] a plan may run this long past its time_limit before its
# worker process is stopped (the solvers check their budget between steps, not continuously)
DEFAULT_WORKERS = 2  # [-] solver processes
DEFAULT_QUEUE_TIMEOUT = 30.0  # [s] a plan waits this long at most for a free solver process
RETRY_AFTER = 5  # [s] Retry-After of a 503
MAX_DEFAULT_DRAIN_TIMEOUT = 25.0  # [s] cap of the default grace after SIGTERM: within the 30 s
# that Kubernetes gives by default (docker stop gives 10 s: run it with --time 30, see docs)
DEFAULT_CACHE_BYTES = 64 * 1024 * 1024  # [B] of recent plan results kept in memory (~100 plans)
DEFAULT_WORKER_MAX_RSS_MB = 2048  # [MB] a solver process resident past this after a plan is
# replaced. Measured with benchmarks.soak (docs/operations.md): a fresh one is ~425 MB, cheap
# plans keep it there, a heavy mix of expensive plans holds it at 1.5-1.9 GB; past that it is an
# outlier (a collocation of 1000 waypoints: ~2.5 GB) or growth without end (2.8 GB in minutes,
# measured in a version that built no collocation NLPs at start-up)
DEFAULT_RATE_BURST_FACTOR = 2.0  # [s] the token bucket's depth by default: 2 s of the rate
RETRY_AFTER_IN_FLIGHT = 1  # [s] Retry-After of a 429 for too many plans of one client in flight
