"""Pictures of trajectories, as PNG bytes. matplotlib is imported only when a picture is drawn.

Figures are ``matplotlib.figure.Figure`` on their own Agg canvas (no pyplot, no global backend
state). ``plot_trajectory`` keeps, per thread, the figure of each picture structure it drew last
(at most CACHED_LAYOUTS, none above CACHED_PIXELS) and replaces only the data on the next
picture: building the axes, ticks, legends and 4 x 73 waypoint lines is a third of the eq. 30
circle's picture (measured on a loaded machine: 282 ms of 825 ms; 14 ms reused). A reused
figure draws the same bytes as one built anew (tests/planner/test_plotting.py), holds no trajectory
data between pictures, and threads never share one, so it is safe in a server thread;
``clear_layouts`` drops this thread's figures.

``plot_trajectory`` draws what a user checks first: actuator angle, velocity, acceleration and
torque against time (one row each, both actuators, limits dashed, waypoint times dotted) and the
platform's path in the (phi_y, phi_x) plane with its waypoints. ``new_figure`` and
``figure_png`` are the two steps every picture shares, for callers that draw their own
(``benchmarks/``).
"""

from __future__ import annotations

import struct
import threading
import zlib
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import InvalidInput
from planner.trajectory import Limits, TrajectorySample

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.text import Text

__all__ = [
    "ACTUATOR_COLORS",
    "ANGLE_UNITS",
    "DEFAULT_SIZE",
    "DPI",
    "AngleUnit",
    "clear_layouts",
    "encode_png",
    "figure_png",
    "new_figure",
    "plot_trajectory",
]

FloatArray = NDArray[np.float64]
AngleUnit = Literal["rad", "deg"]
Bound = tuple[float, float] | None  # a limit of both actuators, or none
ANGLE_UNITS: tuple[AngleUnit, ...] = ("rad", "deg")

DPI = 100  # [pixel/inch] figure resolution: sizes are given in pixels
DEFAULT_SIZE = (1200, 900)  # [pixel] (width, height) of plot_trajectory's picture
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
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
CACHED_LAYOUTS = 4  # plot_trajectory's figures kept per thread (one per structure)
CACHED_PIXELS = 2 * DEFAULT_SIZE[0] * DEFAULT_SIZE[1]  # [pixel] largest picture kept
_CACHE = threading.local()  # .layouts: OrderedDict[_Structure, _Layout]


def new_figure(size: tuple[int, int] = DEFAULT_SIZE, constrained: bool = True) -> Figure:
    """An empty figure of ``size`` (width, height) [pixel] on its own Agg canvas; laid out by
    matplotlib's constrained layout unless the caller places its axes itself."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    _check_size(size)
    width, height = size
    figure = Figure(
        figsize=(width / DPI, height / DPI), dpi=DPI, layout="constrained" if constrained else None
    )
    FigureCanvasAgg(figure)
    return figure


def _check_size(size: tuple[int, int]) -> None:
    for name, value in zip(("width", "height"), size, strict=True):
        if not (isinstance(value, int | np.integer) and 0 < value <= MAX_SIZE):
            raise InvalidInput(
                f"figure {name} must be an integer in (0, {MAX_SIZE}] pixels, got {value!r}",
                field="size",
            )


def figure_png(figure: Figure) -> bytes:
    """The figure rendered as PNG, at exactly its pixel size (its own dpi)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = figure.canvas
    if not isinstance(canvas, FigureCanvasAgg):
        canvas = FigureCanvasAgg(figure)
    canvas.draw()  # type: ignore[no-untyped-call]
    pixels = np.asarray(canvas.buffer_rgba())  # type: ignore[no-untyped-call]
    return encode_png(pixels, figure.dpi)


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def encode_png(rgba: NDArray[np.uint8], dpi: float = DPI) -> bytes:
    """(height, width, 4) 8-bit RGBA pixels as PNG bytes, ``dpi`` [pixel/inch] recorded.

    Written here rather than by Pillow (savefig's path): Pillow tries five row filters on
    every row, which is most of its encoding time; these rows are filtered "up" (each row minus
    the one above, one numpy subtraction) and deflated at zlib level 1. Measured on the
    1200 x 900 plan picture: 21 ms instead of Pillow's 51 ms at compress_level 1, the file about
    the same size (256 kB against 248 kB); the pixels are the same (lossless).
    """
    height, width, channels = rgba.shape
    if channels != 4 or rgba.dtype != np.uint8:
        raise InvalidInput(f"expected (h, w, 4) uint8 pixels, got {rgba.shape} {rgba.dtype}")
    flat = rgba.reshape(height, 4 * width)
    rows = np.empty((height, 1 + 4 * width), dtype=np.uint8)
    rows[:, 0] = 2  # PNG filter type 2, "up"
    rows[0, 1:] = flat[0]
    np.subtract(flat[1:], flat[:-1], out=rows[1:, 1:])  # modulo 256, as the filter defines
    per_metre = round(dpi / 0.0254)
    return b"".join(
        (
            PNG_SIGNATURE,
            # 8 bits per channel, colour type 6 (RGBA), deflate, adaptive filters, no interlace
            _png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)),
            _png_chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),
            _png_chunk(b"IDAT", zlib.compress(rows.tobytes(), 1)),
            _png_chunk(b"IEND", b""),
        )
    )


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


