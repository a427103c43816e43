"""The NLP's derivatives by the chain rule through its collocation points.

The NLP's rows and objective are cheap expressions (``nlp._rows``) of the decision vector x and
of the model's values y (POINT_OUTPUTS, 3K) at the collocation points, and each point's values
depend only on its interval's own inputs w = S x (POINT_INPUTS,), S a constant selection
(``points``): y = P(w). So, with G = dy/dx = blockdiag(dP/dw) S,

- the constraint Jacobian is ``g_x + g_y G``,
- the objective's gradient ``f_x + G^T f_y``,
- and the Hessian of the Lagrangian L = sigma f + lambda^T g is
  ``[I; G]^T L_zz [I; G] + S^T blockdiag(d^2 (mu_i^T P) / dw^2) S``, z = (x, y), with
  mu = dL/dy: the first term is the cheap rows' own curvature carried through the points'
  first derivatives, the second the points' curvature weighted by what the rows make of it.

The cheap part is differentiated as CasADi SX on its own (small) graph; the points' part is the
first and second derivatives of one point function per fraction, 9 inputs wide, mapped over the
K intervals. Building them costs a fraction of a second whatever K, where CasADi's own
derivatives of the NLP's expanded graph took seconds (an exact Hessian: 4-9 s and 300-400 MB
for 4 waypoints under jerk limits, 13 s for eq. 30); they are the same derivatives, to
rounding (tests/planner/planners/collocation/test_derivatives.py).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import Any, NamedTuple, cast

import casadi as ca

from planner.model.symbolic import MECHANISM_PARAMETERS
from planner.planners.collocation.native import native
from planner.planners.collocation.points import (
    POINT_FRACTIONS,
    POINT_INPUTS,
    POINT_OUTPUTS,
    PointModel,
    interval_inputs,
    interval_lengths,
    point_function,
)
from planner.planners.collocation.structure import (
    _Layout,
    _Parameters,
    _Structure,
    parameter_count,
)

__all__ = ["PointFunctions", "chain_rule_nlp", "point_derivatives", "points_compiled"]

# ``nlp._rows``: (structure, blocks, parameters, point values) -> (g, lbg, ubg, objective)
Rows = Callable[..., tuple[Any, Any, Any, Any]]


class PointFunctions(NamedTuple):
    """The point function P at one fraction and its derivatives (``_point_functions``)."""

    values: ca.Function  # (w, mech) -> P (POINT_OUTPUTS,)
    jac: ca.Function  # (w, mech) -> dP/dw (POINT_OUTPUTS, POINT_INPUTS)
    vjp: ca.Function  # (w, mech, seed) -> (dP/dw)^T seed (POINT_INPUTS,)
    hess: ca.Function  # (w, mech, mu) -> d^2 (mu^T P) / dw^2 (POINT_INPUTS, POINT_INPUTS)


@lru_cache(maxsize=32)
def _point_functions(point_model: PointModel, fraction: float) -> PointFunctions:
    """The point function P at ``fraction`` and its derivatives, each with its structural
    sparsity, their common subexpressions eliminated (``cse``: 56 % of the values'
    instructions, half the Jacobian's, 70 % of the Hessian's)."""
    point = point_function(point_model, fraction)
    w = ca.SX.sym("w", POINT_INPUTS)
    mech = ca.SX.sym("mech", MECHANISM_PARAMETERS)
    mu = ca.SX.sym("mu", POINT_OUTPUTS)
    values = point(w, mech)
    options = {"cse": True}
    curvature = ca.hessian(ca.dot(mu, values), w)[0]
    return PointFunctions(
        ca.Function("point_values", [w, mech], [values], options),
        ca.Function("point_jac", [w, mech], [ca.jacobian(values, w)], options),
        ca.Function("point_vjp", [w, mech, mu], [ca.jtimes(values, w, mu, True)], options),
        ca.Function("point_hess", [w, mech, mu], [curvature], options),
    )


def point_derivatives(point_model: PointModel, build: bool = False) -> list[PointFunctions]:
    """The point functions of every fraction (``_point_functions``), compiled where their
    libraries are built (``native``; with ``build``, the missing ones' builds started)."""
    return [
        PointFunctions(*native(_point_functions(point_model, f), (point_model, f), build))
        for f in POINT_FRACTIONS
    ]


def points_compiled(point_model: PointModel) -> bool:
    """Whether every point function of ``point_model`` runs compiled in this process (its
    libraries built: ``native``)."""
    kinds = point_derivatives(point_model)
    return all(f.class_name() == "External" for kind in kinds for f in kind)


def chain_rule_nlp(structure: _Structure, rows: Rows) -> tuple[ca.Function, dict[str, ca.Function]]:
    """``structure``'s NLP ``(x, p) -> (f, g)``, and nlpsol's ``jac_g``, ``grad_f`` and
    ``hess_lag`` of it (module docstring), with the names and signatures of CasADi's own;
    ``rows`` is ``nlp._rows``. None of them is expanded: each is a few calls of SX functions
    (the cheap part's, the points' mapped) and sparse products."""
    layout = _Layout.of(structure)
    k, nx = structure.intervals, layout.size
    n_par = parameter_count(structure.segments, structure.envelope_lines)
    cheap = _cheap_part(structure, layout, n_par, rows)

    x, p = ca.MX.sym("x", nx), ca.MX.sym("p", n_par)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", cheap["g"].size1_out(0))
    v = layout.split(x)
    par = _Parameters.split(p, structure.segments, structure.envelope_lines)
    inputs = interval_inputs(v, interval_lengths(structure, v["T"]))  # (POINT_INPUTS, K)
    mechs = ca.repmat(par.mech, 1, k)
    point_model = PointModel.of(structure)
    kinds = point_derivatives(point_model)
    y = ca.horzcat(*(kind.values.map(k)(inputs, mechs) for kind in kinds))  # (POINT_OUTPUTS, 3K)
    jac_blocks = ca.horzcat(*(kind.jac.map(k)(inputs, mechs) for kind in kinds))
    dy_dw = ca.MX(_blocks(kinds, "jac", k), _nonzeros(jac_blocks))
    select = _selection(layout, structure, inputs, x)  # dw/dx (POINT_INPUTS 3K, nx)
    dy_dx = ca.mtimes(dy_dw, select)

    # the oracle's values through the points too, compiled where they are: nlpsol takes its
    # f and g from it at every trial point, and differentiates it for nothing (its solvers
    # make no ``nlp_grad``: ``options._solver_options``), so a compiled function, which has no
    # derivatives, serves (in the virtual machine they cost a fifth of a re-plan's Ipopt time)
    f, g = cheap["fg"](x, y, p)
    oracle = ca.Function("nlp", [x, p], [f, g], ["x", "p"], ["f", "g"])
    g, g_x, g_y = cheap["g"](x, y, p)
    f, f_x, f_y = cheap["f"](x, y, p)
    jac_g = ca.Function(
        "nlp_jac_g", [x, p], [g, g_x + ca.mtimes(g_y, dy_dx)], ["x", "p"], ["g", "jac_g_x"]
    )
    gradient = f_x  # minimum time's objective (the durations) takes nothing of the points
    if cheap["f"].sparsity_out(2).nnz():
        seeds = ca.reshape(f_y, POINT_OUTPUTS, 3 * k)  # its gradient in y, a point a column
        pulled = ca.horzcat(
            *(
                kind.vjp.map(k)(inputs, mechs, seeds[:, i * k : (i + 1) * k])
                for i, kind in enumerate(kinds)
            )
        )
        gradient = f_x + ca.mtimes(select.T, ca.vec(pulled))
    grad_f = ca.Function("nlp_grad_f", [x, p], [f, gradient], ["x", "p"], ["f", "grad_f_x"])

    l_zz, mu = cheap["hess"](x, y, p, lam_f, lam_g)
    hess_blocks = ca.horzcat(
        *(
            kind.hess.map(k)(inputs, mechs, mu[:, i * k : (i + 1) * k])
            for i, kind in enumerate(kinds)
        )
    )
    d2y = ca.MX(_blocks(kinds, "hess", k), _nonzeros(hess_blocks))
    lift = ca.vertcat(ca.DM.eye(nx), dy_dx)  # dz/dx
    hessian = ca.mtimes([lift.T, l_zz, lift]) + ca.mtimes([select.T, d2y, select])
    hess_lag = ca.Function(
        "nlp_hess_l",
        [x, p, lam_f, lam_g],
        [ca.triu(hessian)],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    return oracle, {"jac_g": jac_g, "grad_f": grad_f, "hess_lag": hess_lag}


def _blocks(kinds: list[PointFunctions], name: str, k: int) -> ca.Sparsity:
    """The block-diagonal sparsity of the points' ``name`` (jac or hess) over the 3K points:
    each block the function's own (structural) sparsity, K blocks a fraction. The points'
    derivatives are kept as sparse as they are: their zeros, made dense, would fill the KKT
    system (under jerk limits 9,327 Jacobian nonzeros against 6,543)."""
    return ca.diagcat(*(getattr(kind, name).sparsity_out(0) for kind in kinds for _ in range(k)))


def _nonzeros(blocks: ca.MX) -> ca.MX:
    """The nonzeros of the mapped blocks side by side (a map's outputs, horizontally
    concatenated), in the order of the block-diagonal matrix ``_blocks`` describes."""
    return blocks.nz[:]


def _cheap_part(
    structure: _Structure, layout: _Layout, n_par: int, rows: Rows
) -> dict[str, ca.Function]:
    """The rows g and the objective f as SX functions of (x, y, p), with their derivatives in
    x and in y, and the Hessian of the Lagrangian in z = (x, y) with mu = dL/dy."""
    k = structure.intervals
    x = ca.SX.sym("x", layout.size)
    y = ca.SX.sym("y", POINT_OUTPUTS, 3 * k)
    p = ca.SX.sym("p", n_par)
    # the blocks' functions are typed for MX; SX takes the same calls
    par = _Parameters.split(cast(Any, p), structure.segments, structure.envelope_lines)
    g, _, _, f = rows(structure, layout.split(cast(Any, x)), par, y)
    y_vec = ca.vec(y)
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
    lagrangian = lam_f * f + ca.dot(lam_g, g)
    z = ca.vertcat(x, y_vec)
    l_zz = ca.hessian(lagrangian, z)[0]
    mu = ca.reshape(ca.gradient(lagrangian, y_vec), POINT_OUTPUTS, 3 * k)
    return {
        "fg": ca.Function("cheap_fg", [x, y, p], [f, g]),
        "g": ca.Function("cheap_g", [x, y, p], [g, ca.jacobian(g, x), ca.jacobian(g, y_vec)]),
        "f": ca.Function("cheap_f", [x, y, p], [f, ca.gradient(f, x), ca.gradient(f, y_vec)]),
        "hess": ca.Function("cheap_hess", [x, y, p, lam_f, lam_g], [l_zz, mu]),
    }


def _selection(layout: _Layout, structure: _Structure, inputs: ca.MX, x: ca.MX) -> ca.DM:
    """dw/dx (POINT_INPUTS 3K, nx) for the points of every fraction, in the order of y's
    columns: constant, since every point input is linear in x."""
    once = ca.Function("select", [x], [ca.jacobian(ca.vec(inputs), x)])(ca.DM.zeros(layout.size))
    return ca.vertcat(*[ca.sparsify(once)] * len(POINT_FRACTIONS))
