"""The paper replayed: ``python -m benchmarks.paper --out DIR [--quick]``.

Replays the paper's two motions (Section 5: eq. 29 and eq. 30, 0 <= t <= 2 s) exactly: the
analytic phi(t) and its derivatives go through the closed-form inverse kinematics, the exact
second-order actuator rates and both dynamics models, with and without gravity, on a uniform
grid that includes t = 0 and t = 2 s. No finite differences, except where the paper's own way is
replayed on purpose (actuator 2's angle from an unsigned arccos, differentiated numerically) to
show where its 248 deg/s^2 and its "sharp variation" come from.

Writes into DIR:
- ``fig04_*.png`` ... ``fig18_*.png``: the paper's Figs. 4-18 (``FIGURES`` in
  ``benchmarks.paper_figures`` says which file is which), and pictures of the optimal plans;
- ``paper.json``: every number, SI units (``peak_abs_*`` as ``[actuator1, actuator2]``);
- ``paper.md``: each statement of Section 5 beside what we compute, and why they differ.

Then the same two paths are planned: time-optimal under the torque and velocity the paper's own
motion needed (``toppra``, with ``socp`` as certificate), and minimum-effort in the paper's 2 s,
rest to rest (``collocation``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from benchmarks.paper_report import render_markdown
from planner.dynamics import MODEL_NAMES, actuator_torque
from planner.errors import PlannerError
from planner.kinematics import (
    KinematicState,
    actuator_rates,
    condition_number,
    differential_kinematics,
    forward_kinematics,
    inverse_jacobian,
    reachable,
)
from planner.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS, PAPER_DURATION, eq29, eq30
from planner.plan import METHODS, plan
from planner.trajectory import Limits, Trajectory

__all__ = [
    "MOTIONS",
    "Replay",
    "main",
    "printed_eq28_torque",
    "replay",
    "run",
    "time_grid",
    "unsigned_theta2",
]

FloatArray = NDArray[np.float64]
Motion = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]

MOTIONS: dict[str, tuple[Motion, FloatArray]] = {
    "eq29": (eq29, EQ29_WAYPOINTS),
    "eq30": (eq30, EQ30_WAYPOINTS),
}

GRID_PERIOD = 1e-3  # [s] replay grid of the full run (t = 0 and t = 2 s included)
QUICK_GRID_PERIOD = 1e-2  # [s] replay grid of --quick
WORKSPACE_HALF_WIDTH = math.radians(20.0)  # [rad] Fig. 18 covers |phi_y|, |phi_x| <= this
WORKSPACE_STEP = math.radians(0.25)  # [rad] Fig. 18 grid step of the full run
QUICK_WORKSPACE_STEP = math.radians(2.0)  # [rad] Fig. 18 grid step of --quick
INNER_HALF_WIDTH = math.radians(15.0)  # [rad] a smaller square, away from the singular corner
FD_STEPS = (1e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1)  # [s] steps of the paper-way finite differences
QUICK_FD_STEPS = (1e-2, 1e-1)  # [s] the same, --quick
ZERO_TOL = 1e-12  # |P2_x| below this counts as P2 in the O-YZ plane (theta22 = 0)

PAPER_PEAK_ACCELERATION = math.radians(248.0)  # [rad/s^2] Section 5: actuator 2, eq. 30
PAPER_TORQUE_BOUND = 2.5  # [N m] Section 5: "the maximum torque of both actuators is less"
BOUNDARY_SPEED_FRACTION = 0.99  # of the paper's end speeds: exactly 1 sits on its own limits
PLAN_TIME_LIMIT = 120.0  # [s] budget of each plan
PLAN_MODEL = "rigid_body"  # the model the optimal plans and their limits use
DEG = 180.0 / math.pi  # [deg/rad]


def time_grid(period: float, duration: float = PAPER_DURATION) -> FloatArray:
    """Uniform times from 0 to ``duration`` [s] inclusive, ``period`` [s] apart, shape (N,)."""
    return np.linspace(0.0, duration, round(duration / period) + 1)


@dataclass(frozen=True)
class Replay:
    """One paper motion replayed on ``time`` (N,) [s]; every other array (N, 2).

    ``torque[(model, gravity)]`` [N m] for each model of MODEL_NAMES; ``printed_torque[gravity]``
    [N m] from eq. 28 with eqs. 24, 25, 27 and the sign of g as printed.
    """

    name: str
    time: FloatArray
    phi: FloatArray  # [rad]
    phi_dot: FloatArray  # [rad/s]
    phi_ddot: FloatArray  # [rad/s^2]
    theta: FloatArray  # [rad]
    theta_dot: FloatArray  # [rad/s]
    theta_ddot: FloatArray  # [rad/s^2]
    jacobian: FloatArray  # (N, 2, 2) d theta / d phi
    torque: dict[tuple[str, bool], FloatArray]
    printed_torque: dict[bool, FloatArray]


def replay(
    name: str,
    t: FloatArray,
    mech: Mechanism = TABLE1,
    mode: WorkingMode = DEFAULT_WORKING_MODE,
) -> Replay:
    """Replay motion ``name`` ("eq29" or "eq30") exactly at times ``t`` (N,) [s]."""
    phi, phi_dot, phi_ddot = MOTIONS[name][0](t)
    state = differential_kinematics(phi, mech, mode)
    theta_dot, theta_ddot = actuator_rates(state, phi_dot, phi_ddot)
    torque = {
        (model, gravity): actuator_torque(phi, phi_dot, phi_ddot, model, mech, mode, gravity)
        for model in MODEL_NAMES
        for gravity in (True, False)
    }
    printed = {
        gravity: printed_eq28_torque(phi, phi_dot, phi_ddot, state, mech, gravity)
        for gravity in (True, False)
    }
    return Replay(
        name, t, phi, phi_dot, phi_ddot, state.theta, theta_dot, theta_ddot,
        state.jacobian, torque, printed,
    )  # fmt: skip


def printed_eq28_torque(
    phi: FloatArray,
    phi_dot: FloatArray,
    phi_ddot: FloatArray,
    state: KinematicState,
    mech: Mechanism = TABLE1,
    gravity: bool = True,
) -> FloatArray:
    """Torques (N, 2) [N m] of eq. 28 exactly as printed (ERRATA.md 2-4 left in).

    ``tau = G^T Ic phi_ddot + m G^T Gv^T (a + g)``, ``g = (0, 0, -g0)``, with Gv of eq. 25 and
    ``a = dGv/dt phi_dot + Gv phi_ddot`` of eq. 27 as printed. G = J^-1 (eq. 19, correct).
    """
    h, m, r = mech.cog_height, mech.mass, mech.radius
    cy, sy = np.cos(phi[:, 0]), np.sin(phi[:, 0])
    cx, sx = np.cos(phi[:, 1]), np.sin(phi[:, 1])
    zero = np.zeros_like(cy)

    def matrix(rows: Sequence[Sequence[FloatArray]]) -> FloatArray:
        return np.stack([np.stack(list(row), axis=-1) for row in rows], axis=1)  # (N, 3, 2)

    gv = h * matrix([[cy * cx, sy * sx], [-cy, zero], [-sy * cx, cy * sx]])  # eq. 25
    vy, vx = phi_dot[:, 0], phi_dot[:, 1]
    gv_dot = h * matrix(  # eq. 27: each entry is phi_dot^T (column of partials)
        [
            [-cx * sy * vy - sx * cy * vx, sx * cy * vy + cx * sy * vx],
            [sy * vy, zero],
            [-cx * cy * vy + sx * sy * vx, -sx * sy * vy + cx * cy * vx],
        ]
    )
    a = np.einsum("naj,nj->na", gv_dot, phi_dot) + np.einsum("naj,nj->na", gv, phi_ddot)
    g = np.array([0.0, 0.0, -mech.gravity if gravity else 0.0])
    q = m * r**2 / 4 * phi_ddot + m * np.einsum("naj,na->nj", gv, a + g)
    return np.einsum("nji,nj->ni", inverse_jacobian(state.jacobian), q)


def _platform_p2(phi: FloatArray) -> FloatArray:
    """P2 / R of eq. 5, shape (N, 3)."""
    cy, sy = np.cos(phi[:, 0]), np.sin(phi[:, 0])
    cx, sx = np.cos(phi[:, 1]), np.sin(phi[:, 1])
    return np.stack([sy * sx, cx, cy * sx], axis=1)


def unsigned_theta2(
    phi: FloatArray, mech: Mechanism = TABLE1
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Actuator 2's angle the paper's way: ``theta2 = theta21 + theta22`` [rad], each (N,).

    theta21 from eqs. 12-13; theta22 as eq. 14 defines it, the angle between the planes
    O-B2-P2 and O-YZ, ``arccos((B2 x P2) . (B2 x j) / (|B2 x P2| |B2 x j|))``, normalised but
    unsigned (ERRATA.md 1). Returns (theta2, theta21, theta22).
    """
    a1, a2, beta = mech.alpha1, mech.alpha2, mech.beta
    p2 = _platform_p2(phi)
    b2 = np.array([0.0, math.cos(beta), -math.sin(beta)])  # eq. 9
    cos_a32 = p2 @ b2  # eq. 12
    sin_a32 = np.sqrt(1.0 - cos_a32**2)
    theta21 = np.arccos(
        np.clip((math.cos(a2) - math.cos(a1) * cos_a32) / (math.sin(a1) * sin_a32), -1, 1)
    )
    n_p = np.cross(b2, p2)
    n_j = np.cross(b2, np.array([0.0, 1.0, 0.0]))
    cos22 = (n_p @ n_j) / (np.linalg.norm(n_p, axis=1) * np.linalg.norm(n_j))
    theta22 = np.arccos(np.clip(cos22, -1.0, 1.0))
    return theta21 + theta22, theta21, theta22


