"""The workspace as data: which poses are reachable, why the others are not, and how well
conditioned the Jacobian is, on a grid of platform orientations.

A pose phi = (phi_y, phi_x) [rad] is in the workspace when both closures
``T_i . P_i = cos(alpha2)`` have a real solution and the platform is in the home pose's assembly
mode (``planner.model.kinematics.reachable``). Each pose gets one code of ``REASONS``:

    0  reachable       in the workspace, J finite
    1  closure1        leg 1's closure has no real solution (|c / rho| > 1)
    2  closure2        leg 2's closure has no real solution
    3  closures        neither closure has one
    4  assembly_mode   both closures are real, but the pose lies beyond a forward-kinematic
                       singularity: the platform would have to switch assembly mode
    5  singular        on the boundary: a leg is singular (d closure / d theta_i = 0, J unbounded)

The classification uses the same closure terms, tolerances and branch as inverse kinematics, so
``classify(phi) == 0`` exactly where ``differential_kinematics`` succeeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Decimal

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.kinematics import (
    CLOSURE_SLACK,
    SINGULAR_RHO,
    _closures,
    as_poses,
    condition_number,
    differential_kinematics,
)
from planner.model.mechanism import DEFAULT_WORKING_MODE, Mechanism, WorkingMode

__all__ = [
    "MAX_GRID_CELLS",
    "REASONS",
    "REASON_TEXT",
    "WorkspaceGrid",
    "boundary_polygons",
    "classify",
    "grid_axis",
    "grid_size",
    "usable_field",
    "workspace_grid",
    "workspace_on_axes",
]

FloatArray = NDArray[np.float64]
ReasonArray = NDArray[np.int8]

REASONS = ("reachable", "closure1", "closure2", "closures", "assembly_mode", "singular")
REACHABLE, CLOSURE1, CLOSURE2, CLOSURES, ASSEMBLY_MODE, SINGULAR = range(len(REASONS))
REASON_TEXT = {
    "reachable": "in the workspace, J finite",
    "closure1": "leg 1's closure T1 . P1 = cos(alpha2) has no real solution",
    "closure2": "leg 2's closure T2 . P2 = cos(alpha2) has no real solution",
    "closures": "neither leg's closure has a real solution",
    "assembly_mode": "both closures are real, but the pose lies beyond a forward-kinematic "
    "singularity: the platform would have to switch assembly mode",
    "singular": "on the boundary: a leg is singular (d closure / d theta_i = 0, J unbounded)",
}
MAX_GRID_CELLS = 4_000_000  # [-] poses of one grid: beyond this a grid is surely a mistake
AXIS_TOL = 1e-9  # relative slack of a grid axis: an upper bound this close to a step is on it
EXACT_INTEGER = 2**53  # [-] integers up to this are exact doubles (the exact axis values)
OUTSIDE = -1.0  # value of the boundary field outside the grid (any negative number)


def _terms(
    phi: FloatArray, mech: Mechanism, mode: WorkingMode
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Closure ratios c / rho (N, 2), assembly margins (N, 2), d closure / d theta (N, 2) and
    theta (N, 2) [rad] of the working mode's branch (clipped where a closure is not real)."""
    terms = _closures(phi, mech, mode)
    return terms.ratio.T, terms.margins, terms.f_t.T, terms.theta.T


def classify(
    phi: FloatArray, mech: Mechanism = Mechanism(), mode: WorkingMode = DEFAULT_WORKING_MODE
) -> ReasonArray:
    """The ``REASONS`` code of each pose phi (N, 2) [rad], shape (N,) int8 (0: reachable)."""
    phi = as_poses(phi, "orientations")
    ratio, margins, f_theta, _ = _terms(phi, mech, mode)
    real = np.abs(ratio) <= 1.0 + CLOSURE_SLACK  # (N, 2)
    code = np.full(len(phi), REACHABLE, dtype=np.int8)
    code[~(margins > SINGULAR_RHO).all(axis=1)] = ASSEMBLY_MODE
    code[~(np.abs(f_theta) > SINGULAR_RHO).all(axis=1) & (code == REACHABLE)] = SINGULAR
    code[~real[:, 0]] = CLOSURE1
    code[~real[:, 1]] = CLOSURE2
    code[~real[:, 0] & ~real[:, 1]] = CLOSURES
    return code


def _boundary_field(phi: FloatArray, mech: Mechanism, mode: WorkingMode) -> FloatArray:
    """A continuous field (N,) [-] positive inside the workspace and negative outside:
    the least of each closure's ``1 - |c / rho|`` and of the assembly margins."""
    ratio, margins, _, _ = _terms(phi, mech, mode)
    closure = np.where(np.isfinite(ratio), 1.0 - np.abs(ratio), OUTSIDE)
    return np.minimum(closure.min(axis=1), margins.min(axis=1))


