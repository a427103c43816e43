"""``python -m benchmarks.fuzz``: seeded random plan requests, each response audited (see its
``run`` module); ``cases`` keeps the fuzz's fixed requests, ``envelopes`` and ``payloads`` the
torque-speed envelopes and payload ranges it draws and audits."""

from benchmarks.fuzz.cases import EDGE_REQUESTS, REGRESSION_REQUESTS, START_REGRESSION_REQUESTS
from benchmarks.fuzz.run import (
    audit,
    audit_drawn,
    main,
    random_request,
    requests_for,
    run,
    start_request,
)

__all__ = [
    "EDGE_REQUESTS",
    "REGRESSION_REQUESTS",
    "START_REGRESSION_REQUESTS",
    "audit",
    "audit_drawn",
    "main",
    "random_request",
    "requests_for",
    "run",
    "start_request",
]
