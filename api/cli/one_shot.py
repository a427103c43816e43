"""What a one-shot command's process does to start quickly (docs/cli.md, "plan"): numpy with
one BLAS thread, the toppra method's scans interpreted, the dataclasses' methods from their
bytecode cache, the garbage collector off while it imports, validates and solves, and no
pydantic plugin looked for. The service's and ``batch``'s processes do none of it."""

from __future__ import annotations

import contextlib
import gc
import os
import sys
import types
from collections.abc import Iterator

from api.cli.dataclass_code import cached_dataclass_code

__all__ = ["interpreted_scans", "one_blas_thread", "one_shot"]


@contextlib.contextmanager
def one_shot(command: str) -> Iterator[None]:
    """What a one-shot command's imports, validation and solve run in, entered before the
    planner, pydantic or the schemas are first imported: the dataclasses' methods from their
    bytecode cache (api.cli.dataclass_code), the garbage collector off, no pydantic plugin."""
    with cached_dataclass_code(command), _uncollected(), _no_pydantic_plugins():
        yield


@contextlib.contextmanager
def _uncollected() -> Iterator[None]:
    """The garbage collector off while a one-shot plan imports its modules, builds its
    request's validators (collections that find nothing: 5 to 10 % of that time) and solves,
    then those objects frozen out of every later collection (``gc.freeze``) and of the last
    one at exit, the collector on again."""
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        gc.enable()


@contextlib.contextmanager
def _no_pydantic_plugins() -> Iterator[None]:
    """pydantic's plugin loader, for this one-shot plan, one that finds no plugin, unless
    ``PYDANTIC_DISABLE_PLUGINS`` names some to leave out (then pydantic's own runs).

    pydantic looks for plugins at its first validator (``pydantic.plugin._loader``), whose
    import brings ``importlib.metadata`` and its scan of every installed distribution: 20 to 30
    ms of a plan that takes 300. The service's and ``batch``'s processes keep pydantic's loader
    (a plugin such as an observability hook is for them); a plan here has no use for one.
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
    from planner.jit import NO_JIT

    if NO_JIT in os.environ or "numba" in sys.modules:
        yield
        return
    os.environ[NO_JIT] = "1"
    try:
        yield
    finally:
        os.environ.pop(NO_JIT, None)
