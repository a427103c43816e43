"""The points' functions compiled (``native``): the same numbers as CasADi's virtual machine,
bit for bit; built once into the cache and then loaded; never in the way where there is no
compiler, a failing one, or ``SPM_NATIVE=0``.

The suite runs with ``SPM_NATIVE=0`` (tests/conftest.py) so that no test waits for a compiler;
these tests turn it on with a cache of their own, and compile the smallest point function.
"""

from __future__ import annotations

import shutil
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1
from planner.model.symbolic import mechanism_parameters
from planner.planners.collocation import native as native_module
from planner.planners.collocation.derivatives import _point_functions
from planner.planners.collocation.native import (
    finish_builds,
    native,
    native_cache,
    native_enabled,
)
from planner.planners.collocation.points import PointModel

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("SPM_NATIVE", "1")
    monkeypatch.setenv("SPM_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    return tmp_path / "native"


def _values(fraction: float) -> ca.Function:
    return _point_functions(
        PointModel("rigid_body", DEFAULT_WORKING_MODE, True, True), fraction
    ).values


def _built(function: ca.Function, key: str) -> list[ca.Function]:
    """``function`` through ``native``, its build started and waited for."""
    native([function], key, build=True)
    finish_builds()
    return native([function], key)


def _inputs(points: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    w = rng.normal(0.0, 0.05, (9, points))
    w[8] = rng.uniform(0.01, 0.1, points)  # the interval lengths [s]
    mech = np.tile(mechanism_parameters(TABLE1)[:, None], (1, points))
    return w, mech


def test_compiled_is_the_virtual_machine_bit_for_bit(cache: Path) -> None:
    function = _values(0.5)
    (compiled,) = _built(function, "test-bit-for-bit")
    assert compiled.class_name() == "External"
    assert len(list(cache.glob("*.so"))) == 1
    w, mech = _inputs(50)
    expected = np.asarray(function.map(50)(w, mech))
    actual = np.asarray(compiled.map(50)(w, mech))
    assert np.all(np.isfinite(expected))
    assert np.array_equal(actual, expected)


def test_a_built_library_is_loaded_not_built_again(cache: Path) -> None:
    function = _values(1.0)
    _built(function, "test-first")
    (library,) = list(cache.glob("*.so"))
    built = library.stat().st_mtime_ns
    (again,) = _built(function, "test-second")  # another key: found on disk
    assert again.class_name() == "External"
    assert library.stat().st_mtime_ns == built
    assert list(cache.glob("*.so")) == [library]


def test_one_compile_at_a_time_the_others_find_it_built(cache: Path) -> None:
    """Two compiles of one library at once (as two solver processes would start them): one
    compiles under the lock, the other waits and finds it built; both answer its path."""
    function = _values(0.0)
    source = native_module._source(function)
    path = native_module._library(function, source)
    with ThreadPoolExecutor(max_workers=2) as pool:
        done = list(pool.map(lambda _: native_module._compile(path, source), range(2)))
    assert done == [path, path]
    assert list(cache.glob("*.so")) == [path]


def test_without_it_the_function_stays_as_it_is(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    function = _values(0.0)
    monkeypatch.setenv("SPM_NATIVE", "0")
    assert not native_enabled()
    assert _built(function, "test-off") == [function]
    monkeypatch.setenv("SPM_NATIVE", "1")
    monkeypatch.setenv("CC", "false")  # a compiler that fails
    (kept,) = _built(function, "test-failing")
    assert kept is function
    assert not cache.exists() or not list(cache.glob("*.so"))


def test_a_script_compiles_nothing_it_did_not_wait_for(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Without ``build``, a process that did not allow background builds (a script, the command
    line) keeps the function as it is and starts no compiler; one that did (the service's
    solver processes, ``build_in_background``) starts it."""
    function = _values(0.5)
    monkeypatch.setattr(native_module, "_background", False)
    (kept,) = native([function], "test-script")
    assert kept is function
    (library,) = [path for path, _ in native_module._libraries["test-script"]]
    assert library not in native_module._pending
    monkeypatch.setattr(native_module, "_background", True)
    native([function], "test-service")
    native_module._pending[library].result(timeout=120)
    (compiled,) = native([function], "test-service")
    assert compiled.class_name() == "External"


def test_the_cache_folder(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("SPM_CACHE_DIR", str(tmp_path / "spm"))
    assert native_cache() == tmp_path / "spm" / "native"
    monkeypatch.delenv("SPM_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert native_cache() == tmp_path / "xdg" / "spm-planner" / "native"
    assert (
        native_module.NATIVE_FLAGS[0] == "-O1" and "-ffp-contract=off" in native_module.NATIVE_FLAGS
    )
