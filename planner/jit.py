"""Loops compiled by numba, imported only where one first runs.

``compiled(f)`` is ``f`` compiled by numba (``njit(cache=True)``: once per machine, then loaded
in milliseconds) at its first call. With numba's own switch ``NUMBA_DISABLE_JIT`` set (as a
one-shot ``spm-planner plan`` sets it) and numba not imported, it is ``f`` itself, the Python it
is written in (what numba's dispatcher would run then), without the half second of numba's
import. ``jit_enabled()`` says which: a kernel written as a loop over points is only worth
calling compiled, and its caller keeps a vectorised numpy path for the other case.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from typing import ParamSpec, TypeVar

__all__ = ["NO_JIT", "compiled", "jit_enabled", "not_yet_run"]

NO_JIT = "NUMBA_DISABLE_JIT"  # numba's switch: set (not "0"), compiled functions run as Python

P = ParamSpec("P")
R = TypeVar("R")

_KERNELS: list[Callable[..., object]] = []  # every ``compiled`` function of the modules imported


def jit_enabled() -> bool:
    """Whether ``compiled`` functions run compiled: numba's switch is not set."""
    return os.environ.get(NO_JIT, "0").strip() in ("", "0")


def compiled(scan: Callable[P, R]) -> Callable[P, R]:
    """``scan`` compiled by numba (``njit(cache=True)``, with numpy's rules for a division by
    zero: inf or nan, not an exception) at its first call, or ``scan`` itself
    when NO_JIT is set in the environment then and numba is not imported (numba, imported, obeys
    its own reading of the switch). ``.py_func`` is the Python function, as on numba's
    dispatcher."""
    run: Callable[P, R] | None = None

    @functools.wraps(scan)
    def first_call(*args: P.args, **kwargs: P.kwargs) -> R:
        nonlocal run
        if run is None:
            if "numba" not in sys.modules and not jit_enabled():
                run = scan
            else:
                from numba import njit

                run = njit(cache=True, error_model="numpy")(scan)
        return run(*args, **kwargs)

    first_call.py_func = scan  # type: ignore[attr-defined]
    first_call.has_run = lambda: run is not None  # type: ignore[attr-defined]
    _KERNELS.append(first_call)
    return first_call


def not_yet_run() -> list[str]:
    """The qualified names of the ``compiled`` functions (of the modules imported so far) not
    called yet in this process: what a first call would still load, or compile."""
    return [
        f"{f.__module__}.{f.__qualname__}"
        for f in _KERNELS
        if not f.has_run()  # type: ignore[attr-defined]
    ]
