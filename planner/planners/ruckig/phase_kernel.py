"""Chained ruckig segments evaluated in one compiled loop over the times.

``motion.evaluate_phases`` finds each time's segment and phase and integrates its constant jerk
as numpy operations on whole arrays (a search, five gathers and the polynomials): at the tens
to hundreds of times a re-plan's bound or dense check evaluates, their fixed cost is most of the
time. ``actuator_states`` is the same arithmetic, one time at a time, compiled by numba
(``planner.jit``); ``ActuatorMotion.actuator_state`` calls it where numba runs compiled and keeps
the numpy form otherwise. The tests hold the two to each other.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.jit import compiled

__all__ = ["actuator_states"]

FloatArray = NDArray[np.float64]


@compiled
def actuator_states(
    times: FloatArray,
    starts: FloatArray,
    start: FloatArray,
    position: FloatArray,
    velocity: FloatArray,
    acceleration: FloatArray,
    jerk: FloatArray,
    left: bool,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Position, velocity, acceleration and jerk, each (N, D), at times (N,) [s] within a
    chain whose segments start at ``starts`` (S,) [s], with stacked phases (each (S, D, W):
    ``motion.stack_phases``); at a segment start or a phase switch the right (``left`` False)
    or the left one, as ``ActuatorMotion.actuator_state`` evaluates them."""
    n, segments, dofs, width = times.shape[0], starts.shape[0], start.shape[1], start.shape[2]
    p, v = np.empty((n, dofs)), np.empty((n, dofs))
    a, j = np.empty((n, dofs)), np.empty((n, dofs))
    for k in range(n):
        t = times[k]
        before = 0  # np.searchsorted(starts, t, side) over the sorted starts
        for s in range(segments):
            if starts[s] < t or (not left and starts[s] == t):
                before += 1
        segment = min(max(before - 1, 0), segments - 1)
        local = t - starts[segment]
        for d in range(dofs):
            phase = 0  # phase ends passed: np.sum(ends < t if left else ends <= t)
            for m in range(1, width):
                end = start[segment, d, m]
                if end < local or (not left and end == local):
                    phase += 1
            dt = local - start[segment, d, phase]
            p0, v0 = position[segment, d, phase], velocity[segment, d, phase]
            a0, j0 = acceleration[segment, d, phase], jerk[segment, d, phase]
            p[k, d] = p0 + dt * (v0 + dt * (a0 / 2 + dt * j0 / 6))
            v[k, d] = v0 + dt * (a0 + dt * j0 / 2)
            a[k, d] = a0 + dt * j0
            j[k, d] = j0
    return p, v, a, j
