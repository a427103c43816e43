"""Pictures of trajectories, as PNG bytes. matplotlib is imported only when a picture is drawn.

Every function builds its own ``matplotlib.figure.Figure`` on an Agg canvas (no pyplot, no
global backend state), so it is safe in a server thread and leaves nothing behind.

``plot_trajectory`` draws what a user checks first: actuator angle, velocity, acceleration and
torque against time (one row each, both actuators, limits dashed, waypoint times dotted) and the
platform's path in the (phi_y, phi_x) plane with its waypoints. ``new_figure`` and
``figure_png`` are the two steps every picture shares, for callers that draw their own
(``benchmarks/``).
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import InvalidInput
from planner.trajectory import Limits, TrajectorySample

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "ACTUATOR_COLORS",
    "ANGLE_UNITS",
    "DEFAULT_SIZE",
    "DPI",
    "AngleUnit",
    "figure_png",
    "new_figure",
    "plot_trajectory",
]

FloatArray = NDArray[np.float64]
AngleUnit = Literal["rad", "deg"]
ANGLE_UNITS: tuple[AngleUnit, ...] = ("rad", "deg")

DPI = 100  # [pixel/inch] figure resolution: sizes are given in pixels
DEFAULT_SIZE = (1200, 900)  # [pixel] (width, height) of plot_trajectory's picture
MAX_SIZE = 8000  # [pixel] largest width or height accepted
ACTUATOR_COLORS = ("tab:blue", "tab:orange")  # actuator 1, actuator 2
LIMIT_STYLE: dict[str, Any] = {"linestyle": "--", "linewidth": 1.0, "alpha": 0.8}
WAYPOINT_STYLE: dict[str, Any] = {"color": "0.5", "linestyle": ":", "linewidth": 0.8}
# figure fractions of plot_trajectory's margins and gaps
FIXED_MARGINS = {
    "left": 0.08,
    "right": 0.98,
    "bottom": 0.07,
    "top": 0.93,
    "wspace": 0.25,
    "hspace": 0.12,
}


def new_figure(size: tuple[int, int] = DEFAULT_SIZE, constrained: bool = True) -> Figure:
    """An empty figure of ``size`` (width, height) [pixel] on its own Agg canvas; laid out by
    matplotlib's constrained layout unless the caller places its axes itself."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = size
    for name, value in (("width", width), ("height", height)):
        if not (isinstance(value, int | np.integer) and 0 < value <= MAX_SIZE):
            raise InvalidInput(
                f"figure {name} must be an integer in (0, {MAX_SIZE}] pixels, got {value!r}",
                field="size",
            )
    figure = Figure(
        figsize=(width / DPI, height / DPI), dpi=DPI, layout="constrained" if constrained else None
    )
    FigureCanvasAgg(figure)
    return figure


def figure_png(figure: Figure) -> bytes:
    """The figure rendered as PNG, at exactly its pixel size."""
    buffer = io.BytesIO()
    # zlib level 1: a third of the encoding time of the default 6, files ~20% larger
    figure.savefig(buffer, format="png", dpi=DPI, pil_kwargs={"compress_level": 1})
    return buffer.getvalue()


def _check_sample(sample: TrajectorySample) -> int:
    n = len(np.asarray(sample.time))
    if n < 2:
        raise InvalidInput(f"a plot needs at least 2 samples, got {n}", field="sample")
    for name in ("phi", "theta", "theta_dot", "theta_ddot", "torque"):
        shape = np.shape(getattr(sample, name))
        if shape != (n, 2):
            raise InvalidInput(
                f"sample.{name} must have shape ({n}, 2) like sample.time, got {shape}",
                field=f"sample.{name}",
            )
    return n


def _limit_lines(axes: Axes, bound: tuple[float, float] | None, scale: float) -> None:
    if bound is None:
        return
    for i, value in enumerate(bound):
        for sign in (1.0, -1.0):
            axes.axhline(
                sign * value * scale,
                color=ACTUATOR_COLORS[i],
                label=f"limit {i + 1}" if sign > 0 else None,
                **LIMIT_STYLE,
            )


