"""The points' derivative functions as machine code: CasADi's C, compiled once, kept on disk.

An exact-Hessian iteration spends most of its time in the points' derivatives (``derivatives``):
CasADi's virtual machine runs their instructions at some 7 ns each (the Hessian's 23,000 a
point: 22 ms an evaluation for 4 waypoints under jerk limits). Compiled by the system's C
compiler (``CC``, else ``cc``) with NATIVE_FLAGS they run 5-11 times faster and give the same
numbers bit for bit: the same operations in the same order, no fused multiply-add
(``-ffp-contract=off``), the same libm (tests/planner/planners/collocation/test_native.py).

A library is built once per machine into ``native_cache()`` (``$SPM_CACHE_DIR``, else
``$XDG_CACHE_HOME/spm-planner``, else ``~/.cache/spm-planner``), named by the hash of its C
source, the flags and CasADi's version, compiled by one process at a time (a lock file beside
it: the others wait, then load it) under a temporary name and renamed. ``native`` hands back
the compiled function where its library exists, else the function as it is; it builds what
is missing when asked (``build``, then ``finish_builds``: the warm-up, an image's build), or
in the background in a process that allows it (``build_in_background``: the service's solver
processes), never behind a script's back.
``SPM_NATIVE=0`` (or no compiler) keeps every function in the virtual machine.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Hashable, Sequence
from concurrent.futures import Future
from pathlib import Path

import casadi as ca

from planner.cache_dir import cache_dir

__all__ = [
    "NATIVE_FLAGS",
    "build_in_background",
    "finish_builds",
    "native",
    "native_cache",
    "native_enabled",
]

NATIVE_FLAGS = ("-O1", "-ffp-contract=off", "-fPIC", "-shared")
# the compile of a Hessian of the points takes 1.5-8 s (-O1): two at a time on 2 cores
_compilers = threading.BoundedSemaphore(2)
_background = False  # set by ``build_in_background``
_lock = threading.Lock()
_pending: dict[Path, Future[Path | None]] = {}
_libraries: dict[Hashable, list[tuple[Path, str]]] = {}  # per key: each library and its source
_loaded: dict[Path, ca.Function] = {}


def build_in_background() -> None:
    """Let this process start the builds it lacks in the background (``native``): for a
    long-lived one, a service's solver process (``warmup.warm_up``). Elsewhere (a script, the
    command line) nothing is compiled that was not asked for, so that no compiler runs
    behind a short program or delays its end."""
    global _background
    _background = True


def native_enabled() -> bool:
    """Whether functions are compiled here: ``SPM_NATIVE`` is not 0 and a compiler is found."""
    return os.environ.get("SPM_NATIVE", "1") != "0" and _compiler() is not None


def native_cache() -> Path:
    """The folder of the compiled libraries (module docstring)."""
    return cache_dir() / "native"


def native(
    functions: Sequence[ca.Function], key: Hashable, build: bool = False
) -> list[ca.Function]:
    """Each of ``functions`` (the same ones for the same ``key``, which names them in this
    process) compiled where its library is built, else as it is; a missing library's build is
    started with ``build`` (``finish_builds`` waits for it), or where this process allows
    background builds (``build_in_background``)."""
    if not native_enabled():
        return list(functions)
    with _lock:
        libraries = _libraries.get(key)
    if libraries is None:
        sources = [_source(f) for f in functions]
        libraries = [(_library(f, s), s) for f, s in zip(functions, sources, strict=True)]
        with _lock:
            _libraries[key] = libraries
    if build or _background:
        for path, source in libraries:
            _build(path, source)
    return [_load(f, path) for f, (path, _) in zip(functions, libraries, strict=True)]


def finish_builds() -> None:
    """Wait for every build this process started."""
    with _lock:
        pending = list(_pending.values())
    for future in pending:
        future.result()


def _load(function: ca.Function, path: Path) -> ca.Function:
    """The compiled ``function`` from ``path`` where it is built (loaded once), else itself."""
    with _lock:
        if path not in _loaded and path.exists():
            _loaded[path] = ca.external(function.name(), str(path))
        return _loaded.get(path, function)


def _compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "cc"))


def _source(function: ca.Function) -> str:
    """``function``'s C source, as CasADi generates it."""
    with tempfile.TemporaryDirectory() as folder:
        name = f"{function.name()}.c"
        generator = ca.CodeGenerator(name, {"with_header": False})
        generator.add(function)
        generator.generate(f"{folder}/")
        return (Path(folder) / name).read_text()


def _library(function: ca.Function, source: str) -> Path:
    """Where ``function``'s library of ``source`` is kept (module docstring)."""
    key = "\n".join([source, *NATIVE_FLAGS, ca.CasadiMeta.version()]).encode()
    digest = hashlib.sha256(key).hexdigest()[:20]
    return native_cache() / f"{function.name()}-{digest}.so"


def _build(path: Path, source: str) -> None:
    """The build of ``path`` from ``source``, started unless it exists or is under way (in a
    daemon thread, at most two compiling at once: a process that ends does not wait for it)."""
    with _lock:
        if path.exists():
            return
        if path not in _pending:
            future: Future[Path | None] = Future()
            _pending[path] = future

            def run() -> None:
                with _compilers:
                    try:
                        future.set_result(_compile(path, source))
                    except BaseException as error:  # a waiter gets it rather than wait for good
                        future.set_exception(error)

            threading.Thread(target=run, name="native-build", daemon=True).start()


def _compile(path: Path, source: str) -> Path | None:
    """Compile ``source`` into ``path``; None where the compiler fails (the function then stays
    in the virtual machine). One process of the machine compiles a library at a time (a lock
    file beside it); another that needs it waits, then finds it built."""
    compiler = _compiler()
    if compiler is None:
        return None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path.with_name(f"{path.name}.lock"), "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if path.exists():
                return path
            with tempfile.TemporaryDirectory(dir=path.parent) as folder:
                c_file, built = Path(folder) / "source.c", Path(folder) / path.name
                c_file.write_text(source)
                done = subprocess.run(
                    [compiler, *NATIVE_FLAGS, str(c_file), "-o", str(built), "-lm"],
                    capture_output=True,
                    check=False,
                )
                if done.returncode != 0:
                    return None
                os.replace(built, path)
    except OSError:  # a cache that cannot be written, a compiler that cannot run
        return None
    return path
