"""The figures of one method's run (a ``LoopRecord``), as plain data: latency, continuity at the
splices, limits of the plans and of the executed motion, missed updates, tracking error.

- ``latency_p50``, ``latency_p99`` [s]: from sending a frame to receiving its answer, over the
  answers that are plans (status 200); ``_ratio``: over ``core`` [s], toppra's bare core.
- ``discontinuities``: plans whose first sample is farther than POSITION_GAP [rad] or
  VELOCITY_GAP [rad/s] from the measured state sent.
- ``limit_violations``: the plans' samples beyond a torque or velocity limit (relative
  SAMPLE_TOLERANCE), and plans whose own verification is not ok; ``_over_limit_starts``: those
  of plans asked from a measured state that could not keep the velocity limit (beyond it, or
  under the jerk limit accelerating into it too fast to stop in time) or whose acceleration
  needs more torque than the limit (a torque window in the plan's braking stats: ``Update``),
  which a plan can only brake from; ``starts_over_limit`` counts such plans;
  ``limit_violations_held_starts``: the rest, of plans from starts the limits can hold (the
  target: a plan from a start already over a limit is over it at its first sample).
- ``executed_*``: the simulator's applied torques and measured rates against the limits, per
  servo step: the largest ratio and the steps beyond the limit; ``feedforward_torque_ratio_max``
  the same for the feedforward part alone (the plans' torques as executed).
- ``missed_updates``: ticks whose answer came after the next tick's request was sent (the last
  tick: TICK after its own), was superseded, or never came.
- ``tracking_error_rms``, ``tracking_error_max`` [rad]: |theta - theta_ref| (both actuators,
  Euclidean) over every servo step.
- ``stale``: plans not spliced for arriving more than MAX_PLAN_AGE after their measurement;
  ``diverged_at`` [s]: where MuJoCo found the simulation unstable (None: it never did);
  ``lost_at`` [s], ``lost_because``: where the robot left its working mode; either ends the run.
- ``pose_max`` [rad]: the largest |phi_y| or |phi_x| the robot was measured at (a tick's
  state); ``last_pose``: the last one (where a run that ended early ended).
- ``refusal_examples``: the first refusal of each problem type (time, field, detail);
  ``refused_requests``: every refusal but the declines, at most MAX_REFUSED_REQUESTS, each with
  its type, field and the request body it answered (``POST /v1/plan`` replays it).
- ``declined``: 422s naming start.velocity; ``refused``: the other problems, by type;
  ``fallbacks``: plans that were a fallback.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from benchmarks.replan.loop import LoopRecord, Update
from benchmarks.replan.reference import POSITION_GAP, VELOCITY_GAP
from benchmarks.replan.task import TICK, method_limits

__all__ = ["LATENCY_QUANTILES", "add_ratios", "summarize"]

LATENCY_QUANTILES = {"latency_p50": 50.0, "latency_p99": 99.0}  # key: percentile


def _missed(updates: list[Update]) -> int:
    """Ticks not answered before the next tick's request (module docstring)."""
    missed = 0
    for k, u in enumerate(updates):
        due = updates[k + 1].sent if k + 1 < len(updates) else u.sent + TICK
        if u.answered is None or u.status == "superseded" or u.answered > due:
            missed += 1
    return missed


MAX_REFUSED_REQUESTS = 100  # refused requests kept for replay, the first ones


def _refused_requests(updates: list[Update]) -> list[dict[str, Any]]:
    """Every refused update but the declines (the first MAX_REFUSED_REQUESTS): its time [s],
    problem type and field, and the request it sent."""
    refused = [u for u in updates if u.problem_type is not None and not u.declined]
    return [
        {"t": u.t, "type": u.problem_type, "field": u.problem_field, "request": u.request}
        for u in refused[:MAX_REFUSED_REQUESTS]
    ]


def _examples(updates: list[Update]) -> dict[str, dict[str, Any]]:
    """The first refusal of each problem type: when [s] (the measured state's time), its field
    and detail."""
    out: dict[str, dict[str, Any]] = {}
    for u in updates:
        if u.problem_type is not None and u.problem_type not in out:
            out[u.problem_type] = {"t": u.t, "field": u.problem_field, "detail": u.problem_detail}
    return out


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def _largest(values: list[float]) -> float | None:
    return max(values) if values else None


