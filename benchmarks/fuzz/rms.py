"""The fuzz's audit of ``stats.rms_torque``: against the RMS limit and the returned samples.

The samples' RMS is the trapezoid rule on them, which is only as good as they resolve the
torque: the audit allows the rule's own error, estimated from the same rule on every other
sample, and audits only samples RMS_AUDIT_PERIOD apart at most.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from benchmarks.fuzz.payloads import box_points
from planner.model.dynamics import actuator_torque
from planner.problem import PlanInput

__all__ = ["RMS_AUDIT_PERIOD", "RMS_AUDIT_TOL", "rms_problems"]

RMS_AUDIT_TOL = 0.05  # relative: stats.rms_torque against the trapezoid rule on the samples
RMS_AUDIT_PERIOD = 0.002  # [s] coarser samples miss a jerk-limited torque's spikes: not audited


def rms_problems(
    request: PlanInput, s: Any, reported: Any, worst: dict[str, float], ratio_tol: float
) -> list[str]:
    """What is wrong with ``stats.rms_torque`` (``reported``): missing, over the RMS limit, or
    off the samples' largest RMS over the payload box's points (drive included, trapezoid
    rule, end pose held over the dwell) by more than RMS_AUDIT_TOL plus the rule's error (its
    difference from the rule on every other sample: first order where the torque switches
    within a period); only on samples RMS_AUDIT_PERIOD apart at most (at 10 ms a steep
    jerk-limited torque's spikes fall between them: 14% off)."""
    if reported is None:
        return ["stats.rms_torque is missing"]
    rms = np.asarray(reported, dtype=float)
    dwell = request.duty.dwell
    zero = np.zeros((1, 2))
    drive = request.drive.torque(s.theta_dot, s.theta_ddot)
    every = np.arange(len(s.time))
    other = np.unique(np.append(every[::2], every[-1]))  # every other sample, and the last
    sampled, coarse = np.zeros(2), np.zeros(2)
    for mech in box_points(request):
        tau = drive + actuator_torque(
            s.phi, s.phi_dot, s.phi_ddot, request.model, mech, request.mode, request.gravity
        )
        held = actuator_torque(
            s.phi[-1:], zero, zero, request.model, mech, request.mode, request.gravity
        )[0]
        for keep, best in ((every, sampled), (other, coarse)):
            t, squares = s.time[keep], tau[keep] ** 2
            integral = np.sum(0.5 * np.diff(t)[:, None] * (squares[:-1] + squares[1:]), axis=0)
            np.maximum(best, np.sqrt((integral + held**2 * dwell) / (t[-1] + dwell)), out=best)
    problems = []
    allowed = RMS_AUDIT_TOL + np.abs(sampled - coarse) / rms
    resolved = len(s.time) > 20 and request.sample_period <= RMS_AUDIT_PERIOD * (1 + 1e-9)
    if resolved and np.any(np.abs(sampled / rms - 1.0) > allowed):
        problems.append(f"stats.rms_torque {rms.tolist()} against the samples' {sampled.tolist()}")
    bound = request.limits.rms_torque
    if bound is not None:
        ratio = float((rms / np.asarray(bound)).max())
        worst["rms_torque"] = ratio
        if ratio > ratio_tol:
            problems.append(f"the RMS torque reaches {ratio:.9g} x its limit")
    return problems
