"""Ipopt's options for the collocation NLP, and the wall-clock stop that is not one of them.

Ipopt is bounded by iterations (IPOPT_MAX_ITER, the same for every problem), so the same request
on an idle machine always ends the same way. The wall-clock budget is the plan's deadline,
checked after every iteration by ``DeadlineStop`` (Ipopt's ``iteration_callback``): set before
each solve, it is no option of the NLP and keys no cache; when it stops Ipopt
(``User_Requested_Stop``) the solve raises SolverTimeout, so running out of time never changes
an answer, it only turns it into the timeout.
"""

from __future__ import annotations

import math
import time
from typing import Any

import casadi as ca

__all__ = [
    "EXACT_FROM_OPTIMUM_MAX_ITER",
    "IPOPT_MAX_ITER",
    "LBFGS_FROM_OPTIMUM_MAX_ITER",
    "LBFGS_MAX_ITER",
    "DeadlineStop",
]

# Ipopt iterations per solve at the most, with the exact Hessian (effort, peak torque): on the
# 100 seeded problems of benchmarks.perf.collocation a plan takes 7-72 over all its solves
# (jerk limits included); at ~40 ms an iteration (jerk limits) the bound is reached in 12 s,
# within the default time_limit of 30 s, and it is the same bound on every machine.
IPOPT_MAX_ITER = 300
# ... with the L-BFGS Hessian (minimum time): 20-70 a solve there, but now and then hundreds (a
# jerk-limited problem: 285), where the curvature it learns is poor; past this many the solve
# goes on from its last iterate with the exact Hessian (``nlp._exact_solver``): 22 more there
LBFGS_MAX_ITER = 80
# ... with the exact Hessian from a previous plan's optimum (a re-plan's first solve,
# ``nlp._exact_solver``): 14-33 on 95% of 381 re-plans of benchmarks.replan's collocation loop,
# but now and then 60-176, where its first steps leave the optimum (the durations collapsed,
# then restored); past this many the solve is made again from the optimum with L-BFGS
EXACT_FROM_OPTIMUM_MAX_ITER = 40
# ... and L-BFGS's solve from that optimum then, which converges in 15-35 or wanders (70-106:
# measured on 77 re-plans of the loop, 2026-12-21, where it was a re-plan's first solve): past
# this many it goes on with the exact Hessian from its last iterate, as one past LBFGS_MAX_ITER
LBFGS_FROM_OPTIMUM_MAX_ITER = 40


class DeadlineStop(ca.Callback):
    """Ipopt's iteration callback: stops the solve once ``time.perf_counter()`` passes
    ``until`` [s], or after ``max_iterations`` iterations (both set per solve: ``solve._run``;
    ``capped`` then says the second stopped it), else lets it run. One per built NLP."""

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self.sizes = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "f": 1, "lam_p": np_}
        self.until = math.inf
        self.max_iterations: float = math.inf
        self.calls = 0  # this solve's: Ipopt calls it at iteration 0, 1, ...
        self.capped = False
        self.construct("deadline_stop", {})

    def start(self, until: float, max_iterations: float) -> None:
        """Arm it for the next solve: stop at ``until`` [s] or after ``max_iterations``."""
        self.until, self.max_iterations = until, max_iterations
        self.calls, self.capped = 0, False

    def get_n_in(self) -> int:
        return int(ca.nlpsol_n_out())

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return str(ca.nlpsol_out(i))

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.sizes.get(ca.nlpsol_out(i), 0), 1)

    def eval(self, arg: Any) -> list[int]:
        self.calls += 1
        self.capped = self.calls > self.max_iterations
        return [int(self.capped or time.perf_counter() >= self.until)]


