"""The cone program's limit rows: linear in (a, b), each with the size of its limit.

Torque, the torque-speed envelope's tangent rows and, when set, acceleration, at both ends of
each interval with the interval's a, as the ``toppra`` planner imposes them:
``sign (k_a a_i + k_b b_j + k_c) <= bound`` (times p for ``peak_torque``); and the velocity
as ``b_i <= max_x_i`` where the path moves an actuator. They are kept apart from the other rows
(``_LimitRows``) because most have room to spare at the optimum: ``solve`` leaves out those
with room at a reference timing, and checks them after.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.planners.path_problem import GridData
from planner.planners.socp.program import Entry, _Layout
from planner.trajectory import Limits

__all__: list[str] = []

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class _LimitRows:
    """Linear limit rows ``sum_k vals[r, k] x[cols[r, k]] <= rhs[r]``, R rows of K terms."""

    cols: NDArray[np.int64]  # (R, K) columns
    vals: FloatArray  # (R, K) coefficients
    rhs: FloatArray  # (R,)
    bound: FloatArray  # (R,) > 0, the size of each row's limit: the scale of its slack

    @staticmethod
    def stack(parts: list[_LimitRows]) -> _LimitRows:
        """The rows of every part, in order, padded to the widest part with zero terms."""
        width = max(part.cols.shape[1] for part in parts)

        def padded(array: NDArray[Any], part: _LimitRows) -> NDArray[Any]:
            return np.pad(array, ((0, 0), (0, width - part.cols.shape[1])))

        return _LimitRows(
            np.concatenate([padded(part.cols, part) for part in parts]),
            np.concatenate([padded(part.vals, part) for part in parts]),
            np.concatenate([part.rhs for part in parts]),
            np.concatenate([part.bound for part in parts]),
        )

    def slack(self, x: FloatArray) -> FloatArray:
        """(rhs - row value) / bound at the point x of the columns, (R,): < 0 where broken."""
        return (self.rhs - np.sum(self.vals * x[self.cols], axis=1)) / self.bound

    def entries(self, keep: NDArray[np.bool_]) -> Entry:
        """The kept rows as sparse entries, numbered 0 .. keep.sum() - 1 in order."""
        cols, vals = self.cols[keep], self.vals[keep]
        rows = np.repeat(np.arange(len(cols)), cols.shape[1])
        return rows, cols.ravel(), vals.ravel()


def _limit_rows(lay: _Layout, gd: GridData, limits: Limits, peak: int | None) -> list[_LimitRows]:
    """One piece's linear limits, at both ends of each interval with the interval's a:
    ``sign (k_a a_i + k_b b_j + k_c) <= bound`` (times p for peak_torque), and ``b_i <= max_x_i``
    where the path moves an actuator."""
    big_n = len(gd.grid) - 1
    i = np.arange(big_n)
    offset, torque = gd.torque_rows(limits)  # (N + 1, 2) each: the drive's viscous term
    groups = [(gd.a, gd.b, gd.c + offset, torque, peak)]
    limit_sizes = [np.asarray(limits.torque, dtype=float)]
    box = gd.box_rows(limits)  # a payload range's: more torque rows, as the torque's
    if box is not None:
        groups.append((*box, peak))
        limit_sizes.append(np.tile(limit_sizes[0], box[0].shape[1] // 2))
    if limits.acceleration is not None:
        groups.append(
            (
                gd.dtheta,
                gd.ddtheta,
                np.zeros_like(gd.c),
                np.broadcast_to(np.asarray(limits.acceleration, dtype=float), gd.c.shape),
                None,
            )
        )
        limit_sizes.append(np.asarray(limits.acceleration, dtype=float))
    envelope = gd.envelope_rows(limits)
    if envelope is not None:  # the torque-speed envelope's tangent rows: not scaled by p
        act, e_offset, slope, e_bound = envelope
        groups.append((gd.a[:, act], gd.b[:, act] + slope, gd.c[:, act] + e_offset, e_bound, None))
        limit_sizes.append(np.asarray(limits.torque, dtype=float)[act])
    found = []
    for (ka, kb, kc, bound, p), limit in zip(groups, limit_sizes, strict=True):
        for end in (0, 1):
            j = i + end
            for r in range(ka.shape[1]):
                for sign in (1.0, -1.0):
                    cols = [lay.a, lay.b[j]]
                    vals = [sign * ka[j, r], sign * kb[j, r] * lay.wb[j]]
                    rhs = bound[j, r] - sign * kc[j, r]
                    if p is not None:  # sign tau <= p limit - (limit - bound): the same margin
                        cols.append(np.full(big_n, p))
                        vals.append(np.full(big_n, -limit[r]))
                        rhs = -sign * kc[j, r] - (limit[r] - bound[j, r])
                    found.append(
                        _LimitRows(
                            np.stack(cols, axis=1),
                            np.stack(vals, axis=1),
                            rhs,
                            np.full(big_n, limit[r]),
                        )
                    )
    max_x = gd.max_x(limits)
    finite = np.flatnonzero(np.isfinite(max_x))
    found.append(
        _LimitRows(
            lay.b[finite, None],
            lay.wb[finite, None],
            max_x[finite],
            np.maximum(max_x[finite], 1e-300),
        )
    )
    return found
