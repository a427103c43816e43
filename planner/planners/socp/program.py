"""The cone program's columns and its rows other than the limits, in Clarabel's form.

Clarabel solves ``min q' x`` subject to ``A x + s = b``, s in a product of cones (zero,
nonnegative, second-order). ``_ConeProgram`` collects the rows of A and b block by block with
their cones; ``_Layout`` numbers one path piece's columns; ``_add_cones`` states the piece's
kinematics, boundary speeds and cones. The b columns are scaled per gridpoint
(``_speed_scale``): b_i = wb_i x[b_i], c_i = wc_i x[c_i] with wc = sqrt(wb).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from planner.planners.path_problem import GridData
from planner.trajectory import Limits

__all__ = ["RAMP_FRACTION"]

FloatArray = NDArray[np.float64]
Entry = tuple[NDArray[Any], NDArray[Any], FloatArray]  # (row, column, value) of sparse entries

RAMP_FRACTION = 1 / 8  # of a piece's length over which b is expected to grow from a rest end


@dataclass
class _ConeProgram:
    """Rows of ``A x + s = b`` grouped by cone, assembled into Clarabel's sparse form."""

    n_vars: int
    rows: list[sp.coo_matrix] = field(default_factory=list)
    rhs: list[FloatArray] = field(default_factory=list)
    cones: list[object] = field(default_factory=list)

    def add(
        self,
        entries: list[Entry],
        rhs: FloatArray,
        cones: list[object],
    ) -> None:
        """Append rows; ``entries`` are (row, column, value) index arrays within this block."""
        r = np.concatenate([e[0] for e in entries]) if entries else np.zeros(0, int)
        c = np.concatenate([e[1] for e in entries]) if entries else np.zeros(0, int)
        v = np.concatenate([e[2] for e in entries]) if entries else np.zeros(0)
        self.rows.append(sp.coo_matrix((v, (r, c)), shape=(len(rhs), self.n_vars)))
        self.rhs.append(np.asarray(rhs, dtype=float))
        self.cones.extend(cones)

    def matrices(self) -> tuple[sp.csc_matrix, FloatArray]:
        """A (rows, n_vars) in CSC form and b (rows,)."""
        return sp.vstack(self.rows).tocsc(), np.concatenate(self.rhs)


def _entry(rows: ArrayLike, cols: ArrayLike, vals: ArrayLike) -> Entry:
    """Sparse entries at ``rows``, ``cols``, the values broadcast to their shape."""
    rows, cols = np.asarray(rows), np.asarray(cols)
    return rows, cols, np.broadcast_to(np.asarray(vals, dtype=float), rows.shape).copy()


@dataclass(frozen=True)
class _Layout:
    """Column indices of one piece's variables."""

    b: NDArray[np.int64]
    a: NDArray[np.int64]
    c: NDArray[np.int64]
    d: NDArray[np.int64]
    e: NDArray[np.int64] | None
    wb: FloatArray  # b_i = wb_i * (column b_i): the squared path speed's scale, (N + 1,)

    @property
    def wc(self) -> FloatArray:
        """Scale of the c columns: c_i = wc_i * (column c_i), wc = sqrt(wb)."""
        return np.sqrt(self.wb)


def _layouts(
    grids: list[FloatArray],
    data: list[GridData],
    limits: Limits,
    speeds: list[tuple[float, float]],
    with_effort: bool,
) -> tuple[list[_Layout], int]:
    """Each piece's columns, piece after piece (b, a, c, d, and e ``with_effort``), scaled by
    ``_speed_scale``, and the number of columns they take."""
    layouts, n = [], 0
    for g, gd, (x0, x1) in zip(grids, data, speeds, strict=True):
        points = len(g)
        b, a, c, d = (
            np.arange(k) + n + off
            for k, off in [
                (points, 0),
                (points - 1, points),
                (points, 2 * points - 1),
                (points - 1, 3 * points - 1),
            ]
        )
        n += 4 * points - 2
        e = None
        if with_effort:
            e = np.arange(points - 1) + n
            n += points - 1
        layouts.append(_Layout(b, a, c, d, e, _speed_scale(gd, limits, x0, x1)))
    return layouts, n


def _speed_scale(gd: GridData, limits: Limits, x0: float, x1: float) -> FloatArray:
    """A scale for b at each gridpoint: the typical velocity bound, ramped down linearly to a
    rest end, where b grows from 0 as 2 s_ddot s. Interior-point accuracy is relative to the
    variables' scale, and without this the small b next to a rest end (whose intervals take the
    longest) come out a few percent low on fine grids: 0.1% of the duration on eq. 29."""
    bound = gd.max_x(limits)
    finite = bound[np.isfinite(bound)]
    cap = float(np.median(finite)) if finite.size else 1.0
    s, length = gd.grid, gd.grid[-1]
    dist = np.full(len(s), np.inf)
    if x0 == 0.0:
        dist = np.minimum(dist, s)
    if x1 == 0.0:
        dist = np.minimum(dist, length - s)
    floor = 0.5 * float(np.min(np.diff(s)))
    return cap * np.clip((dist + floor) / (RAMP_FRACTION * length), 0.0, 1.0)


