"""The collocation NLP's derivatives by the chain rule through its points (``derivatives``)
against CasADi's own derivatives of the same NLP expanded, and against finite differences.

The NLP of each structure is the one ``nlp._solvers`` states (the rows of ``nlp._rows`` on the
model's values at the points); ``chain_rule_nlp`` must give its f and g, and the Jacobian, the
gradient and the Hessian of the Lagrangian, to rounding, at points drawn around the workspace's
centre with the mechanisms' own numbers, for every kind of row: limits with and without
acceleration and jerk, a moving start, peak torque, an RMS limit, a torque-speed envelope.
"""

from __future__ import annotations

from typing import Any, cast

import casadi as ca
import numpy as np
import pytest

from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.model.symbolic import MECHANISM_PARAMETERS, mechanism_parameters
from planner.planners.collocation import derivatives as derivatives_module
from planner.planners.collocation import nlp as nlp_module
from planner.planners.collocation.derivatives import chain_rule_nlp
from planner.planners.collocation.nlp import _expressions, _rows, clear_nlp_cache
from planner.planners.collocation.structure import (
    _Layout,
    _Structure,
    parameter_count,
)
from planner.planning import plan
from planner.problem import PlanInput
from planner.trajectory import Limits

pytestmark = pytest.mark.slow(seconds=15)  # the longest files first (tests/conftest.py)

OTHER = Mechanism(alpha1=np.radians(35.0), alpha2=np.radians(40.0), beta=np.radians(45.0), mass=8.0)
STRUCTURES = {
    "effort": _Structure("rigid_body", DEFAULT_WORKING_MODE, True, 2, 2, "effort", False, False),
    "effort, jerk": _Structure(
        "rigid_body", DEFAULT_WORKING_MODE, True, 2, 2, "effort", True, True
    ),
    "peak torque, jerk, moving": _Structure(
        "rigid_body", DEFAULT_WORKING_MODE, True, 2, 2, "peak_torque", True, True, moving=True
    ),
    "time (the rescue's Hessian)": _Structure(
        "rigid_body", DEFAULT_WORKING_MODE, True, 3, 2, "time", False, False
    ),
    "effort, rms, envelope, paper model, other mode": _Structure(
        "paper", WorkingMode(-1, 1), False, 2, 2, "effort", True, False, rms=True, envelope_lines=2
    ),
}
RELATIVE = 1e-10  # chain rule against CasADi's own: the same derivatives, to rounding