def plot_trajectory(
    sample: TrajectorySample,
    limits: Limits | None = None,
    waypoint_times: ArrayLike | None = None,
    angle_unit: AngleUnit = "rad",
    title: str | None = None,
    waypoints: ArrayLike | None = None,
    size: tuple[int, int] = DEFAULT_SIZE,
) -> bytes:
    """PNG of a sampled trajectory: four rows against time and the path in the plane.

    ``sample``: e.g. ``Trajectory.resample(period)``; ``limits``: drawn as dashed lines
    (torque, velocity and, when set, acceleration); ``waypoint_times`` (K,) [s]: dotted vertical
    lines; ``angle_unit``: "rad" or "deg" for angles and their rates (torque stays in N m);
    ``waypoints`` (K, 2) [rad]: marked on the path (default: the sampled poses at
    ``waypoint_times``); ``size``: (width, height) [pixel] of the picture.
    """
    if angle_unit not in ANGLE_UNITS:
        raise InvalidInput(
            f"angle_unit must be one of {', '.join(ANGLE_UNITS)}, got {angle_unit!r}",
            field="angle_unit",
        )
    _check_sample(sample)
    scale = 180.0 / np.pi if angle_unit == "deg" else 1.0
    t = np.asarray(sample.time, dtype=float)
    marks = np.empty(0) if waypoint_times is None else np.asarray(waypoint_times, dtype=float)
    if marks.ndim != 1 or not np.all(np.isfinite(marks)):
        raise InvalidInput("waypoint_times must be a finite 1-D array [s]", field="waypoint_times")
    if waypoints is None:
        points = np.column_stack([np.interp(marks, t, sample.phi[:, j]) for j in range(2)])
    else:
        points = np.atleast_2d(np.asarray(waypoints, dtype=float))
        if points.ndim != 2 or points.shape[1] != 2:
            raise InvalidInput(
                f"waypoints must have shape (K, 2), got {points.shape}", field="waypoints"
            )

    # Fixed margins instead of the constrained layout, which draws the whole figure once more
    # to measure it (measured: half of a 1.2 s picture); legends at fixed corners for the same
    # reason ("best" searches every plotted point).
    figure = new_figure(size, constrained=False)
    grid = figure.add_gridspec(4, 2, width_ratios=(1.6, 1.0), **FIXED_MARGINS)
    bounds = (
        (None, None, None)
        if limits is None
        else (
            limits.velocity,
            limits.acceleration,
            limits.torque,
        )
    )
    rows = (
        ("theta", f"angle [{angle_unit}]", scale, None),
        ("theta_dot", f"velocity [{angle_unit}/s]", scale, bounds[0]),
        ("theta_ddot", f"acceleration [{angle_unit}/s²]", scale, bounds[1]),
        ("torque", "torque [N m]", 1.0, bounds[2]),
    )
    first: Axes | None = None
    for k, (name, label, factor, bound) in enumerate(rows):
        axes = figure.add_subplot(grid[k, 0], sharex=first)
        first = first or axes
        values = np.asarray(getattr(sample, name), dtype=float) * factor
        for i in range(2):
            axes.plot(t, values[:, i], color=ACTUATOR_COLORS[i], label=f"actuator {i + 1}")
        _limit_lines(axes, bound, factor)
        for mark in marks:
            axes.axvline(mark, **WAYPOINT_STYLE)
        axes.set_ylabel(label)
        axes.grid(True, alpha=0.3)
        if k == 0 or (k == len(rows) - 1 and bound is not None):
            axes.legend(loc="upper right", fontsize="small")
        if k < len(rows) - 1:
            axes.tick_params(labelbottom=False)
    assert first is not None
    figure.axes[-1].set_xlabel("time [s]")

    path = figure.add_subplot(grid[:, 1])
    phi = np.asarray(sample.phi, dtype=float) * scale
    path.plot(phi[:, 0], phi[:, 1], color="k", linewidth=1.2, label="path")
    if len(points):
        path.plot(
            points[:, 0] * scale,
            points[:, 1] * scale,
            "o",
            color="tab:red",
            markersize=4,
            label="waypoints",
        )
    path.plot(phi[0, 0], phi[0, 1], ">", color="tab:green", markersize=8, label="start")
    path.set_xlabel(rf"$\varphi_y$ [{angle_unit}]")
    path.set_ylabel(rf"$\varphi_x$ [{angle_unit}]")
    path.set_aspect("equal", adjustable="datalim")
    path.grid(True, alpha=0.3)
    path.legend(loc="upper right", fontsize="small")
    path.set_title("platform path")
    if title:
        figure.suptitle(title)
    return figure_png(figure)
