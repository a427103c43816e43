"""The fuzz's torque-speed envelopes (``--envelopes``): drawn, and audited.

A drawn envelope is what a servo behind a gearbox has: flat up to a knee, then falling, more
steeply on its last segment (concave), to a top speed near the velocity limit. It is feasible
by construction: its torque at speed 0 is at least ENVELOPE_MARGIN times the route's static
torque (with a drive, plus its Coulomb friction), so a slowed plan keeps it, as the torque
limits' draw makes sure for them (``benchmarks.fuzz.run``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.problem import PlanInput

__all__ = ["ENVELOPE_MARGIN", "envelope_problems", "with_envelope"]

FloatArray = NDArray[np.float64]

ENVELOPE_MARGIN = 1.05  # the envelope's stall torque is at least this times the static torque
STALL_SHARE = (0.8, 1.3)  # the stall torque, times the torque limit (then at least the above)
TOP_SHARE = (0.6, 1.5)  # the top speed, times the velocity limit
KNEE_SHARE = (0.2, 0.7)  # the knee, times the top speed
END_SHARE = (0.15, 0.6)  # the torque at the top speed, times the stall torque


def with_envelope(
    request: dict[str, Any], static: float, rng: np.random.Generator
) -> dict[str, Any]:
    """``request`` with a concave torque-speed envelope per actuator (module docstring);
    ``static`` [N m] the largest static torque along its route."""
    torque = np.asarray(request["limits"]["torque"], dtype=float)
    coulomb = np.asarray(request.get("drive", {}).get("coulomb", [0.0, 0.0]), dtype=float)
    velocity = np.asarray(request["limits"]["velocity"], dtype=float)  # [deg/s]
    curves = []
    for i in range(2):
        stall = max(torque[i] * rng.uniform(*STALL_SHARE), ENVELOPE_MARGIN * (static + coulomb[i]))
        top = velocity[i] * rng.uniform(*TOP_SHARE)
        knee = top * rng.uniform(*KNEE_SHARE)
        end = stall * rng.uniform(*END_SHARE)
        # a point between the knee and the top, below the chord: the last segment is steeper
        middle = knee + (top - knee) * rng.uniform(0.3, 0.7)
        chord = stall + (end - stall) * (middle - knee) / (top - knee)
        bend = chord + (stall - chord) * rng.uniform(0.0, 0.8)
        points = [[0.0, stall], [knee, stall], [middle, bend], [top, end]]
        curves.append([[float(s), float(t)] for s, t in points])
    envelope: Any = curves if rng.uniform() < 0.5 else curves[0]
    return {**request, "limits": {**request["limits"], "torque_speed": envelope}}


def envelope_problems(
    request: PlanInput, theta_dot: FloatArray, tau: FloatArray, reported: Any, tol: float
) -> tuple[list[str], float | None]:
    """What is wrong with the samples' rates and torques (N, 2) [rad/s], [N m] against the
    request's envelope, read on its own curve (not through its lines): a torque above the
    curve at its speed (or a speed beyond its last), or ``verification.max_envelope_ratio``
    (``reported``) missing or below the samples'; and the samples' worst torque against the
    curve's, or None without an envelope."""
    envelope = request.limits.torque_speed
    if envelope is None or len(tau) == 0:
        return [], None
    rate = np.abs(theta_dot)
    allowed = envelope.torque_at(rate)
    beyond = rate > envelope.top_speed * tol
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(allowed > 0, np.abs(tau) / allowed, np.inf)
    worst = float(ratio.max())
    problems = []
    if beyond.any():
        problems.append(f"a rate beyond the envelope's last speed ({rate.max():.9g} rad/s)")
    if worst > tol:
        problems.append(f"torque reaches {worst:.9g} x the envelope at its speed")
    lines = float(envelope.ratio(tau, theta_dot).max())
    if reported is None:
        problems.append("verification.max_envelope_ratio is missing")
    elif lines > max(reported) * (1 + 1e-9):
        problems.append(f"verification reports envelope {max(reported):.9g}, samples {lines:.9g}")
    return problems, worst