def _point(structure: _Structure, mech: Mechanism, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A decision vector (x) and parameters (p) near the workspace's centre: every pose
    reachable, every limit and friction positive."""
    rng = np.random.default_rng(seed)
    layout = _Layout.of(structure)
    k, s = structure.intervals, structure.segments
    blocks = {
        "phi": rng.normal(0.0, 0.1, (k + 1, 2)),
        "dphi": rng.normal(0.0, 0.3, (k + 1, 2)),
        "u": rng.normal(0.0, 1.0, (k + 1, 2)),
        "T": rng.uniform(0.2, 0.8, s),
        "p": np.array([1.0]),
    }
    if structure.rms:
        blocks["E"] = rng.uniform(0.0, 1.0, (k + 1, 2))
    x = layout.pack(blocks)
    lines = structure.envelope_lines
    p = np.concatenate(
        [
            rng.normal(0.0, 0.1, 2 * (s + 1)),  # waypoints
            rng.uniform(0.5, 2.0, 8),  # limits
            [1.0],  # duration
            mechanism_parameters(mech),
            rng.normal(0.0, 0.2, 4),  # the start's phi_dot, phi_ddot
            rng.uniform(0.0, 0.05, 6),  # drive: inertia, viscous, Coulomb
            rng.uniform(1.0, 2.0, 2),  # RMS limit
            rng.normal(0.0, 0.5, 2),  # holding torque
            [0.5],  # dwell
            rng.uniform(3.0, 5.0, 2 * lines),  # envelope a
            rng.uniform(0.1, 0.5, 2 * lines),  # envelope b
        ]
    )
    assert p.size == parameter_count(s, lines)
    return x, p


def _reference(structure: _Structure) -> dict[str, ca.Function]:
    """CasADi's own derivatives of the NLP, from its expanded graph."""
    x, p, f, g, _, _ = _expressions(structure)
    expanded = ca.Function("nlp", [x, p], [f, g]).expand()
    xs, ps = expanded.sx_in()
    fs, gs = expanded.call([xs, ps])
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", gs.shape[0])
    hessian = ca.triu(ca.hessian(lam_f * fs + ca.dot(lam_g, gs), xs)[0])
    return {
        "nlp": expanded,
        "jac_g": ca.Function("reference_jac", [xs, ps], [gs, ca.jacobian(gs, xs)]),
        "grad_f": ca.Function("reference_grad", [xs, ps], [fs, ca.gradient(fs, xs)]),
        "hess_lag": ca.Function("reference_hess", [xs, ps, lam_f, lam_g], [hessian]),
    }


def _dense(value: Any) -> np.ndarray:
    return np.asarray(ca.densify(value), dtype=float)


def _close(actual: Any, expected: Any) -> float:
    """The largest difference of two matrices over the largest entry of the second."""
    a, b = _dense(actual), _dense(expected)
    assert a.shape == b.shape
    assert np.all(np.isfinite(b))
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("mech", [TABLE1, OTHER], ids=["table1", "other"])
@pytest.mark.parametrize("name", list(STRUCTURES))
def test_chain_rule_is_casadi_own(name: str, mech: Mechanism) -> None:
    structure = STRUCTURES[name]
    oracle, derivatives = chain_rule_nlp(structure, _rows)
    reference = _reference(structure)
    # the same structural nonzeros: no zero made a nonzero of the KKT system
    for name, output in (("jac_g", 1), ("hess_lag", 0)):
        assert derivatives[name].sparsity_out(output) == reference[name].sparsity_out(output)
    for seed in range(3):
        x, p = _point(structure, mech, seed)
        lam_f = 0.7
        lam_g = np.random.default_rng(100 + seed).normal(size=reference["nlp"].size1_out(1))
        f, g = oracle(x, p)
        f_ref, g_ref = reference["nlp"](x, p)
        assert _close(f, f_ref) < RELATIVE and _close(g, g_ref) < RELATIVE
        assert _close(derivatives["jac_g"](x, p)[1], reference["jac_g"](x, p)[1]) < RELATIVE
        assert _close(derivatives["grad_f"](x, p)[1], reference["grad_f"](x, p)[1]) < RELATIVE
        hess = derivatives["hess_lag"](x, p, lam_f, lam_g)
        assert _close(hess, reference["hess_lag"](x, p, lam_f, lam_g)) < RELATIVE
        assert cast(ca.DM, hess).sparsity().is_triu()


@pytest.mark.parametrize("name", ["effort, jerk", "peak torque, jerk, moving"])
def test_chain_rule_against_finite_differences(name: str) -> None:
    """The Jacobian's columns and the Hessian of the Lagrangian times a direction, against
    central differences of g and of the Lagrangian's gradient."""
    structure = STRUCTURES[name]
    oracle, derivatives = chain_rule_nlp(structure, _rows)
    x, p = _point(structure, TABLE1, 7)
    rng = np.random.default_rng(8)
    lam_g = rng.normal(size=oracle.size1_out(1))
    step = 1e-6
    direction = rng.normal(size=x.size)
    direction /= np.linalg.norm(direction)

    def g_of(at: np.ndarray) -> np.ndarray:
        return _dense(oracle(at, p)[1]).ravel()

    def gradient_of(at: np.ndarray) -> np.ndarray:  # of the Lagrangian f + lam_g^T g
        jac = _dense(derivatives["jac_g"](at, p)[1])
        return _dense(derivatives["grad_f"](at, p)[1]).ravel() + jac.T @ lam_g

    jac = _dense(derivatives["jac_g"](x, p)[1])
    central = (g_of(x + step * direction) - g_of(x - step * direction)) / (2 * step)
    assert np.max(np.abs(jac @ direction - central)) < 1e-6 * max(1.0, np.max(np.abs(central)))
    upper = _dense(derivatives["hess_lag"](x, p, 1.0, lam_g))
    hessian = upper + np.triu(upper, 1).T
    central = (gradient_of(x + step * direction) - gradient_of(x - step * direction)) / (2 * step)
    assert np.max(np.abs(hessian @ direction - central)) < 1e-5 * max(1.0, np.max(np.abs(central)))


def test_the_mechanism_numbers_are_a_parameter_block() -> None:
    """The parameter vector's mechanism block is where ``_point`` puts the numbers."""
    structure = STRUCTURES["effort"]
    _, p = _point(structure, OTHER, 0)
    offset = 2 * (structure.segments + 1) + 8 + 1
    assert np.array_equal(p[offset : offset + MECHANISM_PARAMETERS], mechanism_parameters(OTHER))


@pytest.mark.parametrize("jerk", [False, True], ids=["plain", "jerk"])
def test_minimum_time_through_the_points_is_the_expanded_graphs(
    jerk: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Minimum time takes its Jacobian through the points where they are compiled, from the
    expanded graph where they are not (``nlp._solvers``): the same plans, to 1e-6 relative.
    The points here stay in the virtual machine, told compiled (the same numbers bit for bit:
    test_native.py)."""
    waypoints = np.radians([[8.0, -6.0], [0.0, 3.0], [-8.0, 6.0]])
    limits = Limits((2.5, 2.5), (2.0, 2.0), *(((35.0, 35.0), (700.0, 700.0)) if jerk else ()))
    request = PlanInput(waypoints, limits, method="collocation", objective="time")
    durations: list[float] = []
    expanded: list[bool] = []  # whether compiled, at each build of the expanded graph's Jacobian
    reverse_jacobian = nlp_module._reverse_jacobian
    for compiled in (False, True):

        def spied(nlp: ca.Function, compiled: bool = compiled) -> ca.Function:
            expanded.append(compiled)
            return reverse_jacobian(nlp)

        monkeypatch.setattr(nlp_module, "_reverse_jacobian", spied)
        monkeypatch.setattr(nlp_module, "points_compiled", lambda _, told=compiled: told)
        clear_nlp_cache()
        try:
            trajectory = plan(request)
        finally:
            clear_nlp_cache()
        assert trajectory.verification is not None and trajectory.verification.ok
        assert trajectory.stats.get("fallback") is None
        durations.append(trajectory.duration)
    assert expanded == [False]  # the expanded graph's Jacobian only where not compiled
    assert durations[1] == pytest.approx(durations[0], rel=1e-6)


class _NoDerivatives(ca.Callback):  # type: ignore[misc]
    """``function``'s values with no derivatives, as a compiled (External) function has."""

    def __init__(self, function: ca.Function) -> None:
        ca.Callback.__init__(self)
        self.function = function
        self.construct(f"{function.name()}_plain", {})

    def get_n_in(self) -> int:
        return int(self.function.n_in())

    def get_n_out(self) -> int:
        return int(self.function.n_out())

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self.function.sparsity_in(i)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self.function.sparsity_out(i)

    def eval(self, arg: Any) -> list[Any]:
        self.calls += 1
        return cast(list[Any], self.function.call(arg))

    calls = 0


def test_the_nlp_takes_point_values_that_have_no_derivatives(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """nlpsol takes f and g from the oracle, whose point values are the compiled functions
    where they are (``chain_rule_nlp``), and those have no derivatives: the solvers build no
    function that differentiates them, and plan the same, to the last bit."""
    waypoints = np.radians([[8.0, -6.0], [0.0, 3.0]])
    limits = Limits((2.5, 2.5), (2.0, 2.0))
    request = PlanInput(
        waypoints,
        limits,
        method="collocation",
        objective="effort",
        duration=1.0,
        sample_period=0.01,
    )
    real = derivatives_module.point_derivatives
    alive: list[_NoDerivatives] = []  # CasADi holds a Callback by a weak reference

    def plain_values(*args: Any) -> list[Any]:
        kinds = real(*args)
        plain = [_NoDerivatives(kind.values) for kind in kinds]
        alive.extend(plain)
        return [kind._replace(values=f) for kind, f in zip(kinds, plain, strict=True)]

    solvers: list[ca.Function] = []
    real_nlpsol = ca.nlpsol

    def nlpsol(*args: Any) -> ca.Function:
        solvers.append(real_nlpsol(*args))
        return solvers[-1]

    plans = []
    for patched in (False, True):
        if patched:
            monkeypatch.setattr(derivatives_module, "point_derivatives", plain_values)
            monkeypatch.setattr(nlp_module.ca, "nlpsol", nlpsol)
        clear_nlp_cache()
        try:
            plans.append(plan(request))
        finally:
            clear_nlp_cache()
    assert plans[1].verification is not None and plans[1].verification.ok
    assert plans[1].stats.get("fallback") is None
    assert plans[0].samples is not None and plans[1].samples is not None
    np.testing.assert_array_equal(plans[1].samples.theta, plans[0].samples.theta)
    assert plans[1].stats["objective_value"] == plans[0].stats["objective_value"]
    # the oracle's f and g are the points' values (no derivative of them was built)
    assert solvers and not any(solver.has_function("nlp_grad") for solver in solvers)
    before = sum(f.calls for f in alive)
    oracle = solvers[0].oracle()
    oracle(np.zeros(oracle.size1_in(0)), np.ones(oracle.size1_in(1)))
    assert sum(f.calls for f in alive) > before
