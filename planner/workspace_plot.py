"""A picture of the workspace, as PNG bytes: matplotlib is imported only when one is drawn.

``plot_workspace(grid)`` draws a ``planner.model.workspace.WorkspaceGrid`` in the (phi_y, phi_x)
plane: reachable poses shaded by the Jacobian's condition number (log scale, from 1 to the
largest on the grid or CONDITION_SHADE_MAX, whichever is less), unreachable ones light grey,
the boundary of the reachable region as a black line and, with a ``max_condition``, the
boundary of the usable region (cond(J) at most that) dashed. The figure is built with
planner.plotting's ``new_figure`` and rendered by its ``figure_png``, like every picture of the
library.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.workspace import WorkspaceGrid
from planner.plotting import ANGLE_UNITS, AngleUnit, figure_png, new_figure

__all__ = ["CONDITION_SHADE_MAX", "WORKSPACE_SIZE", "plot_workspace"]

FloatArray = NDArray[np.float64]
WORKSPACE_SIZE = (900, 760)  # [pixel] (width, height) of the picture
CONDITION_SHADE_MAX = 1e3  # [-] cond(J) at the darkest shade: above it, all the same
UNREACHABLE_COLOR = "0.88"  # light grey
BOUNDARY_STYLE: dict[str, Any] = {"color": "k", "linewidth": 1.4}
SINGLE_CELL = 1e-3  # [rad] the width a one-pose axis is drawn with, when no step tells it
USABLE_STYLE: dict[str, Any] = {"color": "tab:red", "linewidth": 1.4, "linestyle": "--"}


def plot_workspace(
    grid: WorkspaceGrid,
    angle_unit: AngleUnit = "rad",
    title: str | None = None,
    size: tuple[int, int] = WORKSPACE_SIZE,
) -> bytes:
    """PNG of ``grid``: cond(J) shaded on the reachable poses, the boundary rings drawn.

    ``angle_unit``: "rad" or "deg" for the axes (the grid is in rad); ``size``: (width,
    height) [pixel].
    """
    from matplotlib.colors import ListedColormap, LogNorm

    if angle_unit not in ANGLE_UNITS:
        raise InvalidInput(
            f"angle_unit must be one of {', '.join(ANGLE_UNITS)}, got {angle_unit!r}",
            field="angle_unit",
        )
    scale = 180.0 / np.pi if angle_unit == "deg" else 1.0
    figure = new_figure(size)
    axes = figure.add_subplot()
    # each pose the centre of its cell: the edges of the cells along each axis
    y, x = _edges(grid.phi_y, grid.phi_x) * scale, _edges(grid.phi_x, grid.phi_y) * scale
    reachable = np.where(grid.reachable, 0.0, 1.0)
    axes.pcolormesh(y, x, reachable, cmap=ListedColormap(["white", UNREACHABLE_COLOR]))
    condition = np.ma.masked_invalid(grid.condition)
    if condition.count():
        top = float(min(max(condition.max(), 1.0 + 1e-9), CONDITION_SHADE_MAX))
        mesh = axes.pcolormesh(y, x, condition, cmap="viridis_r", norm=LogNorm(1.0, top))
        figure.colorbar(mesh, ax=axes, label="cond(J) [-]", extend="max")
    for k, ring in enumerate(grid.boundary):
        axes.plot(*(ring * scale).T, label="reachable" if k == 0 else None, **BOUNDARY_STYLE)
    for k, ring in enumerate(grid.usable_boundary):
        label = f"cond(J) ≤ {grid.max_condition:g}" if k == 0 else None
        axes.plot(*(ring * scale).T, label=label, **USABLE_STYLE)
    if grid.boundary or grid.usable_boundary:
        axes.legend(loc="upper right", fontsize="small")
    axes.set_xlim(y[0], y[-1])
    axes.set_ylim(x[0], x[-1])
    axes.set_aspect("equal")
    axes.set_xlabel(rf"$\varphi_y$ [{angle_unit}]")
    axes.set_ylabel(rf"$\varphi_x$ [{angle_unit}]")
    share = f"{100 * grid.reachable_fraction:.1f} % reachable"
    if grid.usable_fraction is not None:
        share += f", {100 * grid.usable_fraction:.1f} % usable"
    axes.set_title(f"{title}: {share}" if title else share)
    return figure_png(figure)


def _edges(axis: FloatArray, other: FloatArray) -> FloatArray:
    """The cell edges (len + 1,) [rad] of an evenly spaced ``axis``, each pose a cell about it;
    a one-pose axis gets the other axis's step, or SINGLE_CELL."""
    if len(axis) > 1:
        step = axis[1] - axis[0]
    else:
        step = other[1] - other[0] if len(other) > 1 else SINGLE_CELL
    edges: FloatArray = np.concatenate([axis - 0.5 * step, axis[-1:] + 0.5 * step])
    return edges
