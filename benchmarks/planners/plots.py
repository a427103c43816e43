"""The PNG figures of benchmarks.planners (matplotlib, imported when called)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.planners.setup import EQUAL_DURATION_FACTOR

__all__ = ["plot_durations", "plot_effort_duration", "plot_solve_times", "write_plots"]


def plot_durations(results: dict[str, Any], limit_set: str, path: Path) -> None:
    """Bars: the time-optimal duration of every method on every problem."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [("toppra", "time"), ("socp", "time"), ("collocation", "time"), ("ruckig", "time")]
    runs.append(("socp", "time_effort"))
    rows = {
        (r["problem"], r["method"], r["run"]): r
        for r in results["runs"]
        if r["limit_set"] == limit_set and r["status"] == "ok"
    }
    names = [p["name"] for p in results["problems"]]
    width = 0.8 / len(runs)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(names) + 2), 4.0))
    for k, (method, run) in enumerate(runs):
        values = [
            rows[(n, method, run)]["duration"] if (n, method, run) in rows else np.nan
            for n in names
        ]
        ax.bar(
            np.arange(len(names)) + (k - len(runs) / 2 + 0.5) * width,
            values,
            width,
            label=f"{method} {run}",
        )
    ax.set_xticks(np.arange(len(names)), names)
    ax.set_ylabel("duration [s]")
    ax.set_title(f"Time-optimal duration per method (limits '{limit_set}')")
    ax.legend(fontsize=8, ncol=3)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_effort_duration(results: dict[str, Any], limit_set: str, path: Path) -> None:
    """Scatter: effort against duration, both relative to the problem's toppra run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in results["runs"] if r["limit_set"] == limit_set and r["status"] == "ok"]
    top = {r["problem"]: r for r in rows if r["method"] == "toppra"}
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    markers = "osD^vP*X"
    series: dict[str, list[tuple[float, float]]] = {}
    for r in rows:
        t = top.get(r["problem"])
        if t is None:
            continue
        series.setdefault(f"{r['method']} {r['run']}", []).append(
            (r["duration"] / t["duration"], r["effort"] / t["effort"])
        )
        if r["method"] == "toppra" and r.get("slowed"):
            s = r["slowed"]
            series.setdefault("toppra slowed to T_eq", []).append(
                (s["duration"] / t["duration"], s["effort"] / t["effort"])
            )
    for k, (label, points) in enumerate(series.items()):
        xy = np.array(points)
        ax.scatter(xy[:, 0], xy[:, 1], marker=markers[k % len(markers)], label=label, alpha=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("duration / toppra duration [-]")
    ax.set_ylabel("effort / toppra effort [-]  (effort = ∫|τ|² dt)")
    ax.set_title(f"Effort against duration (limits '{limit_set}')")
    ax.axvline(EQUAL_DURATION_FACTOR, color="0.6", ls="--", lw=0.8)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_solve_times(results: dict[str, Any], path: Path) -> None:
    """Strip plot: solve time of every successful run, per method and run, log scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[float]] = {}
    for r in results["runs"]:
        if r["status"] == "ok" and r.get("solve_time"):
            groups.setdefault(f"{r['method']}\n{r['run']}", []).append(r["solve_time"])
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(groups)), 4.0))
    rng = np.random.default_rng(0)
    for k, values in enumerate(groups.values()):
        ax.scatter(k + rng.uniform(-0.15, 0.15, len(values)), values, s=16, alpha=0.8)
    ax.set_xticks(range(len(groups)), list(groups), fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("solve time [s]")
    ax.set_title("Solve time per run (each point a problem)")
    ax.grid(axis="y", alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_plots(results: dict[str, Any], out: Path) -> dict[str, str]:
    """Every plot into ``out``; {file name: caption}."""
    figures: dict[str, str] = {}
    for name in results["settings"]["limit_sets"]:
        file = f"planners_durations_{name}.png"
        plot_durations(results, name, out / file)
        figures[file] = f"Time-optimal duration per method and problem (limits '{name}')"
        file = f"planners_effort_duration_{name}.png"
        plot_effort_duration(results, name, out / file)
        figures[file] = f"Effort against duration, relative to toppra (limits '{name}')"
    plot_solve_times(results, out / "planners_solve_times.png")
    figures["planners_solve_times.png"] = "Solve time of every run"
    return figures
