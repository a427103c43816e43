"""The collocation NLP: its constraints and objective, built once per structure and cached.

Variables and parameters: ``structure`` (the decision vector ``_Layout``, the parameter vector
``_Parameters``). Constraints, in the order of the rows: continuity of phi and phi_dot where
two intervals meet (the state integrated exactly, ``motion._polynomial``); phi at the segment
ends equal to the waypoints; phi_dot at the start equal to the start's (0 at rest) and at the
end 0; from a moving start with a jerk limit, phi_ddot at the start equal to the start's; the
limits, each divided by its own so that every row reads |value| / limit <= 1 (or <= p), at
both ends and the midpoint of each interval, once where two meet (the jerk, which jumps at a
knot, on both sides of each), but for what a moving start fixes at t = 0 (its velocity, and
under a jerk limit its acceleration and torque), the torque the actuators' own (the drive's
inertia and viscous friction exactly, its Coulomb friction as ``|tau| <= limit - coulomb``);
the closure ratio (c / rho)^2 at the same points, within 1 - CLOSURE_MARGIN; and, but for
``time``, the sum of T equal to the duration.
The model's functions take the mechanism as numbers (``planner.model.symbolic``), so one NLP
serves every mechanism. The model is evaluated at the points by one small function per
fraction of an interval (``points``); the rows take its values.

Two Ipopt solvers are built per structure: the cold one, from an initial guess, and the warm
one, for a tightening's re-solve from the previous primal-dual point (its options differ:
``options``); the warm one reuses the cold one's derivative functions. With an exact Hessian
(effort, peak torque, and the rescue below) the derivatives are built by the chain rule
through the points (``derivatives``: 0.1-0.2 s a structure, where CasADi's own of the expanded
graph took 5-13 s and 300-500 MB). A minimum-time structure (L-BFGS) takes its Jacobian
and gradient through the points too where the point functions are compiled (``native``:
1.2x faster at the median, 0.2 s to build and a few MB against 0.8-2 s and 100-160 MB); where
they stay in CasADi's virtual machine (``SPM_NATIVE=0``, no compiler) its Jacobian is built
from the expanded graph instead, by reverse-mode AD, block by block (``_reverse_jacobian``:
half the instructions of CasADi's own choice, forward; there the points' Jacobian would make
it 2x slower). The two give the same durations to 3e-7 relative; which one an NLP takes is
whether its point functions are compiled when it is built (``points_compiled``), so a machine
whose cache holds them (after the warm-up's first compile, or an image's build) plans the same
every time. A
minimum-time structure has two more, exact-Hessian, solvers, each built when first needed
(``_exact_solver``): the rescue of an L-BFGS solve that does not converge, and a re-plan's
first solve from the previous optimum. Each carries its ``DeadlineStop``.
NLP_CACHE_SIZE structures are kept per process.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any, cast

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.planners.collocation.derivatives import chain_rule_nlp, points_compiled
from planner.planners.collocation.motion import _polynomial
from planner.planners.collocation.options import DeadlineStop, _solver_options
from planner.planners.collocation.points import (
    POINT_ROWS,
    PointModel,
    interval_inputs,
    interval_lengths,
    point_values,
)
from planner.planners.collocation.structure import (
    _Layout,
    _Parameters,
    _Structure,
    parameter_count,
)

__all__ = ["CLOSURE_MARGIN", "JACOBIAN_BLOCK_ROWS", "NLP_CACHE_SIZE", "clear_nlp_cache"]

FloatArray = NDArray[np.float64]

CLOSURE_MARGIN = 1e-6  # (c / rho)^2 <= 1 - this keeps the inverse kinematics real
# Structures kept per process (each a cold and a warm solver sharing their derivatives): each
# costs memory (CasADi's expanded SX graphs and Ipopt's derivative functions): 4 waypoints
# ~100 MB for minimum time without a jerk limit, ~160 MB with one, where its Jacobian comes
# from the expanded graph (its points not compiled); through the points and never expanded, a
# few MB. The four of the service's warm-up (``warmup``) take 224 MB in all with the points
# compiled; two more are kept for other structures.
NLP_CACHE_SIZE = 6
# Constraint rows whose Jacobian the reverse mode builds at a time (``_reverse_jacobian``):
# the Jacobian's build 0.25-0.34 s for 4 waypoints, 0.9-1.2 s under jerk limits, with 5-35
# rows a block (all at once: 1.4 and 6.5 s)
JACOBIAN_BLOCK_ROWS = 20


@dataclass(frozen=True)
class _Nlp:
    """A built NLP: its Ipopt solver, its deadline stop, its variable layout, its
    constraint bounds (rows,), and whether its point functions were compiled when it was
    built (``derivatives.points_compiled``)."""

    solver: ca.Function
    stop: DeadlineStop
    layout: _Layout
    lbg: FloatArray
    ubg: FloatArray
    compiled: bool


@lru_cache(maxsize=NLP_CACHE_SIZE)
def _solvers(structure: _Structure) -> tuple[_Nlp, _Nlp]:
    """The cold and the warm solver of ``structure`` (module docstring)."""
    layout = _Layout.of(structure)
    x, params, objective, g, lbg, ubg = _expressions(structure)
    problem: Any = {"x": x, "p": params, "f": objective, "g": g}
    built = []
    shared: dict[str, object] = {}
    compiled = points_compiled(PointModel.of(structure))
    expanded = structure.objective == "time" and not compiled
    if expanded:  # L-BFGS in the virtual machine: the expanded graph's Jacobian is faster
        shared["jac_g"] = _reverse_jacobian(ca.Function("nlp", [x, params], [objective, g]))
    else:  # through the points (``derivatives``), nothing expanded
        problem, derivatives = _chain_rule_problem(structure)
        if structure.objective == "time":  # L-BFGS: no Hessian
            derivatives.pop("hess_lag")
        shared = {**derivatives, "expand": False}
    for warm in (False, True):
        stop = DeadlineStop(layout.size, g.shape[0], params.shape[0])
        options = {**_solver_options(structure.objective, warm, stop), **shared}
        solver = ca.nlpsol("collocation", "ipopt", problem, cast(Any, options))
        built.append(_Nlp(solver, stop, layout, lbg, ubg, compiled))
        if not warm and expanded:
            shared = {**_derivatives(solver), "expand": False}
            problem = solver.oracle().expand()  # the warm solver's: expanded once
    return built[0], built[1]


def _expressions(
    structure: _Structure,
) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX, FloatArray, FloatArray]:
    """``structure``'s NLP as MX: its decision vector x, its parameters p, its objective f and
    rows g (of x and p, the model's values at the points mapped), and the rows' bounds."""
    layout = _Layout.of(structure)
    x = ca.MX.sym("x", layout.size)
    params = ca.MX.sym("p", parameter_count(structure.segments, structure.envelope_lines))
    par = _Parameters.split(params, structure.segments, structure.envelope_lines)
    v = layout.split(x)
    g, lbg, ubg, objective = _rows(structure, v, par, _point_values(structure, v, par))
    return x, params, objective, g, lbg, ubg


@lru_cache(maxsize=4)
def _exact_solver(structure: _Structure, warm: bool) -> _Nlp:
    """An exact-Hessian solver of a minimum-time ``structure``, built when first needed, its
    derivatives through the points (``derivatives``). Warm: the rescue that goes on from an
    L-BFGS solve that did not converge in LBFGS_MAX_ITER iterations, from its last
    primal-dual point; cold: a re-plan's first solve, from the previous optimum
    (``planner.warm_start``) with no multipliers (``solve._solve``)."""
    cold, _ = _solvers(structure)
    stop = DeadlineStop(cold.layout.size, len(cold.lbg), cold.solver.size1_in(1))
    problem, derivatives = _chain_rule_problem(structure)
    options = {
        **_solver_options(structure.objective, warm, stop, exact_hessian=True),
        **derivatives,
        "expand": False,
    }
    solver = ca.nlpsol("collocation", "ipopt", problem, cast(Any, options))
    return _Nlp(solver, stop, cold.layout, cold.lbg, cold.ubg, cold.compiled)


def _chain_rule_problem(structure: _Structure) -> tuple[dict[str, ca.MX], dict[str, ca.Function]]:
    """nlpsol's problem of ``structure`` and its derivatives, all through the points
    (``derivatives.chain_rule_nlp``)."""
    oracle, derivatives = chain_rule_nlp(structure, _rows)
    x = ca.MX.sym("x", oracle.size1_in(0))
    params = ca.MX.sym("p", oracle.size1_in(1))
    objective, g = oracle(x, params)
    return {"x": x, "p": params, "f": objective, "g": g}, derivatives


def _build(structure: _Structure, warm: bool = False) -> _Nlp:
    """The Ipopt solver of ``structure`` (cached per process); with ``warm``, the solver that
    starts from a previous solution's multipliers (``_solve``)."""
    cold, hot = _solvers(structure)
    return hot if warm else cold


def _reverse_jacobian(nlp: ca.Function) -> ca.Function:
    """The constraint Jacobian of ``nlp`` ((x, p) -> (f, g)) by reverse-mode AD, expanded, as
    nlpsol's ``jac_g`` ((x, p) -> (g, dg/dx)): half the instructions of the forward mode
    CasADi's heuristic picks for these rows (4 waypoints: 151,409 against 271,818; under jerk
    limits 426,625 against 880,489) and 2-3x faster an evaluation. Built JACOBIAN_BLOCK_ROWS
    rows at a time (the same sparsity): CasADi's reverse sweep over all the rows at once takes
    1.4 and 6.5 s to build, in blocks a structure builds 0.2-0.3 s longer than before."""
    expanded = nlp.expand()
    x, p = expanded.sx_in()
    g = expanded.call([x, p])[1]
    blocks = []
    for start in range(0, g.shape[0], JACOBIAN_BLOCK_ROWS):
        rows = g[start : min(start + JACOBIAN_BLOCK_ROWS, g.shape[0])]
        block = ca.Function("rows", [x, p], [rows], ["x", "p"], ["g"], {"ad_weight": 1.0})
        blocks.append(block.factory("rows_jac", ["x", "p"], ["jac:g:x"])(x, p))
    return ca.Function("nlp_jac_g", [x, p], [g, ca.vertcat(*blocks)], ["x", "p"], ["g", "jac_g_x"])


def _derivatives(solver: ca.Function) -> dict[str, ca.Function]:
    """A minimum-time ``solver``'s derivative functions (L-BFGS: no Hessian), as the options
    that hand them to another solver of the same NLP (which then builds none of its own)."""
    names = {"jac_g": "nlp_jac_g", "grad_f": "nlp_grad_f"}
    return {option: solver.get_function(name) for option, name in names.items()}


def _point_values(structure: _Structure, v: dict[str, ca.MX], par: _Parameters) -> ca.MX:
    """The model's values (POINT_OUTPUTS, 3K) at the collocation points of the decision
    vector's blocks ``v`` (``points.point_values``)."""
    inputs = interval_inputs(v, interval_lengths(structure, v["T"]))
    return point_values(PointModel.of(structure), inputs, par.mech)


def _rows(
    structure: _Structure, v: dict[str, ca.MX], par: _Parameters, values: ca.MX
) -> tuple[ca.MX, FloatArray, FloatArray, ca.MX]:
    """The constraint rows g, their bounds lbg, ubg and the objective (module docstring), from
    the decision vector's blocks ``v``, the parameters ``par`` and the model's ``values`` at
    the collocation points (POINT_OUTPUTS, 3K) (``_point_values``, or symbols of their own for
    the chain rule of ``derivatives``); every expression here but those values is cheap."""
    k, s, n = structure.intervals, structure.segments, structure.per_segment
    phi, dphi, u, seg_t, peak = v["phi"], v["dphi"], v["u"], v["T"], v["p"]
    h = ca.repmat(interval_lengths(structure, seg_t), 2, 1)
    a0, a1 = _polynomial(u[:, :-1], u[:, 1:], h)
    p0, v0 = phi[:, :-1], dphi[:, :-1]
    # the state integrated to each interval's end meets the next knot's
    p = p0 + v0 * h + a0 * h**2 / 2 + a1 * h**3 / 6
    vv = v0 + a0 * h + a1 * h**2 / 2
    cont = [ca.vec(p - phi[:, 1:]), ca.vec(vv - dphi[:, 1:])]
    theta_dot, theta_ddot, theta_dddot, tau_all = (
        values[POINT_ROWS[name], :] for name in ("theta_dot", "theta_ddot", "theta_dddot", "tau")
    )
    inertia, viscous, coulomb = (ca.repmat(par.drive[:, c], 1, 3 * k) for c in range(3))
    tau_all = tau_all + inertia * theta_ddot + viscous * theta_dot  # and coulomb, in ``torque``
    once = [*range(2 * k), 3 * k - 1]  # one state where two intervals meet: one row (not jerk)
    ratio = values[POINT_ROWS["ratio"], once]
    ends = [dphi[:, 0] - par.start_rate, dphi[:, -1]]
    if structure.moving and structure.jerk:  # the start's acceleration too
        ends.append(u[:, 0] - par.start_acceleration)
    g = [*cont, ca.vec(phi[:, list(range(0, k + 1, n))] - par.waypoints), *ends]
    equalities = 4 * k + 2 * (s + 1) + 2 * len(ends)
    lbg, ubg = [np.zeros(equalities)], [np.zeros(equalities)]

    def bounded(values: ca.MX, column: int, top: ca.MX | float) -> None:
        """Rows |values / limits[:, column]| <= top: one two-sided row each for a number, two
        one-sided rows each for a variable (p)."""
        scaled = values / ca.repmat(par.limits[:, column], 1, values.shape[1])
        if isinstance(top, float):  # one two-sided row: half the rows of the KKT system
            g.append(ca.vec(scaled))
            lbg.append(-top * np.ones(values.numel()))
            ubg.append(top * np.ones(values.numel()))
            return
        g.extend([ca.vec(scaled - top), ca.vec(-scaled - top)])
        lbg.append(-np.inf * np.ones(2 * values.numel()))
        ubg.append(np.zeros(2 * values.numel()))

    # from a moving start the state at t = 0 is the start's, not the NLP's: its velocity (and
    # under a jerk limit its acceleration and torque) rows would only refuse a start near a
    # limit once a tightening lowers it (``braking.unheld`` checks the start itself)
    free = once[1:] if structure.moving else once  # the points whose state the NLP sets
    dynamic = free if structure.jerk else once  # ... and whose acceleration it sets
    rows, low, high = _torque_rows(
        structure, tau_all[:, dynamic], theta_dot[:, dynamic], coulomb[:, dynamic], par, peak
    )
    g.extend(rows)
    lbg.append(low)
    ubg.append(high)
    bounded(theta_dot[:, free], 1, 1.0)
    if structure.acceleration:
        bounded(theta_ddot[:, dynamic], 2, 1.0)
    if structure.jerk:  # it jumps at the knots: imposed on both sides of each
        bounded(theta_dddot, 3, 1.0)
    if structure.rms:
        energy, limit_rows = _rms_rows(structure, v["E"], tau_all, coulomb, h, seg_t, par)
        g.extend([energy, limit_rows])
        lbg.extend([np.zeros(2 * k), -np.inf * np.ones(2)])
        ubg.extend([np.zeros(2 * k), np.zeros(2)])
    g.append(ca.vec(ratio))
    lbg.append(-np.inf * np.ones(2 * (2 * k + 1)))
    ubg.append((1.0 - CLOSURE_MARGIN) * np.ones(2 * (2 * k + 1)))
    if structure.objective != "time":
        g.append(ca.sum1(seg_t) - par.duration)
        lbg.append(np.zeros(1))
        ubg.append(np.zeros(1))
    objective = _objective(structure, tau_all, h, seg_t, peak)
    return ca.vertcat(*g), np.concatenate(lbg), np.concatenate(ubg), objective


def _torque_rows(
    structure: _Structure,
    tau: ca.MX,
    theta_dot: ca.MX,
    coulomb: ca.MX,
    par: _Parameters,
    peak: ca.MX,
) -> tuple[list[ca.MX], FloatArray, FloatArray]:
    """The torque rows at the points of ``tau`` (2, M) [N m] (the mechanism's, the drive's
    inertia and viscous friction), with the torque-speed envelope's (``_envelope_rows``, at
    the rates ``theta_dot`` (2, M) [rad/s]), and their bounds. The drive's Coulomb friction
    ``c sign(theta_dot)`` is kept conservatively and smooth, ``|tau| + c <= limit`` (times p
    for ``peak_torque``): exact wherever the actuator moves, c more where it rests."""
    limit = ca.repmat(par.limits[:, 0], 1, tau.shape[1])
    n = tau.numel()
    envelope = _envelope_rows(structure, tau, theta_dot, coulomb, par)
    lines = len(envelope) * n  # two-sided rows, each |value| <= 1
    if structure.objective == "peak_torque":
        scaled, friction = tau / limit, coulomb / limit
        rows = [ca.vec(scaled + friction - peak), ca.vec(-scaled + friction - peak), *envelope]
        low = np.concatenate([-np.inf * np.ones(2 * n), -np.ones(lines)])
        return rows, low, np.concatenate([np.zeros(2 * n), np.ones(lines)])
    # one two-sided row each: |tau| / (limit - c) <= 1
    rows = [ca.vec(tau / (limit - coulomb)), *envelope]
    return rows, -np.ones(n + lines), np.ones(n + lines)


def _envelope_rows(
    structure: _Structure, tau: ca.MX, theta_dot: ca.MX, coulomb: ca.MX, par: _Parameters
) -> list[ca.MX]:
    """The torque-speed envelope, exactly, at the points of ``tau``, ``theta_dot`` (2, M):
    per line l, ``|tau| + b_l |theta_dot| + c <= a_l`` as the two two-sided rows
    ``|tau +- b_l theta_dot| / (a_l - c) <= 1`` (|theta_dot| split into both signs: the larger
    of the two is |tau| + b_l |theta_dot|), linear in tau and theta_dot; the Coulomb friction
    c kept as the torque rows keep it."""
    m = tau.shape[1]
    rows = []
    for line in range(structure.envelope_lines):
        a = ca.repmat(par.envelope_a[:, line], 1, m)
        b = ca.repmat(par.envelope_b[:, line], 1, m)
        room = a - coulomb
        rows += [ca.vec((tau + b * theta_dot) / room), ca.vec((tau - b * theta_dot) / room)]
    return rows


RMS_SMOOTHING = 1e-6  # [N m] |tau| as sqrt(tau^2 + this^2) in the RMS rows' Coulomb term


def _rms_rows(
    structure: _Structure,
    energy: ca.MX,
    tau_all: ca.MX,
    coulomb: ca.MX,
    h: ca.MX,
    seg_t: ca.MX,
    par: _Parameters,
) -> tuple[ca.MX, ca.MX]:
    """The RMS limit over the duty cycle: the rows (2K,) that make E (2, K + 1) the integral
    of tau^2 dt up to each knot (Simpson's rule on each interval, as the effort's), and per
    actuator (2,) [s], <= 0 where the limit holds,
    ``(E_K + holding^2 dwell) / rms^2 - (T + dwell)``.

    The integral is carried interval by interval in E rather than summed in one row: a row
    that depends on every knot's torque would make the constraint Jacobian's forward colouring
    as wide as the decision vector, and the NLP slow to build. The Coulomb
    friction c enters as ``(|tau| + c)^2`` (smooth: ``|tau|`` as sqrt(tau^2 +
    RMS_SMOOTHING^2)), at least the square of ``tau + c sign(theta_dot)``."""
    k = structure.intervals
    sq = []
    for i in range(3):
        tau = tau_all[:, i * k : (i + 1) * k]
        c = coulomb[:, i * k : (i + 1) * k]
        sq.append(tau**2 + 2 * c * ca.sqrt(tau**2 + RMS_SMOOTHING**2) + c**2)
    simpson = ca.repmat(h[0, :] / 6, 2, 1) * (sq[0] + 4 * sq[1] + sq[2])
    steps = ca.vec(energy[:, 1:] - energy[:, :-1] - simpson)
    cycle = ca.sum1(seg_t) + par.dwell
    return steps, (energy[:, k] + par.holding**2 * par.dwell) / par.rms_limit**2 - cycle


def _objective(structure: _Structure, tau_all: ca.MX, h: ca.MX, seg_t: ca.MX, peak: ca.MX) -> ca.MX:
    """The NLP's objective: for ``effort`` the integral of |tau|^2 dt by Simpson's rule on each
    interval (``tau_all`` (2, 3K): the torques at the starts, midpoints and ends; ``h`` (2, K)
    the interval lengths), for ``time`` the sum of the segment durations, else the peak p."""
    k = structure.intervals
    if structure.objective == "effort":
        sq = [ca.sum1(tau_all[:, i * k : (i + 1) * k] ** 2) for i in range(3)]
        return ca.sum2(h[0, :] / 6 * (sq[0] + 4 * sq[1] + sq[2]))
    if structure.objective == "time":
        return ca.sum1(seg_t)
    return peak


def clear_nlp_cache() -> None:
    """Forget every NLP built in this process: the next plan of each structure builds its own
    (what a cold start costs, measured by ``benchmarks.perf.targets``)."""
    _solvers.cache_clear()
    _exact_solver.cache_clear()
