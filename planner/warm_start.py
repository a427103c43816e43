"""A solver's last optimum, handed to the next plan of the same shape as its starting point.

A controller re-plans, every tick, a problem close to its last one: the same number of
targets, the start a tick further along, the targets moved a little. ``PlanInput.warm_start``
carries the previous plan's ``Trajectory.warm_start``; a method that can use it starts its
solver there instead of from its own initial guess, and says which it did in
``stats["initial_point"]`` (``"warm_start"``, or collocation's own ``"guide"``). Only
``collocation`` makes and takes one (``planner.planners.collocation.warm``): toppra, socp and
ruckig solve from no iterate.

It is the solution vector of the method's own discretisation, opaque to a caller: a method
takes it only where its shape (the NLP's structure) is the problem's, and the poses it was
solved for (the start pose and the targets) lie within the method's radius of the problem's.
The stream's session (api.routes.stream) hands each plan's to its next request.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput

__all__ = ["WarmStart"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class WarmStart:
    """The optimum ``x`` (n,) of ``method`` for a problem of ``shape``, solved for ``poses``
    (K + 1, 2) [rad]: the start pose, then the targets; and ``limit_scale`` (5, 2), the
    factors of the limits (rows ``planner.trajectory.LIMIT_ROWS``) its discretisation is
    expected to need for its motion to keep them between gridpoints (those that
    ``planner.tightening.solve_verified`` found, eased where its check found room)."""

    method: str
    shape: Hashable
    x: FloatArray
    poses: FloatArray
    limit_scale: FloatArray

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        poses = np.asarray(self.poses, dtype=float)
        scale = np.asarray(self.limit_scale, dtype=float)
        if x.ndim != 1 or poses.ndim != 2 or poses.shape[1] != 2 or scale.shape != (5, 2):
            raise InvalidInput(
                f"warm_start: x must be (n,), poses (K, 2) and limit_scale (5, 2), got "
                f"{x.shape}, {poses.shape} and {scale.shape}",
                field="warm_start",
            )
        finite = np.isfinite(x).all() and np.isfinite(poses).all() and np.isfinite(scale).all()
        if not finite or not ((scale > 0.0) & (scale <= 1.0)).all():
            raise InvalidInput(
                "warm_start holds a value that is not finite, or a limit_scale outside (0, 1]",
                field="warm_start",
            )
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "poses", poses)
        object.__setattr__(self, "limit_scale", scale)

    def near(self, method: str, shape: Hashable, poses: FloatArray, radius: float) -> bool:
        """Whether this warm start fits a problem of ``method`` and ``shape`` whose start pose
        and targets ``poses`` (K + 1, 2) [rad] each lie within ``radius`` [rad] of its own."""
        if method != self.method or shape != self.shape or poses.shape != self.poses.shape:
            return False
        return bool(np.max(np.abs(poses - self.poses)) <= radius)
