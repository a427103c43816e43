"""The planning problem every method solves: waypoints, limits, model, objective, budget."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from planner.errors import InvalidInput, SolverFailed, SolverTimeout
from planner.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.path import ActuatorPath, Path
from planner.trajectory import LIMIT_TOLERANCE, Limits, Trajectory

__all__ = ["Deadline", "PlanProblem", "validate_objective"]


@dataclass(frozen=True)
class PlanProblem:
    """Everything that defines a plan, in SI units.

    ``start_speed``/``end_speed``: path speed |d phi/dt| [rad/s] at the first and last waypoint
    (interior waypoints of a linear path are always passed at rest). ``duration`` [s] is required
    by ``peak_torque`` and optional otherwise. ``time_limit`` [s] bounds the whole solve.
    """

    path: Path
    limits: Limits
    model: str = "rigid_body"
    mech: Mechanism = TABLE1
    mode: WorkingMode = DEFAULT_WORKING_MODE
    gravity: bool = True
    objective: str = "time"
    duration: float | None = None
    effort_weight: float = 0.0
    start_speed: float = 0.0
    end_speed: float = 0.0
    time_limit: float = 30.0

    def actuator_paths(self) -> list[ActuatorPath]:
        """The model's view of each path piece."""
        return [
            ActuatorPath(piece, self.mech, self.mode, self.model, self.gravity)
            for piece in self.path.pieces
        ]

    def boundary_speeds(self) -> list[tuple[float, float]]:
        """(start, end) squared path speed [rad^2/s^2] of each piece."""
        n = len(self.path.pieces)
        return [
            (self.start_speed**2 if k == 0 else 0.0, self.end_speed**2 if k == n - 1 else 0.0)
            for k in range(n)
        ]


@dataclass
class Deadline:
    """Wall-clock budget of a solve [s]; ``check`` raises SolverTimeout once it is spent."""

    seconds: float
    start: float = field(default_factory=time.perf_counter)

    def remaining(self) -> float:
        return self.seconds - (time.perf_counter() - self.start)

    def check(self, what: str) -> None:
        if self.remaining() <= 0:
            raise SolverTimeout(
                f"{what} ran out of its time budget of {self.seconds:g} s", field="time_limit"
            )


def validate_objective(problem: PlanProblem, allowed: tuple[str, ...], method: str) -> None:
    """Raise InvalidInput unless ``problem.objective`` is one of ``allowed`` for ``method``."""
    if problem.objective not in allowed:
        raise InvalidInput(
            f"method {method!r} does not support objective {problem.objective!r}: "
            f"choose one of {', '.join(allowed)}",
            field="objective",
        )


MAX_TIGHTENINGS = 8  # re-solves with tightened limits before giving up
TIGHTEN_MARGIN = 1e-4  # extra relative tightening beyond the measured excess


def solve_verified(
    problem: PlanProblem,
    solve: Callable[[Limits], Trajectory],
    method: str,
    deadline: Deadline,
) -> Trajectory:
    """Solve, verify densely, and tighten-and-resolve until every limit holds.

    A discretised method imposes its limits at gridpoints only; ``solve(limits)`` is called
    again with the limits that were exceeded between them divided by the measured ratio.

    Each round divides a violated limit by its measured ratio (times 1 + TIGHTEN_MARGIN).
    """
    limits = problem.limits
    factors = np.ones((4, 2))
    for round_ in range(MAX_TIGHTENINGS + 1):
        deadline.check(f"{method} planner")
        trajectory = solve(limits)
        check = trajectory.verify(problem.limits)
        if check.ok:
            trajectory.stats["tightenings"] = round_
            trajectory.stats["limit_scale"] = factors.tolist()
            return trajectory
        ratios = [
            check.max_torque_ratio,
            check.max_velocity_ratio,
            check.max_acceleration_ratio,
            check.max_jerk_ratio,
        ]
        for row, ratio in enumerate(ratios):
            if ratio is None:
                continue
            for i in range(2):
                if ratio[i] > 1.0 + LIMIT_TOLERANCE:
                    factors[row, i] /= ratio[i] * (1.0 + TIGHTEN_MARGIN)
        limits = problem.limits.scaled(factors)
    raise SolverFailed(
        f"{method} planner: the trajectory still exceeded a limit between gridpoints after "
        f"{MAX_TIGHTENINGS} tightenings",
        field="limits",
    )
