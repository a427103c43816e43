"""Where the project keeps what it builds once per machine: ``SPM_CACHE_DIR`` when set, else
``$XDG_CACHE_HOME/spm-planner``, else ``~/.cache/spm-planner`` (docs/operations.md)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_dir"]


def cache_dir() -> Path:
    """The project's cache folder (module docstring); it may not exist yet."""
    chosen = os.environ.get("SPM_CACHE_DIR")
    if chosen:
        return Path(chosen)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "spm-planner"
