"""What a one-shot command's process does to start quickly (docs/cli.md, "plan"): numpy with
one BLAS thread, the toppra method's scans interpreted, the dataclasses' methods from their
bytecode cache, the garbage collector off while it imports and validates, and no pydantic
plugin looked for. The service's and ``batch``'s processes do none of it."""

from __future__ import annotations

import contextlib
import gc
import os
import sys
import types
from collections.abc import Iterator

from api.cli.dataclass_code import cached_dataclass_code

__all__ = [
    "NO_JIT",
    "console_script",
    "interpreted_scans",
    "is_console_script",
    "one_blas_thread",
    "one_shot",
    "uncollected",
]

# numba's own switch, planner.jit.NO_JIT: named here so that setting it imports no planner
NO_JIT = "NUMBA_DISABLE_JIT"

_console = False  # set by ``console_script``: this process is the command's own


def console_script() -> None:
    """Mark this process as the console script's own (``api.cli.main``): only there are a
    one-shot's objects frozen (``uncollected``) and the process ended once its output is out
    (``api.cli.commands``); a program that calls ``cli`` keeps its collector as it was."""
    global _console
    _console = True


def is_console_script() -> bool:
    """Whether ``console_script`` marked this process."""
    return _console


@contextlib.contextmanager
def one_shot(command: str) -> Iterator[None]:
    """What a one-shot command runs in, entered before the planner, pydantic or the schemas are
    first imported: the dataclasses' methods from their bytecode cache
    (api.cli.dataclass_code) and no pydantic plugin."""
    with cached_dataclass_code(command), _no_pydantic_plugins():
        yield


@contextlib.contextmanager
def uncollected() -> Iterator[None]:
    """The garbage collector off while a one-shot plan imports its modules and builds its
    request's validators (collections that find nothing: 5 to 10 % of that time), then, in
    the console script's process, those objects frozen out of every later collection
    (``gc.freeze``), the collector on again for the solve. Not frozen in a program that calls
    ``cli``: it would keep any cyclic garbage of the call for good."""
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        if _console:
            gc.freeze()
        gc.enable()


@contextlib.contextmanager
def _no_pydantic_plugins() -> Iterator[None]:
    """pydantic's plugin loader, for this one-shot plan, one that finds no plugin, unless
    ``PYDANTIC_DISABLE_PLUGINS`` names some to leave out (then pydantic's own runs).

    pydantic looks for plugins at its first validator (``pydantic.plugin._loader``), whose
    import brings ``importlib.metadata`` and its scan of every installed distribution: 20 to 30
    ms in-process, and 45 to 55 ms of a plan's wall time left out (docs/cli.md). The service's
    and ``batch``'s processes keep pydantic's loader (a plugin such as an observability hook is
    for them); a plan here has no use for one.
    """
    name = "pydantic.plugin._loader"
    chosen = os.environ.get("PYDANTIC_DISABLE_PLUGINS", "__all__")
    if name in sys.modules or chosen not in ("__all__", "1", "true"):
        yield
        return
    loader = types.ModuleType(name, "No pydantic plugin, for a one-shot plan (api.cli.commands).")
    loader.get_plugins = tuple  # type: ignore[attr-defined]  # get_plugins() -> ()
    sys.modules[name] = loader
    try:
        yield
    finally:
        if sys.modules.get(name) is loader:
            del sys.modules[name]


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """numpy imported with one BLAS thread in this process (api.plan.blas), unless it is imported
    already or the environment sets the thread count; the environment as it was afterwards."""
    from api.plan.blas import pin_blas_threads

    added = pin_blas_threads(keep_set=True) if "numpy" not in sys.modules else []
    try:
        yield
    finally:
        for name in added:
            os.environ.pop(name, None)


@contextlib.contextmanager
def interpreted_scans() -> Iterator[None]:
    """The scans' NO_JIT set for this plan (see the module's docstring), unless the environment
    sets it; the environment as it was afterwards, for processes started later."""
    if NO_JIT in os.environ or "numba" in sys.modules:
        yield
        return
    os.environ[NO_JIT] = "1"
    try:
        yield
    finally:
        os.environ.pop(NO_JIT, None)