def _executed(record: LoopRecord) -> dict[str, Any]:
    limits = method_limits(record.method)
    torque = np.abs(record.torque) / np.asarray(limits["torque"])
    velocity = np.abs(record.theta_dot) / np.asarray(limits["velocity"])
    feedforward = np.abs(record.feedforward) / np.asarray(limits["torque"])
    return {
        "feedforward_torque_ratio_max": float(feedforward.max()) if feedforward.size else 0.0,
        "executed_torque_ratio_max": float(torque.max()) if torque.size else 0.0,
        "executed_velocity_ratio_max": float(velocity.max()) if velocity.size else 0.0,
        "executed_torque_violations": int((torque > 1.0).any(axis=1).sum()),
        "executed_velocity_violations": int((velocity > 1.0).any(axis=1).sum()),
    }


def add_ratios(figures: dict[str, Any], core: float) -> None:
    """The latency quantiles of ``figures`` over ``core`` [s], as their ``_ratio`` keys."""
    for key in LATENCY_QUANTILES:
        value = figures[key]
        figures[f"{key}_ratio"] = None if value is None else value / core


def summarize(record: LoopRecord) -> dict[str, Any]:
    """The figures of the module docstring (the ratios left to ``add_ratios``)."""
    updates = record.updates
    plans = [u for u in updates if u.status == 200]
    latencies = np.array([u.answered - u.sent for u in plans if u.answered is not None])
    out: dict[str, Any] = {}
    for key, q in LATENCY_QUANTILES.items():
        value = float(np.percentile(latencies, q)) if latencies.size else None
        out[key], out[f"{key}_ratio"] = value, None
    gaps = [(u.position_gap or 0.0, u.velocity_gap or 0.0) for u in plans]
    error = np.linalg.norm(record.theta - record.theta_ref, axis=1)
    refused = Counter(
        str(u.problem_type)
        for u in updates
        if isinstance(u.status, int) and u.status != 200 and not u.declined
    )
    jumps = [u.jump for u in plans if u.jump is not None]
    out |= {
        "discontinuities": sum(p > POSITION_GAP or v > VELOCITY_GAP for p, v in gaps),
        "position_gap_max": _largest([p for p, _ in gaps]),
        "velocity_gap_max": _largest([v for _, v in gaps]),
        "limit_violations": sum(u.violations for u in plans),
        "limit_violations_over_limit_starts": sum(
            u.violations for u in plans if u.start_over_limit
        ),
        "limit_violations_held_starts": sum(u.violations for u in plans if not u.start_over_limit),
        "starts_over_limit": sum(u.start_over_limit for u in plans),
        **_executed(record),
        "missed_updates": _missed(updates),
        "updates": len(updates),
        "plans": len(plans),
        "spliced": sum(u.switched is not None for u in plans),
        "stale": sum(u.stale for u in plans),
        "superseded": sum(u.status == "superseded" for u in updates),
        "unanswered": sum(u.status is None for u in updates),
        "declined": sum(u.declined for u in updates),
        "refused": dict(refused),
        "fallbacks": sum(u.fallback for u in plans),
        "tracking_error_rms": float(np.sqrt(np.mean(error**2))) if error.size else 0.0,
        "tracking_error_max": float(error.max()) if error.size else 0.0,
        "splice_jump_position_max": _largest([j[0] for j in jumps]),
        "splice_jump_velocity_max": _largest([j[1] for j in jumps]),
        "latency_mean": float(latencies.mean()) if latencies.size else None,
        "solve_time_p50": _median([u.solve_time for u in plans if u.solve_time is not None]),
        "latency_max": float(latencies.max()) if latencies.size else None,
        "simulated_seconds": float(len(record.time) * record.dt),
        "wall_seconds": record.wall_seconds,
        "lag_max": record.lag_max,
        "pose_max": max((float(np.abs(u.pose).max()) for u in updates), default=None),
        "last_pose": updates[-1].pose.tolist() if updates else None,
        "diverged_at": record.diverged_at,
        "lost_at": None if record.lost is None else record.lost[0],
        "lost_because": None if record.lost is None else record.lost[1],
        "refusal_examples": _examples(updates),
        "refused_requests": _refused_requests(updates),
    }
    return out
