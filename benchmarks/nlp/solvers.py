"""The NLP solvers CasADi ships, on the ``collocation`` planner's problems.

``python -m benchmarks.nlp --out DIR [--quick]`` builds the collocation NLPs of
``planner.planners.collocation`` for

- (a) minimum time through (0,0), (10,-10), (-5,-12), (-10,8) deg, rigid_body, 2.5 N m, 2 rad/s;
- (b) minimum effort through eq. 30's 73 waypoints in 2 s, same limits;
- (c) seeded random 3-5 waypoint problems of ``benchmarks.fuzz.random_request`` (collocation),

each from the planner's own initial guess (the toppra motion, ``_initial_guess``), and solves
them with every solver below, the NLP built beforehand (warm: what a worker pays per request):

- ``ipopt``: the planner's NLP exactly as ``_build`` makes it (block layout, its options);
- ``ipopt-other-hessian``: the same with the other Hessian choice (exact for time, L-BFGS else);
- ``ipopt-rebuilt``: the same NLP rebuilt from its solver's oracle (checks that a rebuild
  alone changes nothing);
- ``ipopt-variant`` (with ``--variant FILE``): ``_build`` of a changed copy of collocation.py;
- ``ipopt-stagewise``: Ipopt on the stage-wise transcription (next paragraph), the same options;
- ``fatrop``: Fatrop (``structure_detection: auto``) on the stage-wise transcription;
- ``sqp-hpipm``: CasADi's ``sqpmethod`` with HPIPM as its QP solver, on the same;
- ``madnlp``: reported unavailable when its plugin cannot load (CasADi's wheel ships the
  plugin, not the MadNLP library it needs, ``libMad.so``).

The stage-wise transcription (``benchmarks.nlp.stagewise``) is the planner's restated as an
optimal-control problem, ordered stage by stage; its optimum is the planner's: the objectives
agree to 1e-6.

Reported per problem and solver: median solve time of REPEATS [s], its ratio to ``ipopt``'s in
the same run (the machine is shared), iterations, status, the objective against ``ipopt``'s
(relative) and the worst |value| / limit at the check points. ``DIR/nlp_solvers.json`` and
``DIR/nlp_solvers.md`` hold them.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, cast

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from benchmarks.fuzz import random_request
from benchmarks.nlp.stagewise import Stagewise, stagewise
from planner.deadline import Deadline
from planner.paper_motions import EQ30_WAYPOINTS
from planner.planners import collocation as col
from planner.problem import PlanInput, PlanProblem
from planner.trajectory import Limits

__all__ = ["Case", "cases", "main", "measure", "render_markdown", "run_case"]

FloatArray = NDArray[np.float64]

LIMITS = Limits((2.5, 2.5), (2.0, 2.0))  # [N m], [rad/s]
FOUR_DEG = [[0.0, 0.0], [10.0, -10.0], [-5.0, -12.0], [-10.0, 8.0]]  # [deg] (a), a speed target
EQ30_DURATION = 2.0  # [s]
RANDOM_SEED = 9  # of the random problems (c)
RANDOM_COUNT, QUICK_RANDOM_COUNT = 5, 2
MIN_RANDOM_WAYPOINTS = 3  # random problems with fewer are drawn again
REPEATS, QUICK_REPEATS = 5, 1  # timed solves of each (median)
SAME_OPTIMUM = 1e-6  # relative objective difference from ipopt's that counts as the same optimum
ROBUST_SPEEDUP = 1.5  # a solver replaces Ipopt if this much faster on (a) and (b) and robust
STAGE_TOL = 1e-9  # the planner's Ipopt tolerance, asked of every solver
STAGE_ACCEPTABLE_TOL = 1e-6
FATROP_MAX_ITER = 300  # Fatrop's iterations: ~0.1 s each on a jerk-limited problem
SQP_MAX_ITER = 50  # SQP iterations (each one QP); the SQP runs stall well before
SOLVERS = (
    "ipopt",
    "ipopt-rebuilt",
    "ipopt-other-hessian",
    "ipopt-stagewise",
    "fatrop",
    "sqp-hpipm",
    "madnlp",
)
VARIANT: dict[str, Any] = {"module": None}  # --variant: a changed copy of collocation.py


@dataclass
class Case:
    """One collocation NLP: the problem, the planner's structure, start point and bounds."""

    name: str
    problem: PlanProblem
    objective: str
    duration: float | None
    structure: Any = None  # col._Structure
    x0: FloatArray = field(default_factory=lambda: np.zeros(0))  # block layout
    params: FloatArray = field(default_factory=lambda: np.zeros(0))
    lbx: FloatArray = field(default_factory=lambda: np.zeros(0))
    ubx: FloatArray = field(default_factory=lambda: np.zeros(0))