@dataclass(frozen=True)
class _Layout:
    """plot_trajectory's figure with every artist in place, to be given a trajectory's data.

    ``curves[k]``: row k's two actuator lines; ``limit_lines[k]``: row k's dashed limits, (+1,
    -1) for actuator 1 then actuator 2 (empty when the row has no bound); ``marks[k]``: row k's
    waypoint-time lines, one LineCollection (one draw call for every waypoint).
    """

    figure: Figure
    rows: tuple[Axes, ...]
    curves: tuple[tuple[Line2D, Line2D], ...]
    limit_lines: tuple[tuple[Line2D, ...], ...]
    marks: tuple[LineCollection, ...]
    path_axes: Axes
    path_line: Line2D
    points_line: Line2D | None
    start_line: Line2D
    title: Text


# What fixes a layout's artists: the size [pixel], which of velocity, acceleration and torque
# have limit lines, and whether the path has waypoint markers. Everything else is data.
_Structure = tuple[tuple[int, int], tuple[bool, bool, bool], bool]


def _build(structure: _Structure) -> _Layout:
    """An empty layout of ``structure``, laid out with fixed margins (the constrained layout
    draws the whole figure once more to measure it: measured, half of a 1.2 s picture) and
    legends at fixed corners ("best" searches every plotted point)."""
    from matplotlib.collections import LineCollection

    size, has_bound, has_points = structure
    figure = new_figure(size, constrained=False)
    grid = figure.add_gridspec(4, 2, width_ratios=(1.6, 1.0), **FIXED_MARGINS)
    rows: list[Axes] = []
    curves: list[tuple[Line2D, Line2D]] = []
    limit_lines: list[tuple[Line2D, ...]] = []
    marks: list[LineCollection] = []
    for k, bounded in enumerate((False, *has_bound)):
        axes = figure.add_subplot(grid[k, 0], sharex=rows[0] if rows else None)
        (first,) = axes.plot([], [], color=ACTUATOR_COLORS[0], label="actuator 1")
        (second,) = axes.plot([], [], color=ACTUATOR_COLORS[1], label="actuator 2")
        curves.append((first, second))
        lines = []
        if bounded:
            for i in range(2):
                for sign in (1.0, -1.0):
                    lines.append(
                        axes.axhline(
                            0.0,
                            color=ACTUATOR_COLORS[i],
                            label=f"limit {i + 1}" if sign > 0 else None,
                            **LIMIT_STYLE,
                        )
                    )
        limit_lines.append(tuple(lines))
        collection = LineCollection([], transform=axes.get_xaxis_transform(), **WAYPOINT_STYLE)
        axes.add_collection(collection, autolim=False)
        marks.append(collection)
        axes.grid(True, alpha=0.3)
        if k == 0 or (k == len(has_bound) and bounded):
            axes.legend(loc="upper right", fontsize="small")
        if k < len(has_bound):
            axes.tick_params(labelbottom=False)
        rows.append(axes)
    rows[-1].set_xlabel("time [s]")

    path = figure.add_subplot(grid[:, 1])
    (path_line,) = path.plot([], [], color="k", linewidth=1.2, label="path")
    points_line = None
    if has_points:
        (points_line,) = path.plot([], [], "o", color="tab:red", markersize=4, label="waypoints")
    (start_line,) = path.plot([], [], ">", color="tab:green", markersize=8, label="start")
    path.set_aspect("equal", adjustable="datalim")
    path.grid(True, alpha=0.3)
    path.legend(loc="upper right", fontsize="small")
    path.set_title("platform path")
    title = figure.suptitle("")
    return _Layout(
        figure,
        tuple(rows),
        tuple(curves),
        tuple(limit_lines),
        tuple(marks),
        path,
        path_line,
        points_line,
        start_line,
        title,
    )


