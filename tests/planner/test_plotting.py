"""planner.plotting: PNG bytes of the expected size, valid input only, matplotlib imported late."""

from __future__ import annotations

import io
import subprocess
import sys
import threading

import numpy as np
import pytest
from PIL import Image

from planner import InvalidInput, plotting
from planner.model.dynamics import actuator_torque
from planner.model.kinematics import actuator_rates, differential_kinematics
from planner.paper_motions import EQ29_WAYPOINTS, eq30
from planner.planning import plan
from planner.plotting import (
    DEFAULT_SIZE,
    AngleUnit,
    clear_layouts,
    encode_png,
    figure_png,
    new_figure,
    plot_trajectory,
)
from planner.problem import PlanInput
from planner.trajectory import Limits, TrajectorySample

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
LIMITS = Limits(torque=(1.5, 1.6), velocity=(1.0, 1.1), acceleration=(5.0, 5.0))


def eq30_sample(count: int = 201) -> TrajectorySample:
    t = np.linspace(0.0, 2.0, count)
    phi, phi_dot, phi_ddot = eq30(t)
    state = differential_kinematics(phi)
    theta_dot, theta_ddot = actuator_rates(state, phi_dot, phi_ddot)
    torque = actuator_torque(phi, phi_dot, phi_ddot)
    return TrajectorySample(t, phi, phi_dot, phi_ddot, state.theta, theta_dot, theta_ddot, torque)


def decode(png: bytes) -> np.ndarray:
    assert png.startswith(PNG_SIGNATURE)
    with Image.open(io.BytesIO(png)) as image:
        assert image.format == "PNG"
        return np.asarray(image.convert("RGB"))


@pytest.mark.parametrize("unit", ["rad", "deg"])
def test_png_decodes_at_the_default_size(unit: AngleUnit) -> None:
    pixels = decode(
        plot_trajectory(eq30_sample(), LIMITS, [0.0, 1.0, 2.0], angle_unit=unit, title="eq. 30")
    )
    width, height = DEFAULT_SIZE
    assert pixels.shape == (height, width, 3)
    assert pixels.std() > 10  # something is drawn on the white background


def test_size_is_in_pixels() -> None:
    pixels = decode(plot_trajectory(eq30_sample(), None, None, size=(640, 480)))
    assert pixels.shape == (480, 640, 3)


def test_limits_and_waypoints_are_drawn() -> None:
    sample = eq30_sample()
    bare = decode(plot_trajectory(sample, None, None))
    marked = decode(plot_trajectory(sample, LIMITS, [0.5, 1.5], waypoints=np.zeros((1, 2))))
    assert bare.shape == marked.shape
    assert np.mean(np.any(bare != marked, axis=2)) > 0.001


def test_planned_trajectory_plots() -> None:
    limits = Limits(torque=(1.0, 1.0), velocity=(1.0, 1.0))
    trajectory = plan(PlanInput(EQ29_WAYPOINTS, limits))
    png = plot_trajectory(
        trajectory.resample(0.01), limits, trajectory.waypoint_times, angle_unit="deg",
        waypoints=EQ29_WAYPOINTS,
    )  # fmt: skip
    assert decode(png).shape == (DEFAULT_SIZE[1], DEFAULT_SIZE[0], 3)


def test_figure_helpers_keep_the_pixel_size() -> None:
    figure = new_figure((300, 200))
    figure.add_subplot().plot([0, 1], [1, 0])
    assert decode(figure_png(figure)).shape == (200, 300, 3)


def test_a_reused_layout_draws_what_a_new_figure_draws() -> None:
    """The cached figure, after a different picture (other unit, limits, waypoints, title),
    gives the very bytes of a figure built anew for the same trajectory."""
    sample = eq30_sample()
    other = eq30_sample(57)
    picture = {
        "limits": LIMITS,
        "waypoint_times": [0.0, 0.7, 2.0],
        "angle_unit": "deg",
        "title": "eq. 30",
    }
    clear_layouts()
    fresh = plot_trajectory(sample, **picture)  # type: ignore[arg-type]
    plot_trajectory(
        other, Limits((3.0, 3.0), (5.0, 5.0), (50.0, 50.0)), [0.1, 0.2, 0.3, 1.9],
        angle_unit="rad", title="other",
    )  # fmt: skip
    assert plot_trajectory(sample, **picture) == fresh  # type: ignore[arg-type]


