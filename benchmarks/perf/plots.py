"""The log-log figures of ``benchmarks.perf`` (``write_plots``): perf_toppra.png (ours against
the toppra-package baseline), perf_scaling.png (socp, collocation, ruckig) and perf_service.png
(throughput and latency against concurrent clients). Matplotlib is imported when called.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.perf.report import exponent_text as _exp

__all__ = ["write_plots"]


def _loglog(ax: Any, x: Sequence[float], y: Sequence[float], label: str, marker: str) -> None:
    """A log-log line, with plain numbers at the x ticks (the sizes) and no minor labels."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.loglog(x, y, marker=marker, label=label)
    ax.set_xticks(list(x))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())


def write_plots(results: dict[str, Any], out: Path) -> dict[str, str]:
    """The log-log scaling plots; {file name: caption}."""
    import matplotlib

    matplotlib.use("Agg")  # files only: the helpers draw with pyplot, no display
    figures: dict[str, str] = {}
    top = results.get("toppra")
    if top:
        _plot_toppra(top, out / "perf_toppra.png")
        figures["perf_toppra.png"] = "toppra: solve time against gridpoints, ours and baseline"
    panels = [k for k in ("socp", "collocation", "ruckig") if (results.get(k) or {}).get("rows")]
    if panels:
        _plot_scaling(results, panels, out / "perf_scaling.png")
        figures["perf_scaling.png"] = "Scaling of socp, collocation and ruckig (log-log)"
    svc = results.get("service")
    if svc and svc["levels"]:
        _plot_service(svc, out / "perf_service.png")
        figures["perf_service.png"] = "Service throughput and latency against concurrent clients"
    return figures


def _plot_toppra(top: dict[str, Any], file: Path) -> None:
    """One TOPP-RA solve against gridpoints, ours and the toppra-package baseline, into ``file``."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    n = [r["gridpoints"] for r in top["rows"]]
    _loglog(
        ax,
        n,
        [r["ours_median"] for r in top["rows"]],
        f"ours (exponent {_exp(top['ours_exponent'])})",
        "o",
    )
    _loglog(
        ax,
        n,
        [r["baseline_median"] for r in top["rows"]],
        f"toppra JointTorqueConstraint baseline (exponent {_exp(top['baseline_exponent'])})",
        "s",
    )
    ax.set_xlabel("gridpoints N")
    ax.set_ylabel("time of one solve [s]")
    ax.set_title("toppra: one TOPP-RA solve, ours against the package baseline")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


def _plot_scaling(results: dict[str, Any], panels: list[str], file: Path) -> None:
    """One log-log panel per method of ``panels`` (socp, collocation, ruckig), into ``file``."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.8), squeeze=False)
    for ax, key in zip(axes[0], panels, strict=True):
        data = results[key]
        rows = data["rows"]
        if key == "socp":
            _loglog(
                ax,
                [r["gridpoints"] for r in rows],
                [r["median"] for r in rows],
                f"solve_socp (exponent {_exp(data['exponent'])})",
                "o",
            )
            ax.set_xlabel("gridpoints N")
            ax.set_ylabel("time [s]")
        elif key == "collocation":
            x = [r["intervals"] for r in rows]
            _loglog(
                ax,
                x,
                [r["warm_median"] for r in rows],
                f"warm (exponent {_exp(data['warm_exponent'])})",
                "o",
            )
            _loglog(ax, x, [r["first_call"] for r in rows], "first call, with NLP build", "s")
            ax.set_xlabel("collocation intervals")
            ax.set_ylabel("time [s]")
        else:
            x = [r["segments"] for r in rows]
            _loglog(
                ax,
                x,
                [r["median"] for r in rows],
                f"whole plan (exponent {_exp(data['exponent'])})",
                "o",
            )
            _loglog(ax, x, [r["per_segment"] for r in rows], "per segment", "s")
            ax.set_xlabel("segments (waypoints - 1)")
            ax.set_ylabel("time [s]")
        ax.set_title(key)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


def _plot_service(svc: dict[str, Any], file: Path) -> None:
    """Throughput and latency of the service against concurrent clients, into ``file``."""
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(8.5, 3.6))
    c = [lv["clients"] for lv in svc["levels"]]
    a1.plot(c, [lv["throughput"] for lv in svc["levels"]], "o-")
    a1.set_xscale("log", base=2)
    a1.set_xlabel("concurrent clients")
    a1.set_ylabel("throughput [req/s]")
    a2.loglog(c, [lv["p50"] for lv in svc["levels"]], "o-", label="p50")
    a2.loglog(c, [lv["p99"] for lv in svc["levels"]], "s-", label="p99")
    a2.set_xscale("log", base=2)
    a2.set_xlabel("concurrent clients")
    a2.set_ylabel("latency [s]")
    a2.legend(fontsize=8)
    for ax in (a1, a2):
        ax.grid(alpha=0.3, which="both")
    fig.suptitle("The service under load (loopback)")
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)
