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

__all__ = ["IPOPT_MAX_ITER", "DeadlineStop"]

# Ipopt iterations per solve at the most: on the seeded problems of benchmarks.perf.collocation
# the first solve takes 15-70 (jerk limits included), a tightening's warm re-solve 5-35; at
# ~50 ms an iteration (jerk limits, exact Hessian) the bound is reached in 15 s, within the
# default time_limit of 30 s.
IPOPT_MAX_ITER = 300


class DeadlineStop(ca.Callback):  # type: ignore[misc]
    """Ipopt's iteration callback: stops the solve once ``time.perf_counter()`` passes
    ``until`` [s] (set per solve: ``_solve``), else lets it run. One per built NLP."""

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self.sizes = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "f": 1, "lam_p": np_}
        self.until = math.inf
        self.construct("deadline_stop", {})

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
        return [int(time.perf_counter() >= self.until)]


def _solver_options(objective: str, warm: bool, stop: DeadlineStop) -> dict[str, object]:
    """The options of the Ipopt solver for ``objective``: quiet, within IPOPT_MAX_ITER
    iterations, stopped by ``stop`` at the deadline, and the objective's own options
    (``_ipopt_options``)."""
    return {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.max_iter": IPOPT_MAX_ITER,
        "ipopt.tol": 1e-9,
        "ipopt.acceptable_tol": 1e-6,
        "error_on_fail": False,
        "expand": True,
        "iteration_callback": stop,
        **_ipopt_options(objective, warm),
    }


def _ipopt_options(objective: str, warm: bool) -> dict[str, object]:
    """Ipopt's Hessian, barrier and start options for ``objective``, chosen by measurement
    (docs/nlp_solvers.md).

    Minimum time: a limited-memory (L-BFGS) Hessian and the adaptive barrier update. The exact
    Hessian of the torques (inverse kinematics and dynamics at every check point) costs more
    than all else of an iteration; without it the 4-waypoint minimum-time problem of
    docs/benchmarks.md takes 24 iterations and no Hessian instead of 39 with one, and the seven
    problems measured (the paper's eq. 29, four and three waypoints) 0.5-0.8 s instead of
    0.8-1.2 s each, the same optimum to 2e-6. Effort and peak torque: the exact Hessian (9 and
    14 iterations on eq. 29 and eq. 30 against 28 and 26 with L-BFGS, twice as fast). Warm (the
    re-solve after a tightening, ``solve_verified``): from the previous primal-dual point, with
    small pushes of the bounds, the multipliers and the slacks, so the few changed constraints
    are repaired in a few iterations, not solved anew.
    """
    options: dict[str, object] = {}
    if objective == "time":
        options.update(
            {"ipopt.hessian_approximation": "limited-memory", "ipopt.mu_strategy": "adaptive"}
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
