"""The collocation NLP solved by Ipopt, and tightened until its motion verifies.

``_solve`` is one Ipopt solve of a built NLP (``nlp._build``): its solution vector, statistics
and multipliers, or the error its return status means (``STATUS_ERRORS``). ``_solve_verified``
starts from the guide (``guess``), checks the motion densely and, where a limit is still
exceeded between the check points, tightens it and solves again warm, from the previous
primal-dual point (``planner.tightening.solve_verified``).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.deadline import Deadline
from planner.errors import Infeasible, PlannerError, SolverFailed, SolverTimeout, Unreachable
from planner.planners.collocation.guess import _initial_guess
from planner.planners.collocation.motion import CollocationMotion, _polynomial
from planner.planners.collocation.nlp import _build, _exact_solver, _Nlp
from planner.planners.collocation.options import IPOPT_MAX_ITER, LBFGS_FROM_OPTIMUM_MAX_ITER
from planner.planners.collocation.structure import (
    _Layout,
    _Structure,
    _structure,
    bounds_and_parameters,
)
from planner.planners.collocation.warm import warm_point, warm_start_of
from planner.problem import PlanProblem
from planner.tightening import solve_verified
from planner.trajectory import Limits, Trajectory

__all__ = ["STATUS_ERRORS", "SUCCESS"]

FloatArray = NDArray[np.float64]

# Ipopt's return statuses, by what they mean for the plan: a solution, or the error raised
SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
STATUS_ERRORS: dict[str, type[PlannerError]] = {
    "User_Requested_Stop": SolverTimeout,  # the deadline (options.DeadlineStop)
    "Maximum_WallTime_Exceeded": SolverTimeout,
    "Maximum_CpuTime_Exceeded": SolverTimeout,
    "Maximum_Iterations_Exceeded": SolverFailed,  # IPOPT_MAX_ITER: the same on every machine
    "Infeasible_Problem_Detected": Infeasible,
}


def _solve(
    problem: PlanProblem,
    structure: _Structure,
    limits: Limits,
    duration: float | None,
    x0: FloatArray,
    deadline: Deadline,
    multipliers: tuple[FloatArray, FloatArray] | None = None,
    from_optimum: bool = False,
) -> tuple[FloatArray, dict[str, object], tuple[FloatArray, FloatArray]]:
    """One Ipopt solve from ``x0`` (and, warm, the previous solve's ``multipliers`` of the
    bounds and constraints), stopped at ``deadline``: the solution, its statistics and its
    multipliers. Minimum time from a guide takes the L-BFGS Hessian, and one that has not
    converged after LBFGS_MAX_ITER goes on with the exact Hessian from its last iterate (the
    rescue); ``from_optimum`` (a re-plan's first solve, from the previous optimum, with no
    multipliers) the exact Hessian from the start (``nlp._exact_solver``), where the point
    functions are compiled (``native``: in CasADi's virtual machine its Hessian costs 10 times
    as much, and L-BFGS is faster at the median); one that has not converged within
    EXACT_FROM_OPTIMUM_MAX_ITER, or failed otherwise but for the deadline, is made again from
    the optimum with L-BFGS, rescued past LBFGS_FROM_OPTIMUM_MAX_ITER (the statistics'
    ``exact_hessian_from_optimum`` says whether the exact Hessian's solve was kept,
    ``exact_hessian_rescue`` whether the rescue ran)."""
    deadline.check("collocation planner")
    lbx, ubx, params = bounds_and_parameters(problem, structure, limits, duration)
    bounds = {"p": params, "lbx": lbx, "ubx": ubx}
    started = time.perf_counter()
    exact = from_optimum and structure.objective == "time" and _build(structure).compiled
    nlp = _exact_solver(structure, False) if exact else _build(structure, multipliers is not None)
    result, status, iterations = _run(nlp, x0, multipliers, bounds, deadline)
    timed_out = STATUS_ERRORS.get(status) is SolverTimeout
    left_the_optimum = exact and status not in SUCCESS and not timed_out
    if left_the_optimum:  # its first steps left the optimum: again from it, with L-BFGS
        cap = LBFGS_FROM_OPTIMUM_MAX_ITER
        result, status, more = _run(_build(structure), x0, None, bounds, deadline, cap)
        iterations += more
    stalled = status == "Maximum_Iterations_Exceeded"
    rescued = stalled and structure.objective == "time"
    if rescued:  # L-BFGS learnt a poor curvature: on with the exact Hessian, from its iterate
        last = (np.asarray(result["lam_x"]).ravel(), np.asarray(result["lam_g"]).ravel())
        x_last = np.asarray(result["x"]).ravel()
        result, status, more = _run(_exact_solver(structure, True), x_last, last, bounds, deadline)
        iterations += more
    info: dict[str, object] = {
        "iterations": iterations,
        "solver_status": status,
        "objective_value": float(result["f"]),
        "ipopt_time": time.perf_counter() - started,
        "exact_hessian_rescue": rescued,
        "exact_hessian_from_optimum": exact and not left_the_optimum,
    }
    if status not in SUCCESS:
        raise _status_error(status, iterations, deadline)
    lam = (np.asarray(result["lam_x"]).ravel(), np.asarray(result["lam_g"]).ravel())
    return np.asarray(result["x"]).ravel(), info, lam


def _run(
    nlp: _Nlp,
    x0: FloatArray,
    multipliers: tuple[FloatArray, FloatArray] | None,
    bounds: dict[str, FloatArray],
    deadline: Deadline,
    max_iterations: float = math.inf,
) -> tuple[dict[str, Any], str, int]:
    """One call of ``nlp``'s solver from ``x0`` (and ``multipliers``), stopped at ``deadline``
    or after ``max_iterations`` (then reported as Ipopt's own Maximum_Iterations_Exceeded):
    its result, its return status and its iterations."""
    start = {} if multipliers is None else {"lam_x0": multipliers[0], "lam_g0": multipliers[1]}
    nlp.stop.start(deadline.start + deadline.seconds, max_iterations)
    result = nlp.solver(x0=x0, lbg=nlp.lbg, ubg=nlp.ubg, **bounds, **start)
    stats = nlp.solver.stats()
    status = str(stats.get("return_status", "unknown"))
    if status == "User_Requested_Stop" and nlp.stop.capped:
        status = "Maximum_Iterations_Exceeded"
    return result, status, int(stats.get("iter_count", 0))


def _status_error(status: str, iterations: int, deadline: Deadline) -> PlannerError:
    """The error of Ipopt's return ``status`` after ``iterations`` (``STATUS_ERRORS``)."""
    kind = STATUS_ERRORS.get(status, SolverFailed)
    if kind is SolverTimeout:
        return SolverTimeout(
            f"collocation: Ipopt stopped at the plan's time budget of {deadline.seconds:g} s "
            f"({status}, after {iterations} iterations)",
            field="time_limit",
        )
    if kind is Infeasible:
        return Infeasible(
            f"collocation: Ipopt found the problem locally infeasible ({status})", field="limits"
        )
    if status == "Maximum_Iterations_Exceeded":
        return SolverFailed(
            f"collocation: Ipopt did not converge in {IPOPT_MAX_ITER} iterations ({status})",
            field="method",
        )
    return SolverFailed(f"collocation: Ipopt ended with {status}", field="method")


def _motion(
    problem: PlanProblem, layout: _Layout, per_segment: int, x: FloatArray
) -> CollocationMotion:
    """The motion of the solution ``x`` (size,): knots at the cumulated interval lengths, each
    segment's T split into ``per_segment`` equal intervals."""
    v = layout.unpack(x)
    h = np.repeat(v["T"] / per_segment, per_segment)[:, None]
    a0, a1 = _polynomial(v["u"][:-1], v["u"][1:], h)
    return CollocationMotion(
        times=np.concatenate([[0.0], np.cumsum(h[:, 0])]),
        phi=v["phi"],
        dphi=v["dphi"],
        a0=a0,
        a1=a1,
        model=problem.model,
        mech=problem.mech,
        mode=problem.mode,
        gravity=problem.gravity,
    )


def _solve_verified(
    problem: PlanProblem,
    guide: Trajectory,
    objective: str,
    duration: float | None,
    per_segment: int | None,
    deadline: Deadline,
) -> Trajectory:
    """Collocation for ``objective`` from ``guide`` (the toppra motion, or under a jerk limit
    the ruckig chain), or from ``problem.warm_start`` where it fits (``warm``), tightened
    until it verifies.

    Each re-solve starts from the previous solution and its multipliers. A motion that leaves
    the workspace is the optimiser's, not the caller's input's: it raises SolverFailed (which
    the entry point answers with a fallback), not Unreachable.
    """
    structure = _structure(problem, objective, per_segment)
    layout = _build(structure).layout
    warm = warm_point(problem, structure)
    initial_point = "guide" if warm is None else "warm_start"
    x0, factors = (
        (_initial_guess(guide, structure, duration, problem), None) if warm is None else warm
    )
    last: dict[str, Any] = {"x": x0, "lam": None, "iterations": 0, "ipopt_time": 0.0}
    last["exact"] = False  # whether the first solve from the optimum took the exact Hessian

    def solve(limits: Limits) -> Trajectory:
        first_from_optimum = warm is not None and last["lam"] is None
        x, info, lam = _solve(
            problem,
            structure,
            limits,
            duration,
            last["x"],
            deadline,
            last["lam"],
            first_from_optimum,
        )
        if first_from_optimum:
            last["exact"] = info["exact_hessian_from_optimum"]
        last.update(
            x=x,
            lam=lam,
            iterations=last["iterations"] + info["iterations"],
            ipopt_time=last["ipopt_time"] + info["ipopt_time"],
        )
        info.update(
            gridpoints=structure.intervals + 1,
            intervals_per_segment=structure.per_segment,
            total_iterations=last["iterations"],  # of every solve of the tightening
            total_ipopt_time=last["ipopt_time"],
            initial_point=initial_point,  # of the first solve (planner.warm_start)
            exact_hessian_from_optimum=last["exact"],  # the first solve's
        )
        return Trajectory(
            motion=_motion(problem, layout, structure.per_segment, x),
            method="collocation",
            objective=objective,
            model=problem.model,
            waypoint_times=np.concatenate([[0.0], np.cumsum(layout.unpack(x)["T"])]),
            mech=problem.mech,
            mode=problem.mode,
            gravity=problem.gravity,
            drive=problem.drive,
            payload=problem.payload,
            stats=info,
        )

    try:
        verified = solve_verified(problem, solve, "collocation", factors)
    except Unreachable as error:  # the optimiser's motion, not the user's input, left it
        raise SolverFailed(
            f"collocation: the optimised motion left the workspace: {error.message}",
            field="method",
        ) from error
    return replace(verified, warm_start=warm_start_of(problem, structure, last["x"], verified))
