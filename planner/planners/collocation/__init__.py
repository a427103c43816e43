"""``collocation``: CasADi direct collocation, with the shape between the waypoints free.

Transcription: each segment between two waypoints lasts a free time ``T_j`` and is split into
n equal intervals. The state is ``(phi, phi_dot, phi_ddot)`` at the knots and the control is the
platform jerk, constant on each interval (the "inverse dynamics with jerk as control" choice):
the platform acceleration is continuous and piecewise linear, phi is a C2 piecewise cubic, and
the state is integrated exactly, so the collocation defects vanish exactly and the trajectory
returned is exactly the one optimised (no refit, no quadrature error in the motion). Because the
acceleration cannot overshoot between knots (a piecewise-quadratic one, as in Hermite-Simpson,
rings at the switches of a bang-bang optimum and so hides torque peaks between its collocation
points) the torques converge smoothly, at the ends of the motion as inside it. The limits
(|tau|, |theta_dot|, optional |theta_ddot| and |theta_dddot|) are imposed at both ends and the
midpoint of every interval, once where two meet, with the model restated in CasADi
(``planner.model.symbolic``); one still exceeded between those points is tightened and the problem
solved again from the previous solution (``problem.solve_verified``).

Objectives: ``effort`` (minimum integral of |tau|^2 dt in a given duration, by Simpson's rule on
each interval), ``time`` (minimum duration) and ``peak_torque`` (smallest largest |tau_i| /
torque_i in a given duration). Rest to rest; every waypoint is passed in order, at a free time.
Ipopt solves it with iteration and wall-time limits; the initial guess is the ``toppra``
solution on the spline through the waypoints. The NLP is built once per structure (model,
mechanism, segment and interval counts, objective, which limits, time budget) and cached: the
waypoints, limits and duration are its parameters.

The modules, one concern each:

- ``motion``: the piecewise-cubic motion of a solution (``CollocationMotion``), evaluated exactly;
- ``nlp``: the NLP's variables, constraints and objective, built once per structure and cached;
- ``options``: Ipopt's options, per objective;
- ``guess``: the toppra guide and the initial guess sampled from it;
- ``solve``: one Ipopt solve, and the solves tightened until the motion verifies;
- ``fallback``: the verified toppra or ruckig motion a failed solve is answered with;
- ``plan``: ``plan_collocation``, the entry point.
"""

# The names with an underscore are the NLP's parts that benchmarks.nlp builds and solves outside
# the planner (imported by name "as" themselves: re-exported, not public).
from planner.planners.collocation.guess import _guide as _guide
from planner.planners.collocation.guess import _initial_guess as _initial_guess
from planner.planners.collocation.motion import CollocationMotion
from planner.planners.collocation.nlp import (
    CLOSURE_MARGIN,
    MIN_SEGMENT_TIME,
    bounds_and_parameters,
    clear_nlp_cache,
)
from planner.planners.collocation.nlp import _build as _build
from planner.planners.collocation.nlp import _Layout as _Layout
from planner.planners.collocation.nlp import _Structure as _Structure
from planner.planners.collocation.nlp import _structure as _structure
from planner.planners.collocation.options import IPOPT_BUDGET_SHARE, IPOPT_MAX_ITER
from planner.planners.collocation.options import _ipopt_options as _ipopt_options
from planner.planners.collocation.plan import plan_collocation

__all__ = [
    "CLOSURE_MARGIN",
    "IPOPT_BUDGET_SHARE",
    "IPOPT_MAX_ITER",
    "MIN_SEGMENT_TIME",
    "CollocationMotion",
    "bounds_and_parameters",
    "clear_nlp_cache",
    "plan_collocation",
]
