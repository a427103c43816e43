"""The figures of ``benchmarks.simulate``: tracking error against time (both controllers and
open loop) and torque ours vs MuJoCo, one panel per motion. matplotlib is imported here only."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["TORQUE_FIGURE", "TRACKING_FIGURE", "write_figures"]

TRACKING_FIGURE = "simulate_tracking.png"
TORQUE_FIGURE = "simulate_torque.png"
ERROR_FLOOR = 1e-12  # [rad] plotted in place of an exact zero on the log axis


def write_figures(series: dict[str, dict[str, np.ndarray]], out: Path) -> dict[str, str]:
    """Both figures into ``out``; returns {file name: caption}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(series)
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.4 * len(names)), squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        s = series[name]
        for key, label in (
            ("error_pd_only", "PD only"),
            ("error_feedforward", "PD + our torques"),
            ("error_open_loop", "our torques only"),
        ):
            ax.semilogy(s["time"], np.maximum(s[key], ERROR_FLOOR), label=label)
        ax.set_title(name)
        ax.set_ylabel("orientation error [rad]")
        ax.legend(fontsize="small")
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / TRACKING_FIGURE, dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.4 * len(names)), squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        s = series[name]
        for i, color in ((0, "tab:blue"), (1, "tab:orange")):
            ax.plot(s["id_time"], s["torque_ours"][:, i], color=color, label=f"tau{i + 1} ours")
            ax.plot(
                s["id_time"], s["torque_mujoco"][:, i], "x", color=color, markersize=3,
                markevery=max(1, len(s["id_time"]) // 40), label=f"tau{i + 1} MuJoCo",
            )  # fmt: skip
            ax.plot(
                s["id_time"], s["torque_paper"][:, i], ":", color=color, label=f"tau{i + 1} paper"
            )
        ax.set_title(name)
        ax.set_ylabel("torque [N m]")
        ax.legend(fontsize="x-small", ncol=3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / TORQUE_FIGURE, dpi=100)
    plt.close(fig)
    return {
        TRACKING_FIGURE: "Tracking error in MuJoCo: PD only, PD with our torques, torques only",
        TORQUE_FIGURE: "Actuator torques: ours (rigid_body, lines), MuJoCo's (x), paper model (:)",
    }
