"""Ipopt's options for the collocation NLP: its iteration and time limits, its tolerances, and
the Hessian, barrier and warm-start options of each objective, chosen by measurement."""

from __future__ import annotations

__all__ = ["IPOPT_BUDGET_SHARE", "IPOPT_MAX_ITER"]

IPOPT_MAX_ITER = 3000
IPOPT_BUDGET_SHARE = 0.7  # of the time budget Ipopt may use (each solve); the rest: the fallback


def _solver_options(objective: str, time_limit: float, warm: bool) -> dict[str, object]:
    """The options of the Ipopt solver for ``objective``: quiet, within IPOPT_MAX_ITER iterations
    and IPOPT_BUDGET_SHARE of ``time_limit`` [s] each solve, and the objective's own options
    (``_ipopt_options``)."""
    return {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.max_iter": IPOPT_MAX_ITER,
        "ipopt.max_wall_time": IPOPT_BUDGET_SHARE * time_limit,
        "ipopt.tol": 1e-9,
        "ipopt.acceptable_tol": 1e-6,
        "error_on_fail": False,
        "expand": True,
        **_ipopt_options(objective, warm),
    }


def _ipopt_options(objective: str, warm: bool) -> dict[str, object]:
    """Ipopt's Hessian, barrier and start options for ``objective``, chosen by measurement.

    Minimum time: a limited-memory (L-BFGS) Hessian and the adaptive barrier update. The exact
    Hessian of the torques (inverse kinematics and dynamics at every check point) costs more
    than all else of an iteration; without it the 4-waypoint minimum-time problem of
    docs/benchmarks.md takes 24 iterations and no Hessian instead of 39 with one, and the seven
    problems measured (the paper's eq. 29, four and three waypoints) 0.5-0.8 s instead of
    0.8-1.2 s each, the same optimum to 2e-6. Effort and peak torque: the exact Hessian (9 and
    14 iterations on eq. 29 and eq. 30 against 28 and 26 with L-BFGS, twice as fast). Warm (the
    re-solve after a tightening, ``solve_verified``): from the previous primal-dual point, with
    small bound pushes, so the few changed constraints are repaired in a few iterations, not
    solved anew.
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
                "ipopt.warm_start_mult_bound_push": 1e-9,
                "ipopt.mu_init": 1e-6,
            }
        )
    return options
