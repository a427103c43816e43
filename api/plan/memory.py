"""Resident memory of a process, from Linux's ``/proc/<pid>/statm``, with the standard library
only (the solver pool, api.plan.pool, imports nothing else; psutil is not a dependency)."""

from __future__ import annotations

import os

__all__ = ["PAGE_BYTES", "resident_bytes"]

PAGE_BYTES = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096  # [B]


def resident_bytes(pid: int) -> int | None:
    """Resident memory [B] of process ``pid`` (Linux /proc), None if it is gone or unknown."""
    try:
        with open(f"/proc/{pid}/statm") as statm:
            return int(statm.read().split()[1]) * PAGE_BYTES
    except (OSError, IndexError, ValueError):
        return None
