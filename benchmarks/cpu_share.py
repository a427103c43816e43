"""The machine's CPU time over an interval by what it went to, from Linux's ``/proc/stat``.

On a virtual machine the hypervisor may run other guests on the cores this one was given:
``steal`` is the time a core of ours was ready to run and was not (``man 5 proc``). A latency
measured while steal is high says as much about the host as about the service, so the
benchmarks that time a loop report it beside their figures. ``busy`` is the time the cores ran
our processes (user, nice, system, irq, softirq), ``idle`` the rest (idle, iowait); the three
are shares of all the cores' time over the interval and sum to 1.

``cpu_times()`` reads the counters (None where there is no ``/proc/stat``);
``cpu_shares(before, after)`` gives the shares between two readings.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["FIELDS", "PROC_STAT", "cpu_shares", "cpu_times"]

PROC_STAT = Path("/proc/stat")
# the first eight counters of its "cpu" line (all cores), in clock ticks
FIELDS = ("user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal")
BUSY = ("user", "nice", "system", "irq", "softirq")
IDLE = ("idle", "iowait")


def cpu_times(path: Path = PROC_STAT) -> tuple[int, ...] | None:
    """The counters FIELDS of all the cores [clock ticks], or None without ``path``."""
    try:
        line = path.read_text().splitlines()[0]
    except (OSError, IndexError):
        return None
    name, *values = line.split()
    if name != "cpu" or len(values) < len(FIELDS):
        return None
    return tuple(int(v) for v in values[: len(FIELDS)])


def cpu_shares(
    before: tuple[int, ...] | None, after: tuple[int, ...] | None
) -> dict[str, float] | None:
    """``busy``, ``steal`` and ``idle`` [-] of the cores' time between two readings of
    ``cpu_times``; None if either is None or no time passed."""
    if before is None or after is None:
        return None
    spent = dict(zip(FIELDS, (b - a for a, b in zip(before, after, strict=True)), strict=True))
    total = sum(spent.values())
    if total <= 0:
        return None
    return {
        "busy": sum(spent[k] for k in BUSY) / total,
        "steal": spent["steal"] / total,
        "idle": sum(spent[k] for k in IDLE) / total,
    }