def _layout(structure: _Structure) -> _Layout:
    """This thread's layout of ``structure``, built on first use (at most CACHED_LAYOUTS per
    thread, least recently used dropped; pictures above CACHED_PIXELS are never kept)."""
    width, height = structure[0]
    if width * height > CACHED_PIXELS:
        return _build(structure)
    layouts: OrderedDict[_Structure, _Layout] | None = getattr(_CACHE, "layouts", None)
    if layouts is None:
        layouts = _CACHE.layouts = OrderedDict()
    layout = layouts.get(structure)
    if layout is None:
        layout = layouts[structure] = _build(structure)
        while len(layouts) > CACHED_LAYOUTS:
            layouts.popitem(last=False)
    layouts.move_to_end(structure)
    return layout


def clear_layouts() -> None:
    """Forget this thread's cached layouts: the next picture builds its figure anew."""
    _CACHE.layouts = OrderedDict()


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

    The figure is this thread's cached layout for the picture's structure (_layout) with only
    the data replaced: the same pixels as a figure built anew, at a fraction of the cost.
    """
    if angle_unit not in ANGLE_UNITS:
        raise InvalidInput(
            f"angle_unit must be one of {', '.join(ANGLE_UNITS)}, got {angle_unit!r}",
            field="angle_unit",
        )
    _check_sample(sample)
    _check_size(size)
    scale = 180.0 / np.pi if angle_unit == "deg" else 1.0
    t = np.asarray(sample.time, dtype=float)
    marks = _waypoint_marks(waypoint_times)
    points = _waypoint_poses(sample, t, marks, waypoints)
    bounds = (
        (None, None, None)
        if limits is None
        else (limits.velocity, limits.acceleration, limits.torque)
    )
    size = (int(size[0]), int(size[1]))
    layout = _layout(
        (
            size,
            (bounds[0] is not None, bounds[1] is not None, bounds[2] is not None),
            len(points) > 0,
        )
    )
    _draw_rows(layout, sample, t, marks, bounds, angle_unit, scale)
    _draw_path(layout, sample, points, angle_unit, scale)
    layout.title.set_text(title or "")
    try:
        return figure_png(layout.figure)
    finally:
        _release(layout)


def _waypoint_marks(waypoint_times: ArrayLike | None) -> FloatArray:
    """The waypoint times (K,) [s] to mark, checked (none when not given)."""
    marks = np.empty(0) if waypoint_times is None else np.asarray(waypoint_times, dtype=float)
    if marks.ndim != 1 or not np.all(np.isfinite(marks)):
        raise InvalidInput("waypoint_times must be a finite 1-D array [s]", field="waypoint_times")
    return marks


def _waypoint_poses(
    sample: TrajectorySample, t: FloatArray, marks: FloatArray, waypoints: ArrayLike | None
) -> FloatArray:
    """The waypoints (K, 2) [rad] to mark on the path, checked: as given, or else the sampled
    poses at the waypoint times ``marks`` (K,) [s] (t (N,) [s] the sample's times)."""
    if waypoints is None:
        return np.column_stack([np.interp(marks, t, sample.phi[:, j]) for j in range(2)])
    points = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if points.ndim != 2 or points.shape[1] != 2:
        raise InvalidInput(
            f"waypoints must have shape (K, 2), got {points.shape}", field="waypoints"
        )
    return points


def _draw_rows(
    layout: _Layout,
    sample: TrajectorySample,
    t: FloatArray,
    marks: FloatArray,
    bounds: tuple[Bound, Bound, Bound],
    angle_unit: AngleUnit,
    scale: float,
) -> None:
    """The four rows' data: angle, velocity, acceleration (each times ``scale``, rad to
    ``angle_unit``) and torque [N m] against t (N,) [s], ``bounds`` (velocity, acceleration,
    torque limits, or None) as dashed lines and the waypoint times ``marks`` (K,) [s] dotted."""
    rows = (
        ("theta", f"angle [{angle_unit}]", scale, None),
        ("theta_dot", f"velocity [{angle_unit}/s]", scale, bounds[0]),
        ("theta_ddot", f"acceleration [{angle_unit}/s²]", scale, bounds[1]),
        ("torque", "torque [N m]", 1.0, bounds[2]),
    )
    segments = np.zeros((len(marks), 2, 2))
    segments[:, :, 0] = marks[:, None]
    segments[:, 1, 1] = 1.0  # from the bottom (0) to the top (1) of the axes
    for k, (name, label, factor, bound) in enumerate(rows):
        axes = layout.rows[k]
        values = np.asarray(getattr(sample, name), dtype=float) * factor
        for i in range(2):
            layout.curves[k][i].set_data(t, values[:, i])
        if bound is not None:
            levels = [sign * value * factor for value in bound for sign in (1.0, -1.0)]
            for line, level in zip(layout.limit_lines[k], levels, strict=True):
                line.set_ydata([level, level])
        layout.marks[k].set_segments(list(segments))
        axes.set_ylabel(label)
        _rescale(axes, marks)


def _draw_path(
    layout: _Layout,
    sample: TrajectorySample,
    points: FloatArray,
    angle_unit: AngleUnit,
    scale: float,
) -> None:
    """The path's data: the sampled platform poses in the (phi_y, phi_x) plane, the waypoints
    ``points`` (K, 2) [rad] and the start, times ``scale`` (rad to ``angle_unit``)."""
    path = layout.path_axes
    phi = np.asarray(sample.phi, dtype=float) * scale
    layout.path_line.set_data(phi[:, 0], phi[:, 1])
    if layout.points_line is not None:
        layout.points_line.set_data(points[:, 0] * scale, points[:, 1] * scale)
    layout.start_line.set_data(phi[:1, 0], phi[:1, 1])
    path.set_xlabel(rf"$\varphi_y$ [{angle_unit}]")
    path.set_ylabel(rf"$\varphi_x$ [{angle_unit}]")
    _rescale(path, np.empty(0))


def _release(layout: _Layout) -> None:
    """Drop the trajectory's arrays from a kept layout (at MAX_SAMPLES samples its lines and
    their cached paths would hold some 20 MB until the next picture)."""
    lines = [*(line for pair in layout.curves for line in pair), layout.path_line]
    lines += [layout.start_line] + ([layout.points_line] if layout.points_line else [])
    for line in lines:
        line.set_data([], [])
    for marks in layout.marks:
        marks.set_segments([])


def _rescale(axes: Axes, marks: FloatArray) -> None:
    """Data limits from the axes' lines (and the waypoint times [s], as axvline would have
    counted them), the view autoscaled from them when next drawn."""
    axes.relim()
    if len(marks):
        axes.update_datalim(np.column_stack([marks, np.zeros_like(marks)]), updatey=False)
    axes.autoscale()
