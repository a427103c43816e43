"""The model at the collocation points: one small function per point of an interval, mapped.

Every nonlinear term of the NLP that costs anything (the inverse kinematics, the actuator
rates to the third derivative and the inverse dynamics) is evaluated at the start, the midpoint
and the end of each interval (``POINT_FRACTIONS``), and depends only on that interval's own
variables ``w`` (POINT_INPUTS,): phi_k, phi_dot_k, u_k, u_{k+1}, each (2,), and the interval's
length h [s]. ``point_function`` states that model once per fraction, as a CasADi SX
function of ``w`` and the mechanism's numbers, and ``point_values`` maps it over the K
intervals: the NLP's rows (``nlp._rows``) take its values, and its derivatives
(``derivatives``) are built from the derivatives of this one small function, not from the
whole NLP's expanded graph.

A point's values (POINT_OUTPUTS,): theta_dot [rad/s], theta_ddot [rad/s^2], theta_dddot
[rad/s^3], the mechanism's torque tau [N m] (without the drive's) and the closure ratios
(c / rho)^2, each (2,) (``POINT_ROWS`` names the slices).
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import casadi as ca
import numpy as np

from planner.model.mechanism import WorkingMode
from planner.model.symbolic import (
    MECHANISM_PARAMETERS,
    parametric_actuator_state_function,
    parametric_closure_ratio_function,
)
from planner.planners.collocation.motion import _polynomial
from planner.planners.collocation.structure import _Structure

__all__ = [
    "POINT_FRACTIONS",
    "POINT_INPUTS",
    "POINT_OUTPUTS",
    "POINT_ROWS",
    "PointModel",
    "interval_inputs",
    "interval_lengths",
    "point_function",
    "point_values",
]

POINT_FRACTIONS = (0.0, 0.5, 1.0)  # of an interval's length: its start, midpoint and end
POINT_INPUTS = 9  # phi_k, phi_dot_k, u_k, u_{k+1} (each 2) and h
POINT_ROWS = {
    "theta_dot": slice(0, 2),
    "theta_ddot": slice(2, 4),
    "theta_dddot": slice(4, 6),
    "tau": slice(6, 8),
    "ratio": slice(8, 10),
}
POINT_OUTPUTS = 10


class PointModel(NamedTuple):
    """What the point function depends on besides its inputs: the dynamics model, the working
    mode, gravity, and whether the NLP limits the jerk (without, theta_dddot is 0: no row
    reads it, and none of its derivatives is built)."""

    model: str
    mode: WorkingMode
    gravity: bool
    jerk: bool

    @staticmethod
    def of(structure: _Structure) -> PointModel:
        return PointModel(structure.model, structure.mode, structure.gravity, structure.jerk)


@lru_cache(maxsize=32)
def point_function(point_model: PointModel, fraction: float) -> ca.Function:
    """``f(w, mech) -> values`` at ``fraction`` of an interval: w (POINT_INPUTS,), mech
    (MECHANISM_PARAMETERS,), values (POINT_OUTPUTS,) (module docstring)."""
    model, mode, gravity, jerk = point_model
    w = ca.SX.sym("w", POINT_INPUTS)
    mech = ca.SX.sym("mech", MECHANISM_PARAMETERS)
    phi0, v0, u0, u1, h = w[0:2], w[2:4], w[4:6], w[6:8], w[8]
    a0, a1 = _polynomial(u0, u1, h)
    tau = fraction * h
    phi = phi0 + v0 * tau + a0 * tau**2 / 2 + a1 * tau**3 / 6
    phi_dot = v0 + a0 * tau + a1 * tau**2 / 2
    state = parametric_actuator_state_function(model, mode, gravity)
    _, theta_dot, theta_ddot, theta_dddot, torque = state(phi, phi_dot, a0 + a1 * tau, a1, mech)
    if not jerk:
        theta_dddot = ca.SX.zeros(2)
    ratio = parametric_closure_ratio_function()(phi, mech)
    values = ca.vertcat(theta_dot, theta_ddot, theta_dddot, torque, ratio)
    return ca.Function(
        f"point_{round(100 * fraction)}", [w, mech], [values], ["w", "mech"], ["values"]
    )


def interval_lengths(structure: _Structure, seg_t: ca.MX) -> ca.MX:
    """Each interval's length h (1, K) [s]: its segment's duration ``seg_t`` (S,) over its
    interval count."""
    seg_of = np.repeat(np.arange(structure.segments), structure.per_segment)
    return ca.reshape(seg_t[seg_of.tolist()] / structure.per_segment, 1, structure.intervals)


def interval_inputs(v: dict[str, ca.MX], h: ca.MX) -> ca.MX:
    """Each interval's point inputs (POINT_INPUTS, K) from the decision vector's blocks ``v``
    (``_Layout.split``) and the interval lengths ``h`` (1, K) [s]."""
    phi, dphi, u = v["phi"], v["dphi"], v["u"]
    return ca.vertcat(phi[:, :-1], dphi[:, :-1], u[:, :-1], u[:, 1:], h)


def point_values(point_model: PointModel, inputs: ca.MX, mech: ca.MX) -> ca.MX:
    """The values (POINT_OUTPUTS, 3K) at every interval's start, midpoint and end, in that
    order of blocks (K each), from ``inputs`` (POINT_INPUTS, K) and the mechanism's numbers
    ``mech`` (MECHANISM_PARAMETERS, 1)."""
    k = inputs.shape[1]
    mechs = ca.repmat(mech, 1, k)
    return ca.horzcat(
        *(point_function(point_model, f).map(k)(inputs, mechs) for f in POINT_FRACTIONS)
    )
