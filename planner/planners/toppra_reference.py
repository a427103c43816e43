"""The ``toppra`` planner's problem in the ``toppra`` package's own terms: the reference.

``plan_toppra`` solves TOPP-RA's passes itself (``planner.planners.reachability``); this is the
same discretised problem for toppra's ``TOPPRA`` algorithm (seidel solver): the tests hold our
controllable sets and timings to it, and ``benchmarks.perf.targets`` times its bare core as the
floor every speed figure is a ratio to.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from numpy.typing import NDArray
from toppra.constraint import DiscretizationType, LinearConstraint
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate
from toppra.interpolator import AbstractGeometricPath

from planner.path import ActuatorPath
from planner.planners.path_problem import GridData, grid_data
from planner.trajectory import Limits

__all__ = ["SpmPathConstraint", "ToppraActuatorPath"]

FloatArray = NDArray[np.float64]

logging.getLogger("toppra").setLevel(logging.ERROR)


class ToppraActuatorPath(AbstractGeometricPath):  # type: ignore[misc]
    """toppra's view of a path piece: theta(s) and its s-derivatives, vectorised."""

    def __init__(self, actuator_path: ActuatorPath) -> None:
        self.actuator_path = actuator_path

    def __call__(self, path_positions: Any, order: int = 0) -> FloatArray:
        s = np.atleast_1d(np.asarray(path_positions, dtype=float))
        values = self.actuator_path.actuators(s)[order]
        return values if np.ndim(path_positions) else values[0]

    @property
    def dof(self) -> int:
        return 2

    @property
    def path_interval(self) -> FloatArray:
        return np.array([0.0, self.actuator_path.piece.length])


class SpmPathConstraint(LinearConstraint):  # type: ignore[misc]
    """|tau_i| <= torque_i, |theta_ddot_i| <= acceleration_i (rows of ``F v <= g``) and
    |theta_dot_i| <= velocity_i (as an upper bound on x), for the whole grid at once."""

    def __init__(self, actuator_path: ActuatorPath, limits: Limits) -> None:
        super().__init__()
        self.actuator_path = actuator_path
        self.limits = limits
        self.identical = True
        self.set_discretization_type(DiscretizationType.Interpolation)
        self.last_data: GridData | None = None

    def compute_constraint_params(
        self, path: Any, gridpoints: FloatArray, *args: Any, **kwargs: Any
    ) -> tuple[Any, ...]:
        data = grid_data(self.actuator_path, np.asarray(gridpoints, dtype=float))
        self.last_data = data
        a, b, c = data.a, data.b, data.c
        bound = np.asarray(self.limits.torque, dtype=float)
        if self.limits.acceleration is not None:
            a = np.hstack([a, data.dtheta])
            b = np.hstack([b, data.ddtheta])
            c = np.hstack([c, np.zeros_like(c)])
            bound = np.concatenate([bound, np.asarray(self.limits.acceleration, dtype=float)])
        m = len(bound)
        f = np.vstack([np.eye(m), -np.eye(m)])
        g = np.concatenate([bound, bound])
        xbound = np.column_stack([np.zeros(len(gridpoints)), data.max_x(self.limits)])
        # The helper returns (..., xbound, ubound) while toppra reads (..., ubound, xbound):
        # convert only the linear rows with it and return the bounds in toppra's order.
        a, b, c, f, g, _, _ = canlinear_colloc_to_interpolate(
            a, b, c, f, g, None, None, gridpoints, identical=True
        )
        return a, b, c, f, g, None, xbound