def printed_eq14_theta22(phi: FloatArray, mech: Mechanism = TABLE1) -> FloatArray:
    """theta22 [rad] (N,) of eq. 14's right-hand side as printed (ERRATA.md 1)."""
    b = mech.beta
    cy, cx, sx = np.cos(phi[:, 0]), np.cos(phi[:, 1]), np.sin(phi[:, 1])
    value = -math.sin(b) * (math.cos(b) * cy * sx - math.sin(b) * cx)
    return np.arccos(np.clip(value, -1.0, 1.0))


def _second_difference(values: FloatArray, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """First and second derivative by central differences (second order at the ends too)."""
    first = np.gradient(values, t, edge_order=2)
    return first, np.gradient(first, t, edge_order=2)


# ---------------------------------------------------------------------------------------------
# Numbers


def _pair(values: FloatArray) -> list[float]:
    return [float(v) for v in values]


def _peaks(values: FloatArray) -> list[float]:
    return _pair(np.max(np.abs(values), axis=0))


def _integral(values: FloatArray, t: FloatArray) -> FloatArray:
    """Trapezoidal integral over t of values (N, ...) along axis 0."""
    dt = np.diff(t).reshape((-1,) + (1,) * (values.ndim - 1))
    return np.sum(dt * (values[1:] + values[:-1]) / 2, axis=0)


def replay_numbers(rp: Replay, mech: Mechanism = TABLE1) -> dict[str, Any]:
    """Peaks, gravity share, effort and boundary states of one replay (SI units)."""
    t = rp.time
    out: dict[str, Any] = {}
    kinematic = {
        "peak_abs_theta": _peaks(rp.theta),
        "peak_abs_theta_dot": _peaks(rp.theta_dot),
        "peak_abs_theta_ddot": _peaks(rp.theta_ddot),
    }
    for model in MODEL_NAMES:
        with_g, without = rp.torque[(model, True)], rp.torque[(model, False)]
        gravity_part = with_g - without  # = G^T dV/dphi, the same in both models
        grav_int = _integral(np.abs(gravity_part), t)
        dyn_int = _integral(np.abs(without), t)
        out[model] = {
            **kinematic,
            "peak_abs_torque": _peaks(with_g),
            "peak_abs_torque_no_gravity": _peaks(without),
            "torque_no_gravity_range": [_pair(without.min(axis=0)), _pair(without.max(axis=0))],
            "gravity_share": _pair(grav_int / (grav_int + dyn_int)),
            "peak_no_gravity_over_peak": _pair(
                np.max(np.abs(without), axis=0) / np.max(np.abs(with_g), axis=0)
            ),
            "effort": float(_integral(np.sum(with_g**2, axis=1), t)),
            "effort_no_gravity": float(_integral(np.sum(without**2, axis=1), t)),
            "peak_time_torque": _pair(t[np.argmax(np.abs(with_g), axis=0)]),
        }
    out["printed_eq28"] = {
        "peak_abs_torque": _peaks(rp.printed_torque[True]),
        "peak_abs_torque_no_gravity": _peaks(rp.printed_torque[False]),
        "static_torque_at_start": _pair(rp.printed_torque[True][0] - rp.printed_torque[False][0]),
    }
    out["static_torque_at_start"] = _pair(
        rp.torque[("paper", True)][0] - rp.torque[("paper", False)][0]
    )
    difference = np.abs(rp.torque[("paper", True)] - rp.torque[("rigid_body", True)])
    out["model_difference"] = {
        "max_abs_torque_difference": _peaks(difference),
        "max_abs_phi_x": float(np.max(np.abs(rp.phi[:, 1]))),
    }
    out["peak_abs_phi_dot"] = _peaks(rp.phi_dot)
    out["peak_abs_phi_ddot"] = _peaks(rp.phi_ddot)
    out["peak_time_theta_ddot"] = _pair(t[np.argmax(np.abs(rp.theta_ddot), axis=0)])
    out["peak_time_theta_dot"] = _pair(t[np.argmax(np.abs(rp.theta_dot), axis=0)])
    out["start"] = {
        "phi_dot": _pair(rp.phi_dot[0]),
        "path_speed": float(np.linalg.norm(rp.phi_dot[0])),
        "theta_dot": _pair(rp.theta_dot[0]),
        "theta_ddot": _pair(rp.theta_ddot[0]),
    }
    out["end"] = {
        "phi_dot": _pair(rp.phi_dot[-1]),
        "path_speed": float(np.linalg.norm(rp.phi_dot[-1])),
        "theta_dot": _pair(rp.theta_dot[-1]),
    }
    fk = forward_kinematics(rp.theta, mech)
    out["forward_kinematics_max_error"] = float(np.max(np.abs(fk - rp.phi)))
    out["max_condition_number"] = float(np.max(condition_number(rp.jacobian)))
    return out


def paper_way_numbers(rp: Replay, steps: Sequence[float], mech: Mechanism) -> dict[str, Any]:
    """theta2 from the unsigned arccos of eq. 14 and finite differences, beside the exact one."""
    naive, theta21, theta22 = unsigned_theta2(rp.phi, mech)
    p2x = _platform_p2(rp.phi)[:, 0]
    signed = theta21 - np.sign(p2x) * theta22  # theta22 < 0 where P2_x > 0
    zero = np.abs(p2x) < ZERO_TOL
    side = np.where(zero, 0.0, np.sign(p2x))
    crossing = np.flatnonzero(side[1:] * side[:-1] < 0)  # a sign change between gridpoints
    kinks = np.unique(
        np.concatenate([rp.time[zero], (rp.time[crossing] + rp.time[crossing + 1]) / 2])
    )
    rows = []
    for step in steps:
        t = time_grid(step)
        phi = MOTIONS[rp.name][0](t)[0]
        naive_v, naive_a = _second_difference(unsigned_theta2(phi, mech)[0], t)
        exact_theta = differential_kinematics(phi, mech).theta[:, 1]
        _, exact_a = _second_difference(exact_theta, t)
        k = int(np.argmax(np.abs(naive_a)))
        rows.append(
            {
                "step": step,
                "peak_abs_theta2_ddot": float(np.abs(naive_a[k])),
                "peak_time": float(t[k]),
                "theta2_dot_at_start": float(naive_v[0]),
                "peak_abs_theta2_ddot_of_exact_theta2": float(np.max(np.abs(exact_a))),
            }
        )
    return {
        "max_abs_theta2_error": float(np.max(np.abs(naive - rp.theta[:, 1]))),
        "signed_theta22_max_error": float(np.max(np.abs(signed - rp.theta[:, 1]))),
        "theta22_zero_times": [float(v) for v in kinks],
        "finite_differences": rows,
        "printed_eq14_theta22_at_home": float(printed_eq14_theta22(np.zeros((1, 2)), mech)[0]),
    }


@dataclass(frozen=True)
class WorkspaceMap:
    """Fig. 18 data on a square grid: axes (M,) [rad], values (M, M) indexed [phi_x, phi_y]."""

    phi_y: FloatArray
    phi_x: FloatArray
    condition: FloatArray  # NaN where unreachable
    closure1: NDArray[np.bool_]  # leg 1's closure has a real solution
    closure2: NDArray[np.bool_]
    reachable: NDArray[np.bool_]


def workspace_map(
    half_width: float,
    step: float,
    mech: Mechanism = TABLE1,
    mode: WorkingMode = DEFAULT_WORKING_MODE,
) -> WorkspaceMap:
    """Condition number of J over the square |phi_y|, |phi_x| <= half_width, unreachable masked.

    Closure i has a real solution iff the angle alpha3i between B_i and P_i (eqs. 10, 12) lies in
    ``[|alpha1 - alpha2|, alpha1 + alpha2]``; ``reachable`` also excludes the poses beyond the
    forward-kinematic singularity (ERRATA.md, last paragraph).
    """
    axis = np.linspace(-half_width, half_width, round(2 * half_width / step) + 1)
    phi_y, phi_x = np.meshgrid(axis, axis, indexing="xy")
    phi = np.column_stack([phi_y.ravel(), phi_x.ravel()])
    b = mech.beta
    cos_a31 = np.cos(phi[:, 0]) * math.cos(b) + np.sin(phi[:, 0]) * math.sin(b)  # eq. 10
    cos_a32 = np.cos(phi[:, 1]) * math.cos(b) - np.cos(phi[:, 0]) * np.sin(phi[:, 1]) * math.sin(
        b
    )  # eq. 12
    lo, hi = abs(mech.alpha1 - mech.alpha2), mech.alpha1 + mech.alpha2

    def solvable(cosine: FloatArray) -> NDArray[np.bool_]:
        angle = np.arccos(np.clip(cosine, -1.0, 1.0))
        return (angle >= lo) & (angle <= hi)

    inside = reachable(phi, mech, mode)
    cond = np.full(len(phi), np.nan)
    cond[inside] = condition_number(differential_kinematics(phi[inside], mech, mode).jacobian)
    shape = phi_y.shape
    return WorkspaceMap(
        axis, axis, cond.reshape(shape), solvable(cos_a31).reshape(shape),
        solvable(cos_a32).reshape(shape), inside.reshape(shape),
    )  # fmt: skip


def workspace_numbers(ws: WorkspaceMap, mech: Mechanism = TABLE1) -> dict[str, Any]:
    """Ranges of the condition number and the parts of the square that cannot be reached."""
    py, px = np.meshgrid(ws.phi_y, ws.phi_x, indexing="xy")
    inner = (np.abs(py) <= INNER_HALF_WIDTH + 1e-12) & (np.abs(px) <= INNER_HALF_WIDTH + 1e-12)
    cond = ws.condition
    k = np.unravel_index(np.nanargmax(cond), cond.shape)
    beyond = ws.closure1 & ws.closure2 & ~ws.reachable
    out: dict[str, Any] = {
        "half_width": float(ws.phi_y[-1]),
        "step": float(ws.phi_y[1] - ws.phi_y[0]),
        "poses": int(cond.size),
        "reachable_fraction": float(np.mean(ws.reachable)),
        "closure1_unsolvable": int(np.sum(~ws.closure1)),
        "closure2_unsolvable": int(np.sum(~ws.closure2)),
        "beyond_singularity": int(np.sum(beyond)),
        "condition_min": float(np.nanmin(cond)),
        "condition_max": float(np.nanmax(cond)),
        "condition_max_pose": [float(py[k]), float(px[k])],
        "inner_half_width": INNER_HALF_WIDTH,
        "inner_reachable_fraction": float(np.mean(ws.reachable[inner])),
        "inner_condition_min": float(np.nanmin(cond[inner])),
        "inner_condition_max": float(np.nanmax(cond[inner])),
        "leg1_min_phi_y": mech.beta - (mech.alpha1 + mech.alpha2),  # at any phi_x, from eq. 10
        "leg2_max_phi_x_at_phi_y_0": mech.alpha1 + mech.alpha2 - mech.beta,  # from eq. 12
    }
    if beyond.any():
        out["beyond_singularity_box"] = {
            "phi_y": [float(py[beyond].min()), float(py[beyond].max())],
            "phi_x": [float(px[beyond].min()), float(px[beyond].max())],
        }
    return out


# ---------------------------------------------------------------------------------------------
# Optimal plans


def _attempt(run: Callable[[], Trajectory]) -> tuple[Trajectory | None, dict[str, Any]]:
    started = time.perf_counter()
    try:
        trajectory = run()
    except PlannerError as error:
        return None, {
            "error": f"{type(error).__name__}: {error}",
            "wall_time": time.perf_counter() - started,
        }
    return trajectory, {"duration": trajectory.duration, "wall_time": time.perf_counter() - started}


def _min_effort(waypoints: FloatArray, limits: Limits, mech: Mechanism) -> Trajectory:
    if "collocation" in METHODS:
        return plan(
            waypoints, limits, method="collocation", objective="effort", model=PLAN_MODEL,
            mech=mech, duration=PAPER_DURATION, time_limit=PLAN_TIME_LIMIT,
        )  # fmt: skip
    from planner.path import make_path
    from planner.planners.collocation import plan_collocation
    from planner.problem import PlanProblem

    problem = PlanProblem(
        make_path(waypoints, mech=mech), limits, model=PLAN_MODEL, mech=mech, objective="effort",
        duration=PAPER_DURATION, time_limit=PLAN_TIME_LIMIT,
    )  # fmt: skip
    return plan_collocation(problem)


def optimal_numbers(
    name: str, numbers: dict[str, Any], certificate: bool, mech: Mechanism = TABLE1
) -> tuple[dict[str, Any], dict[str, Trajectory], dict[str, Limits]]:
    """Time-optimal and minimum-effort plans along motion ``name``'s path.

    (a) ``toppra`` (and ``socp`` when ``certificate``) under the peak |tau_i| the paper's motion
    needs (PLAN_MODEL, with gravity) and its peak |theta_dot_i|, rest to rest and with the paper's
    end speeds (times BOUNDARY_SPEED_FRACTION); (b) ``collocation``, minimum effort in the
    paper's 2 s, rest to rest, under PAPER_TORQUE_BOUND and the same velocity limit.
    """
    waypoints = MOTIONS[name][1]
    own = numbers[PLAN_MODEL]
    time_limits = Limits(
        torque=(own["peak_abs_torque"][0], own["peak_abs_torque"][1]),
        velocity=(own["peak_abs_theta_dot"][0], own["peak_abs_theta_dot"][1]),
    )
    effort_limits = replace(time_limits, torque=(PAPER_TORQUE_BOUND, PAPER_TORQUE_BOUND))
    ends = {
        "rest_to_rest": (0.0, 0.0),
        "paper_end_speeds": (
            BOUNDARY_SPEED_FRACTION * numbers["start"]["path_speed"],
            BOUNDARY_SPEED_FRACTION * numbers["end"]["path_speed"],
        ),
    }
    trajectories: dict[str, Trajectory] = {}
    time_optimal: dict[str, Any] = {}
    for label, (start, end) in ends.items():
        entry: dict[str, Any] = {"start_speed": start, "end_speed": end}
        for method in ("toppra", "socp") if certificate else ("toppra",):

            def run(method: str = method, start: float = start, end: float = end) -> Trajectory:
                return plan(
                    waypoints, time_limits, method=method, model=PLAN_MODEL, mech=mech,
                    start_speed=float(start), end_speed=float(end), time_limit=PLAN_TIME_LIMIT,
                )  # fmt: skip

            trajectory, info = _attempt(run)
            if trajectory is not None:
                info["speedup"] = PAPER_DURATION / trajectory.duration
                info["time_saved_fraction"] = 1.0 - trajectory.duration / PAPER_DURATION
                info["effort"] = trajectory.effort()
                gap = trajectory.stats.get("certificate", {}).get("relative_gap")
                if gap is not None:
                    info["certificate_relative_gap"] = float(gap)
                trajectories[f"time_{label}_{method}"] = trajectory
            entry[method] = info
        time_optimal[label] = entry

    trajectory, effort = _attempt(lambda: _min_effort(waypoints, effort_limits, mech))
    paper_effort = own["effort"]
    effort["paper_effort"] = paper_effort
    if trajectory is not None:
        value = trajectory.effort()
        effort.update(
            effort=value,
            effort_ratio=value / paper_effort,
            effort_saved_fraction=1.0 - value / paper_effort,
            peak_abs_torque=_pair(  # dense, knots included: the largest ratio times the limit
                np.asarray(trajectory.verify(effort_limits).max_torque_ratio)
                * np.asarray(effort_limits.torque)
            ),
            solver_iterations=int(trajectory.stats.get("iterations", 0)),
        )
        trajectories["min_effort"] = trajectory
    result = {
        "limits_time": {"torque": list(time_limits.torque), "velocity": list(time_limits.velocity)},
        "limits_effort": {
            "torque": list(effort_limits.torque),
            "velocity": list(effort_limits.velocity),
        },
        "time_optimal": time_optimal,
        "min_effort": effort,
    }
    return result, trajectories, {"time": time_limits, "effort": effort_limits}


# ---------------------------------------------------------------------------------------------
# Report


def run(out: Path, quick: bool = False, mech: Mechanism = TABLE1) -> dict[str, Any]:
    """Compute everything, write the figures, ``paper.json`` and ``paper.md`` into ``out``."""
    from benchmarks import paper_figures  # here: paper_figures imports this module

    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    period = QUICK_GRID_PERIOD if quick else GRID_PERIOD
    t = time_grid(period)
    replays = {name: replay(name, t, mech) for name in MOTIONS}
    results: dict[str, Any] = {
        "settings": {
            "grid_period": period,
            "samples": len(t),
            "duration": PAPER_DURATION,
            "quick": quick,
            "mechanism": mech.as_dict(),
            "working_mode": [DEFAULT_WORKING_MODE.leg1, DEFAULT_WORKING_MODE.leg2],
            "plan_model": PLAN_MODEL,
            "boundary_speed_fraction": BOUNDARY_SPEED_FRACTION,
            "paper_torque_bound": PAPER_TORQUE_BOUND,
            "paper_peak_acceleration": PAPER_PEAK_ACCELERATION,
        }
    }
    for name, rp in replays.items():
        results[name] = replay_numbers(rp, mech)
    results["eq30"]["paper_way"] = paper_way_numbers(
        replays["eq30"], QUICK_FD_STEPS if quick else FD_STEPS, mech
    )
    ws = workspace_map(
        WORKSPACE_HALF_WIDTH, QUICK_WORKSPACE_STEP if quick else WORKSPACE_STEP, mech
    )
    results["workspace"] = workspace_numbers(ws, mech)
    results["optimal"] = {}
    plans: dict[str, tuple[dict[str, Trajectory], dict[str, Limits]]] = {}
    for name in MOTIONS:
        numbers, trajectories, limits = optimal_numbers(name, results[name], not quick, mech)
        results["optimal"][name] = numbers
        plans[name] = (trajectories, limits)
    results["figures"] = paper_figures.write_figures(out, replays, ws, plans, quick, mech)
    results["runtime"] = time.perf_counter() - started
    (out / "paper.json").write_text(json.dumps(_finite(results), indent=2) + "\n")
    (out / "paper.md").write_text(render_markdown(results))
    return results


def _finite(value: Any) -> Any:
    """JSON-ready copy: numpy scalars as floats; a non-finite float would be invalid JSON."""
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"non-finite number {value!r} in the results")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.paper",
        description="Replay the paper's Section 5 and plan its two paths optimally.",
    )
    parser.add_argument("--out", type=Path, required=True, help="directory for figures, json, md")
    parser.add_argument(
        "--quick", action="store_true", help="coarse grids, fewer figures, no socp certificate"
    )
    args = parser.parse_args(argv)
    results = run(args.out, quick=args.quick)
    print(
        f"wrote {len(results['figures'])} figures, paper.json and paper.md to {args.out} "
        f"in {results['runtime']:.1f} s",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