def _add_cones(
    program: _ConeProgram,
    lay: _Layout,
    gd: GridData,
    delta: FloatArray,
    x0: float,
    x1: float,
) -> None:
    """One piece's rows other than its limits: the path's kinematics, the boundary speeds and
    the cones."""
    big_n = len(delta)
    i = np.arange(big_n)
    # b_{i+1} - b_i - 2 delta_i a_i = 0, b_0 = x0, b_N = x1
    program.add(
        [
            _entry(i, lay.b[i + 1], 1.0 * lay.wb[i + 1]),
            _entry(i, lay.b[i], -1.0 * lay.wb[i]),
            _entry(i, lay.a, -2.0 * delta),
            _entry(np.array([big_n, big_n + 1]), lay.b[[0, -1]], lay.wb[[0, -1]]),
        ],
        np.concatenate([np.zeros(big_n), [x0, x1]]),
        [clarabel.ZeroConeT(big_n + 2)],
    )
    # c_i^2 <= b_i:  (b_i + 1, 2 c_i, b_i - 1) in SOC(3), in the scaled columns (wc^2 = wb).
    # No c_i >= 0: a negative c_i only tightens the cones below, so the optimum never has one.
    points = big_n + 1
    k = np.arange(points)
    program.add(
        [
            _entry(3 * k, lay.b, -1.0),
            _entry(3 * k + 1, lay.c, -2.0),
            _entry(3 * k + 2, lay.b, -1.0),
        ],
        np.tile([1.0, 0.0, -1.0], points),
        [clarabel.SecondOrderConeT(3)] * points,
    )
    # d_i (c_i + c_{i+1}) >= 1:  (c_i + c_{i+1} + d_i, 2, c_i + c_{i+1} - d_i) in SOC(3)
    program.add(
        [
            _entry(3 * i, lay.c[i], -1.0 * lay.wc[i]),
            _entry(3 * i, lay.c[i + 1], -1.0 * lay.wc[i + 1]),
            _entry(3 * i, lay.d, -1.0),
            _entry(3 * i + 2, lay.c[i], -1.0 * lay.wc[i]),
            _entry(3 * i + 2, lay.c[i + 1], -1.0 * lay.wc[i + 1]),
            _entry(3 * i + 2, lay.d, 1.0),
        ],
        np.tile([0.0, 2.0, 0.0], big_n),
        [clarabel.SecondOrderConeT(3)] * big_n,
    )
    if lay.e is not None:
        _add_effort_cones(program, lay, gd)


def _add_effort_cones(program: _ConeProgram, lay: _Layout, gd: GridData) -> None:
    """One piece's effort rows, on each interval i: ``e_i >= |tau_mid|^2 / c_mid``, tau_mid and
    c_mid being the interval's mean torque and mean sqrt(b)."""
    assert lay.e is not None
    big_n = len(gd.grid) - 1
    i = np.arange(big_n)
    # |tau_mid|^2 <= e_i c_mid:  (e + c_mid, 2 tau_mid, e - c_mid) in SOC(4)
    entries = [
        _entry(4 * i, lay.e, -1.0),
        _entry(4 * i, lay.c[i], -0.5 * lay.wc[i]),
        _entry(4 * i, lay.c[i + 1], -0.5 * lay.wc[i + 1]),
        _entry(4 * i + 3, lay.e, -1.0),
        _entry(4 * i + 3, lay.c[i], 0.5 * lay.wc[i]),
        _entry(4 * i + 3, lay.c[i + 1], 0.5 * lay.wc[i + 1]),
    ]
    cone_rhs = np.zeros((big_n, 4))
    for r in range(2):
        rows = 4 * i + 1 + r  # 2 tau_mid = (A_i + A_i+1) a + B_i b_i + B_i+1 b_i+1 + C_i + C_i+1
        entries += [
            _entry(rows, lay.a, -(gd.a[i, r] + gd.a[i + 1, r])),
            _entry(rows, lay.b[i], (-gd.b[i, r]) * lay.wb[i]),
            _entry(rows, lay.b[i + 1], (-gd.b[i + 1, r]) * lay.wb[i + 1]),
        ]
        cone_rhs[:, 1 + r] = gd.c[i, r] + gd.c[i + 1, r]
    program.add(entries, cone_rhs.ravel(), [clarabel.SecondOrderConeT(4)] * big_n)
