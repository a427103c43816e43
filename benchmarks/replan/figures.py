"""The figure of ``benchmarks.replan``: the first seconds of one method's closed loop.

Left, the platform-orientation plane: the target's walk (one dot a tick), each plan received
(thin, where it would have gone), the reference actually followed (the plans as spliced) and the
executed motion (both by forward kinematics of the actuator angles). Right, the applied torques
against their limits over time, with the feedforward part, and the velocities against theirs.
matplotlib is imported here only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.replan.loop import LoopRecord
from benchmarks.replan.task import method_limits
from planner.model.kinematics import forward_kinematics
from planner.model.mechanism import TABLE1

__all__ = ["FIGURE", "write_figure"]

FIGURE = "replan.png"
COLORS = ("tab:blue", "tab:orange")  # actuator 1, actuator 2


def write_figure(record: LoopRecord, seconds: float, out: Path) -> dict[str, str]:
    """The figure of ``record``'s first ``seconds`` [s] into ``out``; {file name: caption}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = record.time < seconds
    t = record.time[rows]
    ticks = [u.t for u in record.updates if u.t < seconds]
    limits = method_limits(record.method)
    fig = plt.figure(figsize=(12, 6))
    plane = fig.add_subplot(1, 2, 1)
    for _, orientation in record.plans:
        plane.plot(*np.degrees(orientation).T, color="0.8", lw=0.6)
    plane.plot([], [], color="0.8", lw=0.6, label="each plan received")
    followed = forward_kinematics(record.theta_ref[rows], TABLE1, field="reference")
    executed = forward_kinematics(record.theta[rows], TABLE1, field="executed")
    plane.plot(*np.degrees(followed).T, color="tab:blue", lw=1.2, label="reference followed")
    plane.plot(*np.degrees(executed).T, "--", color="tab:orange", lw=1.0, label="executed")
    plane.plot(
        *np.degrees(record.targets[: len(ticks)]).T, ".:", color="tab:red", ms=3, lw=0.5,
        label="target (one a tick)",
    )  # fmt: skip
    plane.set_xlabel("phi_y [deg]")
    plane.set_ylabel("phi_x [deg]")
    plane.set_aspect("equal", adjustable="datalim")
    plane.set_title(f"{record.method}: the first {seconds:g} s, re-planned every tick")
    plane.legend(fontsize="small")
    torque = fig.add_subplot(2, 2, 2)
    rate = fig.add_subplot(2, 2, 4, sharex=torque)
    for i, color in enumerate(COLORS):
        torque.plot(t, record.torque[rows, i], color=color, lw=0.8, label=f"tau{i + 1} applied")
        torque.plot(t, record.feedforward[rows, i], ":", color=color, lw=0.8,
                    label=f"tau{i + 1} feedforward")  # fmt: skip
        rate.plot(t, record.theta_dot[rows, i], color=color, lw=0.8, label=f"theta{i + 1}_dot")
    for ax, limit in ((torque, limits["torque"][0]), (rate, limits["velocity"][0])):
        for sign in (-1, 1):
            ax.axhline(sign * limit, color="k", ls="--", lw=0.8)
    torque.set_ylabel("torque [N m] (limits dashed)")
    rate.set_ylabel("actuator rate [rad/s] (limits dashed)")
    rate.set_xlabel("t [s]")
    torque.legend(fontsize="x-small", ncol=2)
    rate.legend(fontsize="x-small", ncol=2)
    fig.tight_layout()
    fig.savefig(out / FIGURE, dpi=100)
    plt.close(fig)
    return {
        FIGURE: f"{record.method}, the first {seconds:g} s: target, plans, reference and "
        "executed motion in the platform plane; torques and rates against their limits"
    }