def grid_size(low: float, high: float, step: float, field: str, unit: str = "rad") -> int:
    """How many poses ``grid_axis`` puts on ``[low, high]`` every ``step`` (both in ``unit``,
    named in the messages).

    Raises InvalidInput naming ``field`` when low > high, and ``step`` when it is not > 0 or
    gives more than MAX_GRID_CELLS poses on this axis alone.
    """
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise InvalidInput(
            f"{field} must be [low, high] with low <= high, got [{low:.6g}, {high:.6g}] {unit}",
            field=field,
        )
    if not (math.isfinite(step) and step > 0):
        raise InvalidInput(f"the grid step must be finite and > 0, got {step!r}", field="step")
    count = (high - low) / step + AXIS_TOL
    if not count < MAX_GRID_CELLS:
        raise InvalidInput(
            f"a step of {step:.6g} {unit} puts more than {MAX_GRID_CELLS} poses on {field}: "
            "choose a larger step",
            field="step",
        )
    return math.floor(count) + 1


def _decimal_integer(value: float, digits: int) -> int:
    """``value`` (as written: its shortest repr) times 10^digits, exactly."""
    return int(Decimal(repr(float(value))).scaleb(digits))


def grid_axis(low: float, high: float, step: float, field: str, unit: str = "rad") -> FloatArray:
    """``low, low + step, ...`` up to ``high`` (``high`` included when it is on a step), in
    any unit (``unit`` names it in the messages).

    Each value is the double nearest the exact decimal ``low + k step`` of the numbers as
    written (their shortest repr): from -60 every 0.5 the values are -60.0, -59.5, ..., never
    -59.99999999999999, in deg as in rad (0.07, not 0.07000000000000006). Where the decimals
    are too long for exact double arithmetic (a step of pi / 180) it is ``low + k step``.
    """
    count = grid_size(low, high, step, field, unit)
    k = np.arange(count, dtype=float)
    digits = max(-int(Decimal(repr(float(v))).as_tuple().exponent) for v in (low, step))
    digits = max(digits, 0)
    start, spacing = _decimal_integer(low, digits), _decimal_integer(step, digits)
    scale = 10**digits
    largest = abs(start) + count * abs(spacing)
    if largest < EXACT_INTEGER and scale < EXACT_INTEGER:
        return (start + k * spacing) / scale  # exact integers, one correctly rounded division
    return low + step * k


@dataclass(frozen=True)
class WorkspaceGrid:
    """The workspace on a grid; cell ``[j, i]`` is the pose ``(phi_y[i], phi_x[j])``.

    phi_y: (M,) [rad]; phi_x: (L,) [rad]; reason: (L, M) codes of ``REASONS``; condition:
    (L, M) [-] 2-norm condition number of J, NaN where not reachable; boundary: closed rings
    (K, 2) [rad] of (phi_y, phi_x), first point repeated last, around the reachable region
    (clipped to the grid's box; a hole is a ring of its own).
    """

    phi_y: FloatArray
    phi_x: FloatArray
    reason: ReasonArray
    condition: FloatArray
    boundary: tuple[FloatArray, ...]
    # with a max_condition [-]: (L, M) reachable with cond(J) at most that, and its rings
    max_condition: float | None = None
    usable: NDArray[np.bool_] | None = None
    usable_boundary: tuple[FloatArray, ...] = ()

    @property
    def reachable(self) -> NDArray[np.bool_]:
        """(L, M) whether each cell's pose is in the workspace (with a finite J)."""
        return self.reason == REACHABLE

    @property
    def reachable_fraction(self) -> float:
        """[-] share of the grid's poses that are reachable."""
        return float(np.mean(self.reachable))

    @property
    def usable_fraction(self) -> float | None:
        """[-] share of the grid's poses that are usable; None without a max_condition."""
        return None if self.usable is None else float(np.mean(self.usable))


def boundary_polygons(
    phi_y: FloatArray,
    phi_x: FloatArray,
    field: FloatArray,
) -> tuple[FloatArray, ...]:
    """Closed rings (K, 2) of (phi_y, phi_x) [rad] where ``field`` (L, M) crosses zero, by
    marching squares (contourpy, linear interpolation); the grid is padded by one step of
    ``OUTSIDE`` so that every ring closes, and the rings are clipped to the grid's box."""
    import contourpy  # only here: the rest of the module is numpy

    if len(phi_y) < 2 or len(phi_x) < 2:
        return ()
    dy, dx = phi_y[1] - phi_y[0], phi_x[1] - phi_x[0]
    columns = np.concatenate([[phi_y[0] - dy], phi_y, [phi_y[-1] + dy]])
    rows = np.concatenate([[phi_x[0] - dx], phi_x, [phi_x[-1] + dx]])
    z = np.pad(field, 1, constant_values=OUTSIDE)
    lines = contourpy.contour_generator(columns, rows, z, line_type="Separate").lines(0.0)
    box_lo = np.array([phi_y[0], phi_x[0]])
    box_hi = np.array([phi_y[-1], phi_x[-1]])
    rings = []
    for line in lines:
        ring = np.clip(np.asarray(line, dtype=float), box_lo, box_hi)
        keep = np.ones(len(ring), dtype=bool)
        keep[1:] = np.any(ring[1:] != ring[:-1], axis=1)  # clipping repeats corner points
        ring = ring[keep]
        if len(ring) >= 3:
            if not np.array_equal(ring[0], ring[-1]):
                ring = np.vstack([ring, ring[:1]])
            rings.append(ring)
    return tuple(rings)


