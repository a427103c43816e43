"""The targets of ``benchmarks.replan``, one table, and their verdicts on a run's figures.

Latency ratios are to toppra's bare core at N = 1000 measured in the same run (2 shared cores).
Limit violations are judged on the plans from starts the limits can hold: a start already over
a limit (a velocity, or an acceleration whose torque is over the torque limit) is over it at
its plan's first sample, which only braking can bring back (reported apart).
Missed updates are held to 0 over FULL_UPDATES updates: a shorter run reports them, without a
verdict on that target.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["FULL_UPDATES", "TARGETS", "Target", "verdicts"]

FULL_UPDATES = 12_000  # [-] 10 simulated minutes of 50 ms ticks: the full run's length


@dataclass(frozen=True)
class Target:
    """``figure`` of ``methods`` at most ``bound``."""

    figure: str  # a key of a method's figures
    bound: float
    methods: tuple[str, ...]
    full_run: bool = False  # judged only over FULL_UPDATES updates or more


ALL = ("toppra", "ruckig", "collocation", "socp")
TARGETS = (
    Target("latency_p50_ratio", 0.5, ("toppra",)),
    Target("latency_p99_ratio", 1.0, ("toppra",)),
    Target("latency_p99_ratio", 0.5, ("ruckig",)),
    Target("latency_p99_ratio", 10.0, ("collocation",)),
    Target("discontinuities", 0, ALL),
    Target("limit_violations_held_starts", 0, ALL),
    Target("missed_updates", 0, ("toppra", "ruckig"), full_run=True),
)


def verdicts(methods: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per target and method run: the figure, its bound, and ``met`` (True, False, or
    None where the run was too short to judge it, or the figure was not measured)."""
    rows = []
    for target in TARGETS:
        for name in target.methods:
            if name not in methods:
                continue
            value = methods[name].get(target.figure)
            judged = value is not None and (
                not target.full_run or methods[name]["updates"] >= FULL_UPDATES
            )
            rows.append(
                {
                    "method": name,
                    "figure": target.figure,
                    "value": value,
                    "bound": target.bound,
                    "full_run": target.full_run,
                    "met": (value <= target.bound) if judged else None,
                }
            )
    return rows