def _solver_options(
    objective: str, warm: bool, stop: DeadlineStop, exact_hessian: bool = False
) -> dict[str, object]:
    """The options of the Ipopt solver for ``objective``: quiet, within IPOPT_MAX_ITER
    iterations (LBFGS_MAX_ITER with the L-BFGS Hessian), stopped by ``stop`` at the deadline,
    and the objective's own options (``_ipopt_options``). ``exact_hessian``: minimum time's
    exact-Hessian solvers (``nlp._exact_solver``): warm, the rescue that goes on from an
    L-BFGS solve's last primal-dual point (the monotone barrier); cold, a re-plan's first solve
    from the previous optimum (the adaptive barrier, as the L-BFGS solve's), within
    EXACT_FROM_OPTIMUM_MAX_ITER iterations."""
    options: dict[str, object] = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.max_iter": IPOPT_MAX_ITER,
        "ipopt.tol": 1e-9,
        "ipopt.acceptable_tol": 1e-6,
        "error_on_fail": False,
        # the solution's f, g and multipliers as Ipopt ends with them, not evaluated again by
        # CasADi: no ``nlp_grad`` (the oracle's gradient) is built, so its point functions can
        # be compiled (``derivatives.chain_rule_nlp``); the plans the same to the last bit
        **dict.fromkeys(("calc_lam_p", "calc_lam_x", "calc_f", "calc_g"), False),
        "no_nlp_grad": True,
        "expand": True,
        "iteration_callback": stop,
        **_ipopt_options(objective, warm),
    }
    if exact_hessian:
        options.pop("ipopt.hessian_approximation", None)
        options.pop("ipopt.limited_memory_aug_solver", None)
        if warm:
            options["ipopt.mu_strategy"] = "monotone"
        else:
            options["ipopt.max_iter"] = EXACT_FROM_OPTIMUM_MAX_ITER
    elif options.get("ipopt.hessian_approximation") == "limited-memory":
        options["ipopt.max_iter"] = LBFGS_MAX_ITER
    return options


def _ipopt_options(objective: str, warm: bool) -> dict[str, object]:
    """Ipopt's Hessian, barrier and start options for ``objective``, chosen by measurement
    (docs/nlp_solvers.md).

    Every objective: MUMPS without its scaling and the steps without their residuals (the
    same iterations, each cheaper). Minimum time: a limited-memory (L-BFGS) Hessian, solved in
    the extended system (its update's columns factorised with the rest: 1.25-1.29x on seeded
    4-waypoint problems, the same iterations), the adaptive barrier update, and the
    guide taken as it is (Ipopt's warm-start initialisation with zero multipliers: 378 against
    403 iterations on 8 seeded 4-waypoint problems; for peak torque it doubled them, so there
    it is not used). The exact Hessian of the torques (inverse kinematics and dynamics at every
    check point) costs more than all else of an iteration from a guide; past LBFGS_MAX_ITER it
    takes over (``exact_hessian``), and it makes a re-plan's first solve from the previous
    optimum (``planner.warm_start``), where it takes 38% fewer iterations (docs/planners.md,
    "Re-planning from the last optimum"). Effort and peak torque: the exact Hessian (9 and 14
    iterations on eq. 29 and eq. 30 against 28 and 26 with L-BFGS, twice as fast). Warm (the
    re-solve after a tightening, ``solve_verified``): from the previous primal-dual point, with
    small pushes of the bounds, the multipliers and the slacks (1e-9: 130 against 164 re-solve
    iterations on 8 seeded 4-waypoint minimum-time problems with the bounds' and multipliers'
    alone), so the few changed constraints are repaired in a few iterations, not solved anew.
    The numbers: docs/nlp_solvers.md.
    """
    options: dict[str, object] = {
        # MUMPS without its own scaling (the rows are already divided by their limits) and
        # the steps taken without their residuals checked: the same iterations, 1.03-1.09x
        # (exact Hessian) and, with the extended system below, 1.2-1.3x faster iterations
        "ipopt.mumps_permuting_scaling": 0,
        "ipopt.mumps_scaling": 0,
        "ipopt.fast_step_computation": "yes",
    }
    if objective == "time":
        options.update(
            {
                "ipopt.hessian_approximation": "limited-memory",
                # the L-BFGS update's columns in the factorised system, not by the
                # Sherman-Morrison formula: one back-solve a step instead of 2 x history + 1
                "ipopt.limited_memory_aug_solver": "extended",
                "ipopt.mu_strategy": "adaptive",
                # the guide as it is (pushed 1e-3 into its bounds, not 1e-2), multipliers 0
                "ipopt.warm_start_init_point": "yes",
            }
        )
    if warm:
        options.update(
            {
                "ipopt.warm_start_init_point": "yes",
                "ipopt.warm_start_bound_push": 1e-9,
                "ipopt.warm_start_bound_frac": 1e-9,
                "ipopt.warm_start_slack_bound_push": 1e-9,
                "ipopt.warm_start_slack_bound_frac": 1e-9,
                "ipopt.warm_start_mult_bound_push": 1e-9,
                "ipopt.mu_init": 1e-6,
            }
        )
    return options
