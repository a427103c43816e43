"""The figures of ``benchmarks.paper``: the paper's Figs. 4-18 and the optimal plans, as PNG.

Angles and their rates in degrees, as the paper plots them; torques in N m. Every figure is
drawn with ``planner.plotting`` (its own Agg figure, no pyplot).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from benchmarks.paper.replay import (
    FD_STEPS,
    MOTIONS,
    PAPER_PEAK_ACCELERATION,
    QUICK_FD_STEPS,
    Replay,
    time_grid,
    unsigned_theta2,
)
from benchmarks.paper.workspace import WorkspaceMap
from planner.model.dynamics import MODEL_NAMES
from planner.model.kinematics import forward_kinematics
from planner.model.mechanism import TABLE1, Mechanism
from planner.plotting import ACTUATOR_COLORS, figure_png, new_figure, plot_trajectory
from planner.trajectory import Limits, Trajectory

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["FIGURES", "QUICK_FIGURES", "write_figures"]

FloatArray = NDArray[np.float64]
DEG = 180.0 / np.pi  # [deg/rad]
SIZE = (900, 560)  # [pixel] one-panel figure
TALL = (900, 900)  # [pixel] two-panel figure
PLAN_PERIOD = 2e-3  # [s] resampling of the optimal plans' pictures
MODEL_STYLE: dict[str, dict[str, Any]] = {
    "rigid_body": {"linewidth": 1.8},
    "paper": {"linewidth": 1.0, "alpha": 0.9},
}
MODEL_LABEL = {"rigid_body": "rigid body", "paper": "paper eq. 28 (corrected)"}
PLATFORM_LABELS = (r"$\varphi_y$", r"$\varphi_x$")
ACTUATOR_LABELS = (r"$\theta_1$", r"$\theta_2$")
CONDITION_CLIP = 20.0  # the colour scale of Fig. 18 saturates at this condition number

FIGURES: dict[str, str] = {
    "fig04_eq29_platform.png": "Fig. 4: eq. 29, platform angles phi_y, phi_x [deg]",
    "fig05_eq29_actuators.png": "Fig. 5: eq. 29, actuator angles theta1, theta2 [deg]",
    "fig06_eq29_platform_velocity.png": "Fig. 6: eq. 29, platform angular velocity [deg/s]",
    "fig07_eq29_platform_acceleration.png": (
        "Fig. 7: eq. 29, platform angular acceleration [deg/s^2]"
    ),
    "fig08_eq29_actuator_velocity.png": "Fig. 8: eq. 29, actuator velocities [deg/s]",
    "fig09_eq29_actuator_acceleration.png": "Fig. 9: eq. 29, actuator accelerations [deg/s^2]",
    "fig10_eq29_torque_actuator1.png": (
        "Fig. 10: eq. 29, actuator 1 torque with (dashed) and without (solid) gravity, both "
        "models and eq. 28 as printed [N m]"
    ),
    "fig11_eq29_torque_actuator2.png": "Fig. 11: eq. 29, actuator 2 torque, as Fig. 10 [N m]",
    "fig12_eq30_actuators.png": (
        "Fig. 12: eq. 30, actuator angles [deg], with theta2 from the unsigned arccos of eq. 14"
    ),
    "fig13_eq30_forward_kinematics.png": (
        "Fig. 13: eq. 30, desired orientation and forward kinematics of Fig. 12's angles [deg]"
    ),
    "fig14_eq30_actuator_velocity.png": (
        "Fig. 14: eq. 30, actuator velocities [deg/s], exact and the paper's way"
    ),
    "fig15_eq30_actuator_acceleration.png": (
        "Fig. 15: eq. 30, actuator accelerations [deg/s^2]: exact (top), the paper's way at "
        "several finite-difference steps (bottom)"
    ),
    "fig16_eq30_torque_actuator1.png": "Fig. 16: eq. 30, actuator 1 torque, as Fig. 10 [N m]",
    "fig17_eq30_torque_actuator2.png": "Fig. 17: eq. 30, actuator 2 torque, as Fig. 10 [N m]",
    "fig18_condition_number.png": (
        "Fig. 18: condition number of J over the +-20 deg square, unreachable poses masked"
    ),
    "eq30_platform.png": "(not in the paper) eq. 30, platform angles, velocity, acceleration",
    "opt_eq29_time_optimal.png": "(a) eq. 29 path, time-optimal, rest to rest (toppra)",
    "opt_eq30_time_optimal.png": "(a) eq. 30 path, time-optimal, rest to rest (toppra)",
    "opt_eq29_min_effort.png": "(b) eq. 29 endpoints, minimum effort in 2 s (collocation)",
    "opt_eq30_min_effort.png": "(b) eq. 30 waypoints, minimum effort in 2 s (collocation)",
}
QUICK_FIGURES = (
    "fig15_eq30_actuator_acceleration.png",
    "fig18_condition_number.png",
    "opt_eq30_time_optimal.png",
)


def _axes_time(axes: Axes, ylabel: str) -> None:
    axes.set_xlabel("time [s]")
    axes.set_ylabel(ylabel)
    axes.grid(True, alpha=0.3)
    axes.legend(loc="best", fontsize="small")


def _pair_plot(
    t: FloatArray, values: FloatArray, labels: Sequence[str], ylabel: str, title: str
) -> bytes:
    figure = new_figure(SIZE)
    axes = figure.add_subplot()
    for i in range(2):
        axes.plot(t, values[:, i], color=ACTUATOR_COLORS[i], label=labels[i])
    axes.set_title(title)
    _axes_time(axes, ylabel)
    return figure_png(figure)


def _torque_plot(rp: Replay, actuator: int, title: str) -> bytes:
    figure = new_figure(SIZE)
    axes = figure.add_subplot()
    i = actuator - 1
    colors = {"rigid_body": ACTUATOR_COLORS[i], "paper": "tab:green"}
    for model in MODEL_NAMES:
        for gravity, style in ((True, "--"), (False, "-")):
            axes.plot(
                rp.time, rp.torque[(model, gravity)][:, i], style, color=colors[model],
                label=f"T{actuator}_{int(gravity)}g, {MODEL_LABEL[model]}", **MODEL_STYLE[model],
            )  # fmt: skip
    axes.plot(
        rp.time, rp.printed_torque[True][:, i], ":", color="0.4", linewidth=1.2,
        label=f"T{actuator}_1g, eq. 28 as printed",
    )  # fmt: skip
    axes.set_title(title)
    _axes_time(axes, "torque [N m]")
    return figure_png(figure)


def _forward_kinematics_plot(rp: Replay, mech: Mechanism) -> bytes:
    fk = forward_kinematics(rp.theta, mech)
    figure = new_figure(TALL)
    top, bottom = figure.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    every = max(1, len(rp.time) // 40)
    for j in range(2):
        top.plot(rp.time, rp.phi[:, j] * DEG, color=ACTUATOR_COLORS[j],
                 label=f"{PLATFORM_LABELS[j]} desired (eq. 30)")  # fmt: skip
        top.plot(rp.time[::every], fk[::every, j] * DEG, "o", color=ACTUATOR_COLORS[j],
                 markersize=4, fillstyle="none",
                 label=f"{PLATFORM_LABELS[j]} forward kinematics")  # fmt: skip
        bottom.plot(rp.time, (fk[:, j] - rp.phi[:, j]) * DEG, color=ACTUATOR_COLORS[j],
                    label=PLATFORM_LABELS[j])  # fmt: skip
    top.set_title("eq. 30: forward kinematics of the inverse-kinematic actuator angles")
    top.set_ylabel("platform angle [deg]")
    top.grid(True, alpha=0.3)
    top.legend(loc="best", fontsize="small")
    _axes_time(bottom, "FK - desired [deg]")
    return figure_png(figure)


def _paper_way(
    rp: Replay, steps: Sequence[float], mech: Mechanism
) -> list[tuple[float, FloatArray, FloatArray, FloatArray]]:
    out = []
    for step in steps:
        t = time_grid(step)
        theta2 = unsigned_theta2(MOTIONS[rp.name][0](t)[0], mech)[0]
        velocity = np.gradient(theta2, t, edge_order=2)
        out.append((step, t, velocity, np.gradient(velocity, t, edge_order=2)))
    return out


def _velocity_plot(rp: Replay, step: float, mech: Mechanism) -> bytes:
    figure = new_figure(SIZE)
    axes = figure.add_subplot()
    for i in range(2):
        axes.plot(rp.time, rp.theta_dot[:, i] * DEG, color=ACTUATOR_COLORS[i],
                  label=f"{ACTUATOR_LABELS[i]} exact")  # fmt: skip
    ((_, t, velocity, _),) = _paper_way(rp, [step], mech)
    axes.plot(t, velocity * DEG, ":", color="k", linewidth=1.2,
              label=rf"$\theta_2$ unsigned eq. 14, differences at {step * 1e3:g} ms")  # fmt: skip
    axes.set_title("eq. 30: actuator velocities")
    _axes_time(axes, "velocity [deg/s]")
    return figure_png(figure)


def _acceleration_plot(
    rp: Replay, steps: Sequence[float], paper_peak: float, mech: Mechanism
) -> bytes:
    figure = new_figure(TALL)
    top, bottom = figure.subplots(2, 1, sharex=True)
    for i in range(2):
        top.plot(rp.time, rp.theta_ddot[:, i] * DEG, color=ACTUATOR_COLORS[i],
                 label=f"{ACTUATOR_LABELS[i]} exact")  # fmt: skip
    for sign in (1, -1):
        top.axhline(sign * paper_peak * DEG, color="tab:red", linestyle="--", linewidth=1.0,
                    label="paper: 248 deg/s²" if sign > 0 else None)  # fmt: skip
    top.set_title("eq. 30: actuator accelerations, exact (J phi_ddot + H[phi_dot, phi_dot])")
    top.set_ylabel("acceleration [deg/s²]")
    top.grid(True, alpha=0.3)
    top.legend(loc="best", fontsize="small")
    for step, t, _, acceleration in _paper_way(rp, steps, mech):
        bottom.plot(t, acceleration * DEG, linewidth=1.0, label=f"step {step * 1e3:g} ms")
    bottom.set_yscale("symlog", linthresh=300.0)
    bottom.set_title(
        r"the paper's way: $\theta_2$ = unsigned arccos (eqs. 13-14), differenced twice"
    )
    _axes_time(bottom, "acceleration [deg/s²]")
    return figure_png(figure)


def _condition_plot(ws: WorkspaceMap, replays: dict[str, Replay]) -> bytes:
    from matplotlib.colors import LogNorm

    figure = new_figure(TALL)
    axes = figure.add_subplot()
    axes.set_facecolor("0.8")  # unreachable poses: the masked cells show the background
    cond = np.ma.masked_invalid(ws.condition)
    mesh = axes.pcolormesh(
        ws.phi_y * DEG, ws.phi_x * DEG, cond, shading="nearest", cmap="viridis",
        norm=LogNorm(vmin=1.0, vmax=CONDITION_CLIP),
    )  # fmt: skip
    bar = figure.colorbar(mesh, ax=axes, extend="max")
    bar.set_label(f"condition number of J (2-norm; colour saturates at {CONDITION_CLIP:g})")
    levels = [1.5, 2.0, 3.0, 5.0, 10.0]
    lines = axes.contour(ws.phi_y * DEG, ws.phi_x * DEG, cond, levels=levels, colors="w",
                         linewidths=0.6)  # fmt: skip
    axes.clabel(lines, fontsize="small", fmt="%g")
    for name, style in (("eq29", "r-"), ("eq30", "m-")):
        rp = replays[name]
        axes.plot(rp.phi[:, 0] * DEG, rp.phi[:, 1] * DEG, style, linewidth=1.5,
                  label=f"{name} motion")  # fmt: skip
    axes.set_xlabel(r"$\varphi_y$ [deg]")
    axes.set_ylabel(r"$\varphi_x$ [deg]")
    axes.set_aspect("equal")
    axes.set_title("condition number over the workspace (grey: unreachable)")
    axes.legend(loc="upper right", fontsize="small")
    return figure_png(figure)


def _platform_plot(rp: Replay) -> bytes:
    figure = new_figure(TALL)
    rows = figure.subplots(3, 1, sharex=True)
    for axes, values, unit in zip(
        rows, (rp.phi, rp.phi_dot, rp.phi_ddot), ("deg", "deg/s", "deg/s²"), strict=True
    ):
        for j in range(2):
            axes.plot(rp.time, values[:, j] * DEG, color=ACTUATOR_COLORS[j],
                      label=PLATFORM_LABELS[j])  # fmt: skip
        axes.set_ylabel(f"[{unit}]")
        axes.grid(True, alpha=0.3)
    rows[0].legend(loc="best", fontsize="small")
    rows[0].set_title(f"{rp.name}: platform angle, velocity, acceleration")
    rows[-1].set_xlabel("time [s]")
    return figure_png(figure)


def _plan_plot(trajectory: Trajectory, limits: Limits, title: str) -> bytes:
    return plot_trajectory(
        trajectory.resample(PLAN_PERIOD), limits, trajectory.waypoint_times, angle_unit="deg",
        title=title,
    )  # fmt: skip


def _plan_maker(trajectory: Trajectory, limits: Limits, title: str) -> Callable[[], bytes]:
    return lambda: _plan_plot(trajectory, limits, title)


def write_figures(
    out: Path,
    replays: dict[str, Replay],
    ws: WorkspaceMap,
    plans: dict[str, tuple[dict[str, Trajectory], dict[str, Limits]]],
    quick: bool,
    mech: Mechanism = TABLE1,
) -> dict[str, str]:
    """Write the figures into ``out``; their file names and captions."""
    e29, e30 = replays["eq29"], replays["eq30"]
    steps = QUICK_FD_STEPS if quick else FD_STEPS
    makers: dict[str, Callable[[], bytes]] = {
        "fig04_eq29_platform.png": lambda: _pair_plot(
            e29.time, e29.phi * DEG, PLATFORM_LABELS, "platform angle [deg]", "eq. 29: platform"),
        "fig05_eq29_actuators.png": lambda: _pair_plot(
            e29.time, e29.theta * DEG, ACTUATOR_LABELS, "actuator angle [deg]",
            "eq. 29: actuator angles (inverse kinematics)"),
        "fig06_eq29_platform_velocity.png": lambda: _pair_plot(
            e29.time, e29.phi_dot * DEG, PLATFORM_LABELS, "platform angular velocity [deg/s]",
            "eq. 29: platform angular velocity"),
        "fig07_eq29_platform_acceleration.png": lambda: _pair_plot(
            e29.time, e29.phi_ddot * DEG, PLATFORM_LABELS,
            "platform angular acceleration [deg/s²]", "eq. 29: platform angular acceleration"),
        "fig08_eq29_actuator_velocity.png": lambda: _pair_plot(
            e29.time, e29.theta_dot * DEG, ACTUATOR_LABELS, "actuator velocity [deg/s]",
            "eq. 29: actuator velocities"),
        "fig09_eq29_actuator_acceleration.png": lambda: _pair_plot(
            e29.time, e29.theta_ddot * DEG, ACTUATOR_LABELS, "actuator acceleration [deg/s²]",
            "eq. 29: actuator accelerations"),
        "fig10_eq29_torque_actuator1.png": lambda: _torque_plot(e29, 1, "eq. 29: actuator 1"),
        "fig11_eq29_torque_actuator2.png": lambda: _torque_plot(e29, 2, "eq. 29: actuator 2"),
        "fig12_eq30_actuators.png": lambda: _actuator_angles_plot(e30, mech),
        "fig13_eq30_forward_kinematics.png": lambda: _forward_kinematics_plot(e30, mech),
        "fig14_eq30_actuator_velocity.png": lambda: _velocity_plot(e30, steps[0], mech),
        "fig15_eq30_actuator_acceleration.png": lambda: _acceleration_plot(
            e30, steps, PAPER_PEAK_ACCELERATION, mech),
        "fig16_eq30_torque_actuator1.png": lambda: _torque_plot(e30, 1, "eq. 30: actuator 1"),
        "fig17_eq30_torque_actuator2.png": lambda: _torque_plot(e30, 2, "eq. 30: actuator 2"),
        "fig18_condition_number.png": lambda: _condition_plot(ws, replays),
        "eq30_platform.png": lambda: _platform_plot(e30),
    }  # fmt: skip
    for name in ("eq29", "eq30"):
        trajectories, limits = plans[name]
        for key, label, kind in (
            ("time_rest_to_rest_toppra", "time_optimal", "time"),
            ("min_effort", "min_effort", "effort"),
        ):
            trajectory = trajectories.get(key)
            if trajectory is None:
                continue
            title = (
                f"{name} path: {label.replace('_', ' ')} ({trajectory.method}), "
                f"{trajectory.duration:.3f} s, limits dashed"
            )
            makers[f"opt_{name}_{label}.png"] = _plan_maker(trajectory, limits[kind], title)
    written: dict[str, str] = {}
    for file, make in makers.items():
        if quick and file not in QUICK_FIGURES:
            continue
        (out / file).write_bytes(make())
        written[file] = FIGURES[file]
    return written


def _actuator_angles_plot(rp: Replay, mech: Mechanism) -> bytes:
    figure = new_figure(SIZE)
    axes = figure.add_subplot()
    for i in range(2):
        axes.plot(rp.time, rp.theta[:, i] * DEG, color=ACTUATOR_COLORS[i],
                  label=f"{ACTUATOR_LABELS[i]} (closed form, atan2)")  # fmt: skip
    axes.plot(rp.time, unsigned_theta2(rp.phi, mech)[0] * DEG, ":", color="k", linewidth=1.2,
              label=r"$\theta_2$ from the unsigned arccos of eq. 14")  # fmt: skip
    axes.set_title("eq. 30: actuator angles (inverse kinematics)")
    _axes_time(axes, "actuator angle [deg]")
    return figure_png(figure)
