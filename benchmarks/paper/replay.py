"""The paper's two motions replayed exactly (Section 5: eq. 29 and eq. 30, 0 <= t <= 2 s).

The analytic phi(t) and its derivatives go through the closed-form inverse kinematics, the exact
second-order actuator rates and both dynamics models, with and without gravity, on a uniform
grid that includes t = 0 and t = 2 s (``replay``), and their numbers (``replay_numbers``). No
finite differences, except where the paper's own way is replayed on purpose (actuator 2's angle
from an unsigned arccos, differentiated numerically: ``paper_way_numbers``) to show where its
248 deg/s^2 and its "sharp variation" come from. Used by benchmarks.paper.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.model.dynamics import MODEL_NAMES, actuator_torque
from planner.model.kinematics import (
    KinematicState,
    actuator_rates,
    condition_number,
    differential_kinematics,
    forward_kinematics,
    inverse_jacobian,
)
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.paper_motions import EQ29_WAYPOINTS, EQ30_WAYPOINTS, PAPER_DURATION, eq29, eq30

__all__ = [
    "FD_STEPS",
    "GRID_PERIOD",
    "MOTIONS",
    "PAPER_PEAK_ACCELERATION",
    "QUICK_FD_STEPS",
    "QUICK_GRID_PERIOD",
    "Replay",
    "pair_list",
    "paper_way_numbers",
    "printed_eq14_theta22",
    "printed_eq28_torque",
    "replay",
    "replay_numbers",
    "time_grid",
    "unsigned_theta2",
]

FloatArray = NDArray[np.float64]
AnalyticMotion = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]  # t -> phi

MOTIONS: dict[str, tuple[AnalyticMotion, FloatArray]] = {
    "eq29": (eq29, EQ29_WAYPOINTS),
    "eq30": (eq30, EQ30_WAYPOINTS),
}

GRID_PERIOD = 1e-3  # [s] replay grid of the full run (t = 0 and t = 2 s included)
QUICK_GRID_PERIOD = 1e-2  # [s] replay grid of --quick
FD_STEPS = (1e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1)  # [s] steps of the paper-way finite differences
QUICK_FD_STEPS = (1e-2, 1e-1)  # [s] the same, --quick
ZERO_TOL = 1e-12  # |P2_x| below this counts as P2 in the O-YZ plane (theta22 = 0)
PAPER_PEAK_ACCELERATION = math.radians(248.0)  # [rad/s^2] Section 5: actuator 2, eq. 30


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
    """Torques (N, 2) [N m] of eq. 28 exactly as printed (errata 2-4 of docs/model.md left in).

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
    unsigned (docs/model.md, errata 1). Returns (theta2, theta21, theta22).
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
    """theta22 [rad] (N,) of eq. 14's right-hand side as printed (docs/model.md, errata 1)."""
    b = mech.beta
    cy, cx, sx = np.cos(phi[:, 0]), np.cos(phi[:, 1]), np.sin(phi[:, 1])
    value = -math.sin(b) * (math.cos(b) * cy * sx - math.sin(b) * cx)
    return np.arccos(np.clip(value, -1.0, 1.0))


def _second_difference(values: FloatArray, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """First and second derivative by central differences (second order at the ends too)."""
    first = np.gradient(values, t, edge_order=2)
    return first, np.gradient(first, t, edge_order=2)


def pair_list(values: FloatArray) -> list[float]:
    """A (2,) array as a JSON-ready list."""
    return [float(v) for v in values]


def _peaks(values: FloatArray) -> list[float]:
    return pair_list(np.max(np.abs(values), axis=0))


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
            "torque_no_gravity_range": [
                pair_list(without.min(axis=0)),
                pair_list(without.max(axis=0)),
            ],
            "gravity_share": pair_list(grav_int / (grav_int + dyn_int)),
            "peak_no_gravity_over_peak": pair_list(
                np.max(np.abs(without), axis=0) / np.max(np.abs(with_g), axis=0)
            ),
            "effort": float(_integral(np.sum(with_g**2, axis=1), t)),
            "effort_no_gravity": float(_integral(np.sum(without**2, axis=1), t)),
            "peak_time_torque": pair_list(t[np.argmax(np.abs(with_g), axis=0)]),
        }
    out["printed_eq28"] = {
        "peak_abs_torque": _peaks(rp.printed_torque[True]),
        "peak_abs_torque_no_gravity": _peaks(rp.printed_torque[False]),
        "static_torque_at_start": pair_list(
            rp.printed_torque[True][0] - rp.printed_torque[False][0]
        ),
    }
    out["static_torque_at_start"] = pair_list(
        rp.torque[("paper", True)][0] - rp.torque[("paper", False)][0]
    )
    difference = np.abs(rp.torque[("paper", True)] - rp.torque[("rigid_body", True)])
    out["model_difference"] = {
        "max_abs_torque_difference": _peaks(difference),
        "max_abs_phi_x": float(np.max(np.abs(rp.phi[:, 1]))),
    }
    out["peak_abs_phi_dot"] = _peaks(rp.phi_dot)
    out["peak_abs_phi_ddot"] = _peaks(rp.phi_ddot)
    out["peak_time_theta_ddot"] = pair_list(t[np.argmax(np.abs(rp.theta_ddot), axis=0)])
    out["peak_time_theta_dot"] = pair_list(t[np.argmax(np.abs(rp.theta_dot), axis=0)])
    out["start"] = {
        "phi_dot": pair_list(rp.phi_dot[0]),
        "path_speed": float(np.linalg.norm(rp.phi_dot[0])),
        "theta_dot": pair_list(rp.theta_dot[0]),
        "theta_ddot": pair_list(rp.theta_ddot[0]),
    }
    out["end"] = {
        "phi_dot": pair_list(rp.phi_dot[-1]),
        "path_speed": float(np.linalg.norm(rp.phi_dot[-1])),
        "theta_dot": pair_list(rp.theta_dot[-1]),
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