def usable_field(reach: FloatArray, condition: FloatArray, max_condition: float) -> FloatArray:
    """The boundary field of the usable region: positive where a pose is reachable with
    cond(J) below ``max_condition``, negative elsewhere; ``reach`` is the reachable region's
    (``_boundary_field``), ``condition`` cond(J) (NaN where unreachable), both (L, M).

    Inside the reachable region it is the lesser of ``reach`` and log(max_condition / cond),
    which crosses zero where cond(J) does cross max_condition; outside it is ``reach``
    (OUTSIDE where that is not negative: a singular pose is not usable).
    """
    finite = np.isfinite(condition)
    ratio = np.log(max_condition / np.where(finite, condition, 1.0))
    outside = np.where(reach < 0.0, reach, OUTSIDE)
    return np.where(finite, np.minimum(reach, ratio), outside)


def workspace_grid(
    phi_y_range: tuple[float, float],
    phi_x_range: tuple[float, float],
    step: float,
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    max_condition: float | None = None,
) -> WorkspaceGrid:
    """The workspace over ``phi_y_range`` x ``phi_x_range`` [rad], every ``step`` [rad]
    (``grid_axis``); see ``workspace_on_axes``.

    Raises InvalidInput naming ``phi_y``, ``phi_x`` or ``step`` for a bad range, and ``step``
    for a grid of more than MAX_GRID_CELLS poses.
    """
    axis_y = grid_axis(*phi_y_range, step, "phi_y")
    axis_x = grid_axis(*phi_x_range, step, "phi_x")
    return workspace_on_axes(axis_y, axis_x, mech, mode, max_condition)


def workspace_on_axes(
    axis_y: FloatArray,
    axis_x: FloatArray,
    mech: Mechanism = Mechanism(),
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    max_condition: float | None = None,
) -> WorkspaceGrid:
    """The workspace on the grid of ``axis_y`` (M,) x ``axis_x`` (L,) [rad], each increasing
    and evenly spaced: cell ``[j, i]`` is (axis_y[i], axis_x[j]).

    With ``max_condition`` [-] (> 1), also the usable region: reachable with cond(J) at most
    that, and its boundary rings (``usable_field``). Raises InvalidInput naming ``step`` for a
    grid of more than MAX_GRID_CELLS poses and ``max_condition`` for one below 1.
    """
    cells = len(axis_y) * len(axis_x)
    if cells > MAX_GRID_CELLS:
        raise InvalidInput(
            f"a grid of {len(axis_y)} x {len(axis_x)} = {cells} poses is above the limit of "
            f"{MAX_GRID_CELLS}: choose a larger step",
            field="step",
        )
    if max_condition is not None and not (math.isfinite(max_condition) and max_condition >= 1):
        raise InvalidInput(
            f"max_condition must be a finite number >= 1 (cond(J) is at least 1), got "
            f"{max_condition!r}",
            field="max_condition",
        )
    py, px = np.meshgrid(axis_y, axis_x, indexing="xy")  # (L, M)
    phi = np.column_stack([py.ravel(), px.ravel()])
    code = classify(phi, mech, mode)
    inside = code == REACHABLE
    cond = np.full(len(phi), np.nan)
    if inside.any():
        cond[inside] = condition_number(differential_kinematics(phi[inside], mech, mode).jacobian)
    shape = py.shape
    field = _boundary_field(phi, mech, mode).reshape(shape)
    condition = cond.reshape(shape)
    usable: NDArray[np.bool_] | None = None
    rings: tuple[FloatArray, ...] = ()
    if max_condition is not None:
        usable = (code.reshape(shape) == REACHABLE) & (condition <= max_condition)
        rings = boundary_polygons(axis_y, axis_x, usable_field(field, condition, max_condition))
    return WorkspaceGrid(
        phi_y=axis_y,
        phi_x=axis_x,
        reason=code.reshape(shape),
        condition=condition,
        boundary=boundary_polygons(axis_y, axis_x, field),
        max_condition=max_condition,
        usable=usable,
        usable_boundary=rings,
    )