def _prepared(case: Case) -> Case:
    """``case`` with the planner's structure, initial guess, parameters and bounds."""
    problem = case.problem
    structure = col._structure(problem, case.objective, None)
    guide = col._guide(problem, Deadline(problem.time_limit))
    x0 = col._initial_guess(guide, structure, case.duration, problem)
    lbx, ubx, params = col.bounds_and_parameters(problem, structure, problem.limits, case.duration)
    return replace(case, structure=structure, x0=x0, params=params, lbx=lbx, ubx=ubx)


def cases(quick: bool = False) -> list[Case]:
    """Problems (a), (b) and the random (c), prepared (the toppra guide solved for each)."""
    four = PlanProblem.of(PlanInput(np.radians(FOUR_DEG), LIMITS, method="collocation"))
    circle = PlanProblem.of(
        PlanInput(
            EQ30_WAYPOINTS, LIMITS, method="collocation", objective="effort", duration=EQ30_DURATION
        )
    )
    out = [Case("a: 4 wp, time", four, "time", None)]
    out.append(Case("b: eq. 30, effort 2 s", circle, "effort", EQ30_DURATION))
    rng = np.random.default_rng(RANDOM_SEED)
    count = QUICK_RANDOM_COUNT if quick else RANDOM_COUNT
    while len(out) < 2 + count:
        request = random_request(rng, "collocation")
        if request is None or len(request["waypoints"]) < MIN_RANDOM_WAYPOINTS:
            continue
        lim = request["limits"]

        def rad(key: str, lim: dict[str, Any] = lim) -> tuple[float, float] | None:
            return None if key not in lim else (np.radians(lim[key][0]), np.radians(lim[key][1]))

        velocity = rad("velocity")
        assert velocity is not None
        limits = Limits(tuple(lim["torque"]), velocity, rad("acceleration"), rad("jerk"))
        waypoints = np.radians(request["waypoints"])
        problem = PlanProblem.of(
            PlanInput(
                waypoints,
                limits,
                path=request["path"],
                method="collocation",
                model=request["model"],
            )
        )
        kinds = "".join(k[0] for k in ("acceleration", "jerk") if k in lim)
        name = f"c{len(out) - 1}: {len(waypoints)} wp, time, {request['model']}"
        out.append(Case(name + (f", +{kinds}" if kinds else ""), problem, "time", None))
    return [_prepared(case) for case in out]


def _stage_bounds(case: Case, sw: Stagewise) -> tuple[FloatArray, FloatArray]:
    k_total, n = case.structure.intervals, case.structure.per_segment
    stride = sw.nx + sw.nu
    lbx = np.full(k_total * stride + sw.nx, -np.inf)
    ubx = np.full(k_total * stride + sw.nx, np.inf)
    lbx[[k * stride + sw.nx + 2 for k in range(k_total)]] = col.MIN_SEGMENT_TIME / n
    return lbx, ubx


# --- the solvers -----------------------------------------------------------------------------


def _ipopt_options(case: Case, other_hessian: bool = False) -> dict[str, Any]:
    """The planner's Ipopt options (``collocation._build``), optionally the other Hessian."""
    options: dict[str, Any] = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.max_iter": col.IPOPT_MAX_ITER,
        "ipopt.tol": STAGE_TOL,
        "ipopt.acceptable_tol": STAGE_ACCEPTABLE_TOL,
        "error_on_fail": False,
        "expand": True,
        **col._ipopt_options(case.objective, False),
    }
    if other_hessian:
        if case.objective == "time":
            options.pop("ipopt.hessian_approximation")
            options.pop("ipopt.mu_strategy")
        else:
            options["ipopt.hessian_approximation"] = "limited-memory"
    return options


@dataclass
class Solver:
    """A built solver and how to call it on a case."""

    function: ca.Function
    args: dict[str, Any]
    to_blocks: Callable[[FloatArray], FloatArray]
    build_seconds: float


