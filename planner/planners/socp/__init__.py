"""``socp``: the path problem in the convex form of Verscheure et al. (2009), solved by Clarabel.

Variables per path piece on a grid of N + 1 points: ``b_i = s_dot^2`` (N + 1), ``a_i = s_ddot``
(N, constant on each interval), ``c_i <= sqrt(b_i)`` (second-order cone ``c_i^2 <= b_i``),
``d_i >= 1 / (c_i + c_{i+1})`` (cone), so that ``sum 2 (s_{i+1} - s_i) d_i`` bounds the duration
from above and is tight at the optimum. Limits are linear in (a, b) and imposed at both ends of
each interval with the interval's a, exactly as the ``toppra`` planner does, so on the same grid
the two must find the same time: that agreement is our optimality certificate. Limit rows with
room to spare at toppra's solution are left out and checked after (``solve``).

Objectives:
- ``time``: minimise the duration.
- ``time_effort``: duration plus ``effort_weight`` [1/(N^2 m^2)] times the integral of |tau|^2 dt,
  with ``e_i >= |tau_mid|^2 / c_mid`` on each interval (rotated cone), tau_mid and c_mid being
  the interval's mean torque and mean sqrt(b).
- ``peak_torque``: for a given ``duration``, minimise ``p`` with ``|tau_i| <= p torque_i`` (the
  largest torque relative to its limit, so the plain largest |tau| when both limits are equal).
  The duration bound is convex only as "at most": the timing found is rescaled uniformly to
  take exactly the duration (a slow-down where gravity alone sets the peak and the solver
  returned a faster timing, or a speed-up of the order of the solver's tolerance).

The modules, one concern each:

- ``program``: the columns of each piece and its rows other than the limits (kinematics,
  boundary speeds, cones), in Clarabel's sparse form;
- ``limit_rows``: the torque, acceleration and velocity rows, each with the size of its limit;
- ``solve``: ``solve_socp``, the program assembled, its limit rows screened, Clarabel's attempts;
- ``plan``: ``plan_socp``, the entry point, with its certificate and its fallback.
"""

from planner.planners.socp.plan import plan_socp
from planner.planners.socp.solve import solve_socp

__all__ = ["plan_socp", "solve_socp"]
