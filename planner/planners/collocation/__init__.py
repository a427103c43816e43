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
solved again from the previous solution (``planner.tightening.solve_verified``).

Objectives: ``effort`` (minimum integral of |tau|^2 dt in a given duration, by Simpson's rule on
each interval), ``time`` (minimum duration) and ``peak_torque`` (smallest largest |tau_i| /
torque_i in a given duration). Every waypoint is passed in order, at a free time; the motion
ends at rest and starts at rest or in the measured start state (``PlanProblem.start``: its pose,
its platform rate and, under a jerk limit, its acceleration), braking to rest first from one the
limits cannot hold. Ipopt solves it within an iteration bound, stopped only by the plan's
deadline; the initial guess is the ``toppra`` solution on the spline through the waypoints or,
under a jerk limit, the ``ruckig`` chain. The NLP is built once per structure (model and
gravity, working mode, segment and interval counts, objective, which limits, a moving start)
and cached: the waypoints, limits, duration, mechanism and start are its parameters.
``warm_up`` builds the common structures (the service's solver processes call it at start-up).

The modules, one concern each:

- ``motion``: the piecewise-cubic motion of a solution (``CollocationMotion``), evaluated exactly;
- ``structure``: what an NLP serves: its structure, decision vector and parameter vector;
- ``nlp``: the NLP's constraints and objective, its Ipopt solvers, built once per structure;
- ``options``: Ipopt's options, per objective, and the deadline's stop;
- ``guess``: the toppra guide, the ruckig chain and the initial guess sampled from either;
- ``solve``: one Ipopt solve, and the solves tightened until the motion verifies;
- ``fallback``: the verified toppra or ruckig motion a failed solve is answered with, labelled;
- ``braking``: the braking to rest first, from a start the limits cannot hold;
- ``plan``: ``plan_collocation``, the entry point;
- ``warmup``: ``warm_up``, the common structures built ahead of the first request.
"""

# The names with an underscore are the NLP's parts that benchmarks.nlp builds and solves outside
# the planner (imported by name "as" themselves: re-exported, not public).
from planner.planners.collocation.fallback import FALLBACKS, objective_value
from planner.planners.collocation.guess import _guide as _guide
from planner.planners.collocation.guess import _initial_guess as _initial_guess
from planner.planners.collocation.motion import CollocationMotion
from planner.planners.collocation.nlp import CLOSURE_MARGIN, clear_nlp_cache
from planner.planners.collocation.nlp import _build as _build
from planner.planners.collocation.options import IPOPT_MAX_ITER
from planner.planners.collocation.options import _ipopt_options as _ipopt_options
from planner.planners.collocation.plan import plan_collocation
from planner.planners.collocation.structure import (
    MIN_SEGMENT_TIME,
    bounds_and_parameters,
    parameter_count,
)
from planner.planners.collocation.structure import _Layout as _Layout
from planner.planners.collocation.structure import _Structure as _Structure
from planner.planners.collocation.structure import _structure as _structure
from planner.planners.collocation.warmup import WARM_UP_STRUCTURES, warm_up

__all__ = [
    "CLOSURE_MARGIN",
    "FALLBACKS",
    "IPOPT_MAX_ITER",
    "MIN_SEGMENT_TIME",
    "WARM_UP_STRUCTURES",
    "CollocationMotion",
    "bounds_and_parameters",
    "clear_nlp_cache",
    "objective_value",
    "parameter_count",
    "plan_collocation",
    "warm_up",
]