def build(name: str, case: Case) -> Solver:
    """Build solver ``name`` for ``case`` (raises RuntimeError where it is unavailable)."""
    started = time.perf_counter()
    if name == "ipopt":
        nlp = col._build(case.structure)
        args = {"x0": case.x0, "lbx": case.lbx, "ubx": case.ubx, "lbg": nlp.lbg, "ubg": nlp.ubg}
        return Solver(nlp.solver, args, lambda x: x, time.perf_counter() - started)
    if name == "ipopt-variant":  # the planner's _build from another copy of collocation.py
        if VARIANT.get("module") is None:
            raise RuntimeError("no --variant module given")
        nlp = VARIANT["module"]._build(case.structure)
        args = {"x0": case.x0, "lbx": case.lbx, "ubx": case.ubx, "lbg": nlp.lbg, "ubg": nlp.ubg}
        return Solver(nlp.solver, args, lambda x: x, time.perf_counter() - started)
    if name in ("ipopt-other-hessian", "ipopt-rebuilt"):
        problem = _block_nlp(case)
        options = _ipopt_options(case, name == "ipopt-other-hessian")
        function = ca.nlpsol("other", "ipopt", problem, options)
        ref = col._build(case.structure)
        args = {"x0": case.x0, "lbx": case.lbx, "ubx": case.ubx, "lbg": ref.lbg, "ubg": ref.ubg}
        return Solver(function, args, lambda x: x, time.perf_counter() - started)
    sw = stagewise(case.structure, -1.0 if name == "sqp-hpipm" else 1.0)
    lbx, ubx = _stage_bounds(case, sw)
    args = {"x0": sw.from_blocks(case.x0), "lbx": lbx, "ubx": ubx, "lbg": sw.lbg, "ubg": sw.ubg}
    if name == "ipopt-stagewise":
        options = _ipopt_options(case)
        function = ca.nlpsol("stagewise", "ipopt", sw.nlp, options)
    elif name == "fatrop":
        options = {
            "structure_detection": "auto",
            "equality": sw.equality,
            "expand": True,
            "print_time": False,
            "error_on_fail": False,
            "fatrop.print_level": 0,
            "fatrop.max_iter": FATROP_MAX_ITER,
            "fatrop.tol": STAGE_TOL,
        }
        function = ca.nlpsol("fatrop", "fatrop", sw.nlp, options)
    elif name == "sqp-hpipm":
        options = {
            "qpsol": "hpipm",
            "qpsol_options": {"error_on_fail": False, "hpipm": {"iter_max": 200}},
            "hessian_approximation": "exact",
            "convexify_strategy": "regularize",
            "max_iter": SQP_MAX_ITER,
            "tol_pr": STAGE_ACCEPTABLE_TOL,
            "tol_du": STAGE_ACCEPTABLE_TOL,
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "print_time": False,
            "error_on_fail": False,
            "expand": True,
        }
        function = ca.nlpsol("sqp_hpipm", "sqpmethod", sw.nlp, options)
    elif name == "madnlp":
        function = ca.nlpsol("madnlp", "madnlp", sw.nlp, {"expand": True, "print_time": False})
    else:
        raise ValueError(f"unknown solver {name!r}")
    return Solver(function, args, sw.to_blocks, time.perf_counter() - started)


def _block_nlp(case: Case) -> dict[str, Any]:
    """The planner's own NLP (block layout) as a problem dict, from its solver's oracle."""
    oracle = col._build(case.structure).solver.oracle()
    x = ca.MX.sym("x", oracle.size1_in(0))
    p = ca.MX.sym("p", oracle.size1_in(1))
    out = oracle(x=x, p=p)
    return {"x": x, "p": p, "f": out["f"], "g": out["g"]}


def _solve_once(solver: Solver, case: Case) -> tuple[float, dict[str, Any], dict[str, Any]]:
    """One timed solve: seconds, the result, the solver's statistics."""
    started = time.perf_counter()
    result = solver.function(p=case.params, **solver.args)
    seconds = time.perf_counter() - started
    try:
        stats = dict(solver.function.stats())
    except RuntimeError:  # sqpmethod's statistics after some QP failures
        stats = {"return_status": "stats_unavailable"}
    return seconds, result, stats


def run_case(case: Case, names: Sequence[str], repeats: int) -> list[dict[str, Any]]:
    """Build every solver of ``names`` for ``case``, then time them round-robin (the load of
    the machine moves: each repeat has every solver, so the ratios compare like with like):
    median seconds, iterations, status, the objective and the worst limit ratio (of the
    stage-wise form of the solution)."""
    form = stagewise(case.structure)
    built: dict[str, Solver] = {}
    rows: dict[str, dict[str, Any]] = {}
    for name in names:
        try:
            built[name] = build(name, case)
        except RuntimeError as error:
            rows[name] = {"status": "unavailable", "error": str(error).splitlines()[-1]}
    times: dict[str, list[float]] = {name: [] for name in built}
    last: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {}
    for _ in range(repeats):
        for name, solver in built.items():
            if name in rows:
                continue
            try:
                seconds, result, stats = _solve_once(solver, case)
            except RuntimeError as error:  # a solver's own failure, not a wrong answer
                rows[name] = {"status": "error", "error": str(error).splitlines()[-1]}
                continue
            times[name].append(seconds)
            last[name] = (result, stats)
    out = []
    for name in names:
        if name in rows:
            out.append({"case": case.name, "solver": name, **rows[name]})
            continue
        result, stats = last[name]
        blocks = built[name].to_blocks(np.asarray(result["x"]).ravel())
        wv = form.from_blocks(blocks)
        out.append(
            {
                "case": case.name,
                "solver": name,
                "seconds": statistics.median(times[name]),
                "build_seconds": built[name].build_seconds,
                "iterations": int(stats.get("iter_count", -1)),
                "status": str(stats.get("return_status", "unknown")),
                "success": bool(stats.get("success", False)),
                "objective": float(result["f"]),
                "worst_ratio": float(form.limit_ratio(wv, case.params)),
            }
        )
    return out


