"""A bytecode cache for the methods ``dataclasses`` generates, for a one-shot command.

Python writes a dataclass's ``__init__``, ``__repr__``, ``__eq__``, ``__hash__``,
``__setattr__`` and ``__delattr__`` as source text and compiles each one when the class is
made (``exec`` of the text in ``dataclasses``): a ``spm-planner plan`` makes some 100
dataclasses (the project's, pydantic's, annotated_types') and compiling their 450 methods took
50 to 60 ms of its 400. Modules are spared the same cost by their ``.pyc``; these methods get
the same here: ``cached_dataclass_code()`` compiles each text once per machine and keeps the
code objects (``marshal``, as a ``.pyc`` does) in ``dataclass-code-<command>-<python>.marshal``
in the project's cache folder (``SPM_CACHE_DIR``, planner.cache_dir). A text is its own key,
so a changed class is compiled again and nothing stale is ever used. Each command has its own
file (a plan's 400 distinct texts, 410 kB, load in 2 ms), which a run that compiled something
new rewrites, atomically, with the texts it used.

The cache stands in for the ``exec`` that ``dataclasses`` calls (a global of that module,
found before the builtin): each text is compiled exactly as ``exec`` compiles it (file
``<string>``, no inherited ``__future__`` flags) and executed in the same namespaces, so a class
comes out the same, method for method, on any Python whose ``dataclasses`` writes its methods
as text.
"""

from __future__ import annotations

import contextlib
import dataclasses
import marshal
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from types import CodeType
from typing import Any

__all__ = ["cache_path", "cached_dataclass_code"]


def cache_path(command: str) -> Path:
    """The cache file of ``command`` for this Python (its cache tag and bytecode magic in the
    name), in planner.cache_dir's folder, found here without importing ``planner`` (whose
    import makes the dataclasses this is for)."""
    from importlib.util import MAGIC_NUMBER

    chosen = os.environ.get("SPM_CACHE_DIR")
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    folder = Path(chosen) if chosen else Path(base) / "spm-planner"
    version = f"{sys.implementation.cache_tag}-{MAGIC_NUMBER.hex()}"
    return folder / f"dataclass-code-{command}-{version}.marshal"


def _load(path: Path) -> dict[str, CodeType]:
    """The cached code objects by text; empty when the file is missing or unreadable."""
    try:
        codes = marshal.loads(path.read_bytes())
    except (OSError, EOFError, ValueError, TypeError):
        return {}
    return codes if isinstance(codes, dict) else {}


def _save(path: Path, codes: dict[str, CodeType]) -> None:
    """``codes`` written to ``path`` atomically (a temporary file renamed); errors ignored."""
    import tempfile

    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        with os.fdopen(handle, "wb") as file:
            file.write(marshal.dumps(codes))
        os.replace(temporary, path)


@contextlib.contextmanager
def cached_dataclass_code(command: str, path: Path | None = None) -> Iterator[None]:
    """Dataclasses made inside this block take their methods' code from ``command``'s cache at
    ``path`` (default ``cache_path(command)``), which is rewritten at the end when a text had to
    be compiled."""
    if "exec" in vars(dataclasses):  # somebody else's stand-in already
        yield
        return
    path = cache_path(command) if path is None else path
    cached = _load(path)
    used: dict[str, CodeType] = {}
    compiled: list[str] = []  # the texts not found in the cache

    def cached_exec(text: str, globals: dict[str, Any] | None, namespace: dict[str, Any]) -> None:
        if globals is None:  # what exec(text, None, ...) would take: its caller's, dataclasses'
            globals = vars(dataclasses)
        code = cached.get(text)
        if not isinstance(code, CodeType):
            code = compile(text, "<string>", "exec", dont_inherit=True)  # as exec(text) does
            compiled.append(text)
        used[text] = code
        exec(code, globals, namespace)  # what dataclasses does with the text

    dataclasses.exec = cached_exec  # type: ignore[attr-defined]  # found before the builtin
    try:
        yield
    finally:
        del dataclasses.exec  # type: ignore[attr-defined]
        if compiled:
            _save(path, used)
