"""One run of benchmarks.planners: plain data in (a spec), plan, verify, measure, plain data out.

``run_task`` is a top-level function of plain data, so that any ``concurrent.futures.Executor``
(a process pool, a Dask cluster) can run it (benchmarks.planners.execute).
"""

from __future__ import annotations

import os
import socket
import time
from dataclasses import replace
from typing import Any

from benchmarks.planners.setup import JERK_LIMITED_METHODS
from planner.errors import PlannerError
from planner.path_timing import PathTiming
from planner.plain import plain
from planner.planning import METHODS, plan
from planner.problem import PlanInput
from planner.trajectory import Limits, Motion, MotionSequence, Trajectory

__all__ = ["RESULT_KEYS", "given_limits", "limits_dict", "method_unavailable", "run_task"]


def limits_dict(limits: Limits) -> dict[str, list[float] | None]:
    return {
        name: None if getattr(limits, name) is None else list(getattr(limits, name))
        for name in ("torque", "velocity", "acceleration", "jerk")
    }


def _limits_from(data: dict[str, Any]) -> Limits:
    def pair(name: str) -> tuple[float, float] | None:
        value = data.get(name)
        return None if value is None else (float(value[0]), float(value[1]))

    torque, velocity = pair("torque"), pair("velocity")
    assert torque is not None and velocity is not None
    return Limits(torque, velocity, pair("acceleration"), pair("jerk"))


def given_limits(method: str, limits: Limits) -> Limits:
    """The limits ``method`` is given: the jerk limit only for JERK_LIMITED_METHODS."""
    return limits if method in JERK_LIMITED_METHODS else replace(limits, jerk=None)


def _plan(spec: dict[str, Any], limits: Limits) -> Trajectory:
    return plan(
        PlanInput(
            spec["waypoints"],
            limits,
            method=spec["method"],
            objective=spec["objective"],
            duration=spec.get("duration"),
            effort_weight=spec.get("effort_weight", 0.0),
            time_limit=spec["time_limit"],
        )
    )


def _slowed(motion: Motion, factor: float) -> Motion:
    """``motion`` played 1 / factor times slower (factor <= 1): x scaled by factor^2."""
    if isinstance(motion, PathTiming):
        return PathTiming(motion.piece, motion.grid, motion.x * factor**2)
    if isinstance(motion, MotionSequence):
        return MotionSequence(tuple(_slowed(m, factor) for m in motion.parts))
    raise TypeError(f"cannot slow a {type(motion).__name__} uniformly")


def _measure(trajectory: Trajectory, limits: Limits) -> dict[str, Any]:
    check = trajectory.verify(limits)

    def peak(ratio: tuple[float, float] | None) -> float | None:
        return None if ratio is None else max(ratio)

    return {
        "duration": trajectory.duration,
        "effort": trajectory.effort(),
        "verify_ok": check.ok,
        "peak_torque_ratio": peak(check.max_torque_ratio),
        "peak_velocity_ratio": peak(check.max_velocity_ratio),
        "peak_acceleration_ratio": peak(check.max_acceleration_ratio),
        "peak_jerk_ratio": peak(check.max_jerk_ratio),
    }


# what a result repeats of its spec
RESULT_KEYS = ("problem", "limit_set", "method", "objective", "run", "duration_target")


def method_unavailable(method: str) -> str | None:
    """Why ``method`` cannot run here (not registered in planner.planning), or None when it can."""
    if method in METHODS:
        return None
    return f"method {method!r} is not in planner.planning.METHODS"


def run_task(spec: dict[str, Any]) -> dict[str, Any]:
    """Plan one run of ``spec`` (plain data, see ``_specs``) and measure it; plain data out.

    A planner error is a result (``status`` "failed" with its type and message), not raised.
    """
    started = time.perf_counter()
    limits = given_limits(spec["method"], _limits_from(spec["limits"]))
    result: dict[str, Any] = {key: spec[key] for key in RESULT_KEYS}
    result.update(
        waypoints=len(spec["waypoints"]),
        given_limits=[k for k, v in limits_dict(limits).items() if v is not None],
        worker=f"{socket.gethostname()}:{os.getpid()}",
    )
    try:
        trajectory = _plan(spec, limits)
    except PlannerError as error:
        result.update(
            status="failed",
            wall_time=time.perf_counter() - started,
            error={
                "type": type(error).__name__,
                "message": error.message,
                "field": error.field,
                "index": error.index,
            },
        )
        return plain(result)
    stats = trajectory.stats
    result.update(_measure(trajectory, limits))
    result.update(
        status="ok" if result["verify_ok"] else "failed",
        solve_time=stats.get("solve_time"),
        gridpoints=stats.get("gridpoints"),
        iterations=stats.get("iterations"),
        solver_status=stats.get("solver_status"),
        certificate=stats.get("certificate"),
        toppra_duration=stats.get("toppra_duration"),
        fallback=stats.get("fallback"),
        chaining=stats.get("chaining"),
    )
    if not result["verify_ok"]:
        result["error"] = {"type": "VerificationFailed", "message": "a limit is exceeded"}
    if spec.get("slow_factor"):
        target = trajectory.duration * float(spec["slow_factor"])
        slow = replace(
            trajectory,
            motion=_slowed(trajectory.motion, trajectory.duration / target),
            waypoint_times=trajectory.waypoint_times * (target / trajectory.duration),
        )
        result["slowed"] = _measure(slow, limits)
    result["wall_time"] = time.perf_counter() - started
    return plain(result)
