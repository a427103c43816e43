"""The grid near a moving start: fine enough that the start's path speed is a speed it takes.

TOPP-RA's discretisation (``planner.planners.reachability``) holds u constant over an interval
and imposes every limit at both of its ends, so its controllable sets are inside the exact ones,
by an amount of the order of the interval: on a 0.02 rad grid the fastest speed a path can be
entered at comes out 1-10% below its limit (that limit is what the grid converges to). A plan
from rest starts inside its sets anyway and only gets a little slower. A plan from a moving
start must take the speed it is given: a robot that was moving within the limits, on a path
that can carry it on, is at a speed near its braking boundary, which the coarse grid cuts off.

So where the start's squared speed is outside the first set, the intervals that matter are made
finer: those from the start up to where the hardest braking the limits allow from that speed
meets the controllable sets, or stops meeting the limits (``braking_reach``). They are halved
until the first set takes the start START_AIM inside its boundary (room for the limits' later
tightening between gridpoints), at most START_REFINEMENTS times, and no more once the gains of
the last halvings say the rest cannot get there (``_out_of_reach``). The result is a
``StartRefinement`` (a stretch [0, reach] and its largest interval) of each grid the plan
solves (``refined_grid``). A start still outside the finest
sets is one the path cannot take (the planner says so, with the largest speed it can).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.jit import compiled
from planner.path import PathPiece
from planner.planners.path_problem import GRID_STEP, grid_data, subdivided, uniform_grid
from planner.planners.reachability import controllable_sets, u_bound_rows
from planner.problem import PlanProblem

__all__ = ["START_AIM", "StartRefinement", "refined_grid", "start_refinement"]

FloatArray = NDArray[np.float64]

START_REFINEMENTS = 8  # halvings of the intervals near the start at the most (step / 256)
# [-] relative: the start's squared speed is refined to lie this far inside the first set, room
# for the limits' tightening for their rise between gridpoints (1e-5 to 1e-4)
START_AIM = 1e-3
# the search stops early where STALL_ROUNDS halvings in a row gained less each time and the
# start lies more than STALL_FACTOR times the last gain beyond the first set (``_out_of_reach``:
# a first-order convergence has about the last gain left; 4 allows a rate up to 0.8 a round)
STALL_ROUNDS = 2
STALL_FACTOR = 4.0
# ... and it stops where the intervals near the start would number more than this: a start the
# first set takes only at a finer grid than that is one the path does not take. (Measured on a
# loop's re-plan, 2026-12-21: a start 0.04% inside the first set, short of START_AIM, whose set
# shrank with each halving; 8 halvings a grid, from the coarser grid's, reached 264,000 points
# and 24 s, past a 1 s time_limit; now it stops after STALL_ROUNDS that gained nothing.)
MAX_START_INTERVALS = 16384


@dataclass(frozen=True)
class StartRefinement:
    """The first piece's grid from its start to ``reach`` [rad] has intervals of at most
    ``step`` [rad] (a step of inf, or a reach of 0: no refinement)."""

    reach: float = 0.0
    step: float = math.inf


def refined_grid(piece: PathPiece, step: float, refinement: StartRefinement) -> FloatArray:
    """``uniform_grid(piece, step)`` with each of its intervals up to the first gridpoint at or
    after ``refinement.reach`` cut into equal intervals of at most ``refinement.step``: the same
    gridpoints (every waypoint among them) and more near the start."""
    grid = uniform_grid(piece, step)
    if refinement.reach <= 0.0 or refinement.step >= step:
        return grid
    last = min(int(np.searchsorted(grid, refinement.reach * (1.0 - 1e-12))), len(grid) - 1)
    lengths = np.diff(grid[: last + 1])
    counts = np.maximum(1, np.ceil(lengths / refinement.step * (1.0 - 1e-12)).astype(int))
    return np.concatenate([subdivided(grid[: last + 1], counts)[:-1], grid[last:]])


def start_refinement(
    problem: PlanProblem, step: float = GRID_STEP, first: StartRefinement = StartRefinement()
) -> StartRefinement:
    """The refinement near ``problem``'s start that the sets of its first piece's grid of
    ``step`` [rad] need to take the start's speed (module docstring); none for a start at rest.
    Each grid needs its own: a coarse grid can miss a narrow bend between its gridpoints and
    take a start that a finer one cuts off. The search begins at ``first``, the refinement a
    coarser grid of the same plan needed (what the finer grid most likely needs too: one round
    then checks it); the result is at least as fine as ``first``."""
    x0, x1 = problem.boundary_speeds()[0]
    if x0 == 0.0:
        return StartRefinement()
    piece, apath = problem.geometry.pieces[0], problem.actuator_paths()[0]
    aim = x0 * (1.0 + START_AIM)
    refinement = first
    highs: list[float] = []  # the first set's upper bound [rad^2/s^2] after each round
    for round_ in range(START_REFINEMENTS + 1):
        problem.deadline.check("toppra's grid near the start")
        grid = refined_grid(piece, step, refinement)
        data = grid_data(apath, grid)
        rows = u_bound_rows(data, problem.limits)
        sets = controllable_sets(data, problem.limits, x1, rows)
        if sets is None or aim <= sets[0, 1] or round_ == START_REFINEMENTS:
            return refinement
        highs.append(float(sets[0, 1]))
        if _out_of_reach(highs, aim):
            return refinement
        j = _braking_reach(2.0 * np.diff(grid), *rows, sets[:, 1], aim)
        head = float(np.diff(grid[: j + 1]).max())
        finer = StartRefinement(
            max(refinement.reach, float(grid[j])), 0.5 * min(refinement.step, head)
        )
        if finer.reach > MAX_START_INTERVALS * finer.step:
            return refinement
        refinement = finer
    return refinement


def _out_of_reach(highs: list[float], aim: float) -> bool:
    """Whether the halvings converge below ``aim``: the first set grows with each by about
    half the last gain (TOPP-RA's sets are first order in the interval), so all further
    halvings together add about the last gain; beyond STALL_FACTOR times it, after
    STALL_ROUNDS rounds that each gained less than the one before, the start is out of reach;
    so it is after STALL_ROUNDS rounds that gained nothing (a set that stays, or shrinks as the
    grid resolves what bounds it)."""
    if len(highs) < STALL_ROUNDS + 1:
        return False
    gains = np.diff(highs[-(STALL_ROUNDS + 1) :])
    if np.all(gains <= 0.0):  # the last halvings did not widen the first set at all
        return True
    shrinking = bool(np.all(gains >= 0.0) and np.all(gains[1:] <= gains[:-1]))
    return shrinking and aim - highs[-1] > STALL_FACTOR * gains[-1]


@compiled
def _braking_reach(
    two_delta: FloatArray,
    lo_p: FloatArray,
    q: FloatArray,
    up_p: FloatArray,
    k_hi: FloatArray,
    x0: float,
) -> int:
    """The first gridpoint where the hardest braking from x0 that the rows allow is inside the
    controllable set (x <= ``k_hi``), or the last one it reaches within the limits. ``two_delta``
    (N,) = 2 delta_i; ``lo_p``, ``q``, ``up_p`` (N, R): ``reachability.u_bound_rows``."""
    x = x0
    for i in range(len(two_delta)):
        u_lo, u_hi = -math.inf, math.inf
        for r in range(lo_p.shape[1]):
            u_hi = min(u_hi, up_p[i, r] - q[i, r] * x)
            u_lo = max(u_lo, lo_p[i, r] - q[i, r] * x)
        if u_hi < u_lo:
            return max(i, 1)
        x = max(x + two_delta[i] * u_lo, 0.0)
        if x <= k_hi[i + 1]:
            return i + 1
    return len(two_delta)