def test_layouts_per_structure_are_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    """One layout per (size, bounds present, waypoints present), at most CACHED_LAYOUTS kept
    per thread; pictures of other structures in between leave a picture's bytes unchanged."""
    monkeypatch.setattr(plotting, "CACHED_LAYOUTS", 1)
    monkeypatch.setattr(plotting, "CACHED_PIXELS", 300 * 200)
    sample = eq30_sample(41)
    clear_layouts()
    first = plot_trajectory(sample, LIMITS, [1.0], size=(300, 200))
    plot_trajectory(sample, None, None, size=(300, 200))
    assert len(plotting._CACHE.layouts) == 1
    assert plot_trajectory(sample, LIMITS, [1.0], size=(300, 200)) == first
    plot_trajectory(sample, LIMITS, [1.0], size=(301, 200))  # too large to keep
    assert len(plotting._CACHE.layouts) == 1


def test_threads_draw_their_own_figures() -> None:
    samples = [eq30_sample(count) for count in (61, 83)]
    clear_layouts()
    alone = [plot_trajectory(s, LIMITS, [0.5], size=(300, 200)) for s in samples]
    together: list[bytes] = [b"", b""]

    def draw(k: int) -> None:
        together[k] = plot_trajectory(samples[k], LIMITS, [0.5], size=(300, 200))

    threads = [threading.Thread(target=draw, args=(k,)) for k in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert together == alone


def test_encode_png_is_lossless() -> None:
    pixels = np.random.default_rng(9).integers(0, 256, (37, 53, 4), dtype=np.uint8)
    png = encode_png(pixels, dpi=100)
    with Image.open(io.BytesIO(png)) as image:
        assert image.mode == "RGBA"
        assert image.info["dpi"] == pytest.approx((100, 100), abs=0.01)
        np.testing.assert_array_equal(np.asarray(image), pixels)
    with pytest.raises(InvalidInput):
        encode_png(pixels[..., :3])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"angle_unit": "grad"}, "angle_unit"),
        ({"size": (0, 100)}, "size"),
        ({"size": (100.5, 100)}, "size"),
        ({"waypoint_times": [[0.0]]}, "waypoint_times"),
        ({"waypoints": np.zeros((3, 3))}, "waypoints"),
    ],
)
def test_invalid_arguments_name_the_field(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(InvalidInput) as error:
        plot_trajectory(eq30_sample(), **kwargs)  # type: ignore[arg-type]
    assert error.value.field == field


def test_sample_shapes_are_checked() -> None:
    sample = eq30_sample()
    broken = TrajectorySample(
        sample.time, sample.phi, sample.phi_dot, sample.phi_ddot, sample.theta,
        sample.theta_dot, sample.theta_ddot, sample.torque[:-1],
    )  # fmt: skip
    with pytest.raises(InvalidInput, match=r"sample\.torque"):
        plot_trajectory(broken)


def no_matplotlib_after(imports: str) -> subprocess.CompletedProcess[str]:
    code = f"import sys, {imports}; assert 'matplotlib' not in sys.modules, 'imported'"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)


def test_importing_planner_and_plotting_does_not_import_matplotlib() -> None:
    result = no_matplotlib_after("planner, planner.plotting, planner.trajectory")
    assert result.returncode == 0, result.stderr


def test_importing_the_planners_does_not_import_matplotlib() -> None:
    # planner.planning imports each method's module on first use (toppra's imports pyplot)
    result = no_matplotlib_after("planner, planner.planning")
    assert result.returncode == 0, result.stderr