def measure(
    solvers: Sequence[str] = SOLVERS,
    quick: bool = False,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Every solver on every case; the ratios and objective differences against ``ipopt``."""
    repeats = QUICK_REPEATS if quick else REPEATS
    names = ["ipopt", *(name for name in solvers if name != "ipopt")]
    rows: list[dict[str, Any]] = []
    for case in cases(quick):
        found = run_case(case, names, repeats)
        reference = found[0]
        for row in found:
            if "seconds" in row and "seconds" in reference:
                row["speedup"] = reference["seconds"] / row["seconds"]
                row["objective_rel_diff"] = abs(row["objective"] - reference["objective"]) / abs(
                    reference["objective"]
                )
            log(_line(row))
        rows.extend(found)
    return {
        "repeats": repeats,
        "casadi": ca.CasadiMeta.version(),
        "rows": rows,
        "verdict": verdict(rows),
    }


def _line(row: dict[str, Any]) -> str:
    if "seconds" not in row:
        return f"{row['case']:<40} {row['solver']:<20} {row['status']}"
    return (
        f"{row['case']:<40} {row['solver']:<20} {row['seconds']:8.3f} s "
        f"x{row.get('speedup', float('nan')):5.2f} {row['iterations']:4d} it "
        f"{row['status']:<28} f={row['objective']:.9g} "
        f"rel={row.get('objective_rel_diff', float('nan')):.1e} ratio={row['worst_ratio']:.7f}"
    )


def verdict(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Which solver, if any, is ROBUST_SPEEDUP faster than Ipopt on (a) and (b) and robust
    (solved every problem to Ipopt's optimum, within SAME_OPTIMUM)."""
    names = sorted({r["solver"] for r in rows if r["solver"] != "ipopt"})
    out: dict[str, Any] = {}
    for name in names:
        mine = [r for r in rows if r["solver"] == name]
        solved = [r.get("success", False) for r in mine]
        same = [r.get("objective_rel_diff", np.inf) <= SAME_OPTIMUM for r in mine]
        speed = {r["case"][0]: r.get("speedup", 0.0) for r in mine if r["case"][0] in "ab"}
        out[name] = {
            "robust": bool(mine) and all(solved) and all(same),
            "solved": int(sum(solved)),
            "same_optimum": int(sum(same)),
            "problems": len(mine),
            "speedup_a": speed.get("a", 0.0),
            "speedup_b": speed.get("b", 0.0),
        }
        out[name]["replaces_ipopt"] = (
            out[name]["robust"] and min(speed.values(), default=0.0) >= ROBUST_SPEEDUP
        )
    return out


def render_markdown(results: dict[str, Any]) -> str:
    """The table of ``measure``'s rows, one line per problem and solver."""
    lines = [
        "| problem | solver | time [s] | vs ipopt | iterations | status | objective | "
        "rel. diff | worst ratio |",
        "| --- | --- | ---: | ---: | ---: | --- | ---: | ---: | ---: |",
    ]
    for row in results["rows"]:
        if "seconds" not in row:
            lines.append(
                f"| {row['case']} | {row['solver']} | - | - | - | {row['status']} | - | - | - |"
            )
            continue
        lines.append(
            f"| {row['case']} | {row['solver']} | {row['seconds']:.3f} | "
            f"{row.get('speedup', float('nan')):.2f}x | {row['iterations']} | {row['status']} | "
            f"{row['objective']:.9g} | {row.get('objective_rel_diff', float('nan')):.1e} | "
            f"{row['worst_ratio']:.7f} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="directory for json and md")
    parser.add_argument("--quick", action="store_true", help="one repeat, two random problems")
    parser.add_argument("--solvers", default=",".join(SOLVERS), help="comma-separated")
    parser.add_argument(
        "--variant", type=Path, help="a changed copy of collocation.py, timed as ipopt-variant"
    )
    args = parser.parse_args(argv)
    if args.variant is not None:
        spec = importlib.util.spec_from_file_location("collocation_variant", args.variant)
        assert spec is not None and spec.loader is not None
        VARIANT["module"] = sys.modules[spec.name] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(VARIANT["module"])
    results = measure(tuple(args.solvers.split(",")), args.quick)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "nlp_solvers.json").write_text(json.dumps(results, indent=2) + "\n")
    table = render_markdown(results)
    (args.out / "nlp_solvers.md").write_text(table + "\n")
    print(table)
    print(json.dumps(cast(dict[str, Any], results["verdict"]), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
