"""Which plans are cheap: predicted from the method, the waypoints and the samples asked for.

The service keeps solver processes for cheap plans (``SPM_CHEAP_WORKERS``, api.plan.pool's
lanes), so that a small plan never waits behind large ones. ``is_cheap(job)`` predicts it before
the solve from what the request says, by the table CHEAP_WAYPOINTS: a plan is cheap when its
method takes well under CHEAP_SECONDS for that many waypoints, and it asks for few samples (the
sampling, the dense verification and the rendering grow with them, ~60 us a sample).

Measured in one solver process (BLAS on one thread), whole solve and JSON body, 100 Hz samples
unless said (docs/operations.md):

===========  =============================================================================
method       seconds
===========  =============================================================================
toppra       3 waypoints 0.01; 100: 0.02; 1000: 0.07 (0.8 at 1 kHz, 12,000 samples)
ruckig       3 waypoints 0.08; 100: 0.06; 1000: 3.6
socp         3 waypoints 0.09; 30 at 1 kHz: 0.14; 50: 0.27; 100: 0.26; 1000: 1.3
collocation  3 waypoints 1.0; 20: 1.3; 100: 6.9; 300: 34; 1000: over 60 (its time_limit)
===========  =============================================================================
"""

from __future__ import annotations

from api.plan.job import PlanJob

__all__ = [
    "CHEAP_MAX_SAMPLES",
    "CHEAP_MIN_SAMPLE_PERIOD",
    "CHEAP_SECONDS",
    "CHEAP_WAYPOINTS",
    "is_cheap",
]

CHEAP_SECONDS = 0.3  # [s] what a cheap plan takes at most, about: the cheap lane's wait
# [-] the most waypoints of a plan predicted cheap, by method (a method not named: never)
CHEAP_WAYPOINTS = {"toppra": 100, "ruckig": 30, "socp": 30, "collocation": 0}
CHEAP_MIN_SAMPLE_PERIOD = 1e-3  # [s] a finer sampling (over 1 kHz) is not cheap
CHEAP_MAX_SAMPLES = 20_000  # [-] of a plan with a given duration (duration / sample_period)


def is_cheap(job: PlanJob) -> bool:
    """Whether ``job`` is predicted to take well under CHEAP_SECONDS (module docstring)."""
    plan = job.input
    if len(plan.waypoints) > CHEAP_WAYPOINTS.get(plan.method, 0):
        return False
    period = plan.sample_period
    if period is not None and period < CHEAP_MIN_SAMPLE_PERIOD:
        return False
    return not (
        plan.duration is not None
        and period is not None
        and plan.duration / period > CHEAP_MAX_SAMPLES
    )
