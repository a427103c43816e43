"""The one-shot command's bytecode cache of dataclass methods (api.cli.dataclass_code): classes
made through it are the classes ``dataclasses`` makes, cold or warm, and a bad cache file is
never trusted."""

from __future__ import annotations

import dataclasses
import json
import marshal
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from api.cli.dataclass_code import cache_path, cached_dataclass_code

REPO_ROOT = Path(__file__).resolve().parents[2]
METHODS = ("__init__", "__repr__", "__eq__", "__hash__", "__setattr__", "__delattr__", "__lt__")
OPTIONS: list[dict[str, Any]] = [
    {},
    {"frozen": True},
    {"frozen": True, "eq": False},
    {"order": True, "unsafe_hash": True},
    {"kw_only": True, "slots": True},
    {"frozen": True, "slots": True, "kw_only": True},
]


def _make(options: dict[str, Any]) -> type:
    """A dataclass with a plain field, a default, a factory and an init=False field."""

    @dataclasses.dataclass(**options)
    class Sample:
        a: int
        b: float = 2.5
        c: tuple[int, ...] = dataclasses.field(default_factory=tuple)
        d: str = dataclasses.field(default="d", init=False, compare=False)

    return Sample


def _codes(cls: type) -> dict[str, Any]:
    return {m: vars(cls)[m].__code__ for m in METHODS if hasattr(vars(cls).get(m), "__code__")}


@pytest.mark.parametrize("options", OPTIONS)
def test_a_class_from_the_cache_is_the_class_dataclasses_makes(
    tmp_path: Path, options: dict[str, Any]
) -> None:
    path = tmp_path / "cache.marshal"
    plain = _make(options)
    with cached_dataclass_code("test", path):
        cold = _make(options)
    assert path.is_file() and "exec" not in vars(dataclasses)
    mtime = path.stat().st_mtime_ns
    with cached_dataclass_code("test", path):
        warm = _make(options)
    assert path.stat().st_mtime_ns == mtime  # every text found: nothing written again
    expected = _codes(plain)
    assert len(expected) >= 2
    for made in (cold, warm):
        assert _codes(made) == expected
        one, other = made(a=1, c=(3,)), made(a=1, c=(3,))
        expected_repr = "_make.<locals>.Sample(a=1, b=2.5, c=(3,), d='d')"
        assert repr(one) == repr(plain(a=1, c=(3,))) == expected_repr
        assert (one == other) is options.get("eq", True)
        if options.get("frozen"):
            with pytest.raises(dataclasses.FrozenInstanceError):
                one.a = 2  # type: ignore[misc]
        if options.get("order"):
            assert made(a=1) < made(a=2) and hash(made(a=1)) == hash(made(a=1))


@pytest.mark.parametrize(
    "content", [b"not marshal", marshal.dumps([1, 2]), b""], ids=["garbage", "list", "empty"]
)
def test_a_cache_file_that_is_not_one_is_ignored_and_rewritten(
    tmp_path: Path, content: bytes
) -> None:
    path = tmp_path / "cache.marshal"
    path.write_bytes(content)
    with cached_dataclass_code("test", path):
        made = _make({"frozen": True})
    assert _codes(made) == _codes(_make({"frozen": True}))
    codes = marshal.loads(path.read_bytes())
    assert isinstance(codes, dict) and len(codes) == len(_codes(made))  # a text per method
    assert all(text.startswith("def __create_fn__(") for text in codes)


def test_a_cached_value_that_is_not_code_is_compiled_not_run(tmp_path: Path) -> None:
    path = tmp_path / "cache.marshal"
    with cached_dataclass_code("test", path):
        _make({})
    texts = marshal.loads(path.read_bytes())
    path.write_bytes(marshal.dumps(dict.fromkeys(texts, "raise SystemExit('ran the cache')")))
    with cached_dataclass_code("test", path):
        made = _make({})
    assert made(a=4).a == 4
    assert all(type(code).__name__ == "code" for code in marshal.loads(path.read_bytes()).values())


def test_the_cache_is_per_command_and_python_in_the_projects_cache_folder(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("SPM_CACHE_DIR", str(tmp_path))
    from planner.cache_dir import cache_dir  # the folder planner.cache_dir names

    plan, ik = cache_path("plan"), cache_path("ik")
    assert plan.parent == ik.parent == cache_dir() == tmp_path and plan != ik
    assert plan.name.startswith("dataclass-code-plan-")
    assert sys.implementation.cache_tag in plan.name
    monkeypatch.delenv("SPM_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_path("plan").parent == cache_dir() == tmp_path / "xdg" / "spm-planner"


def test_a_second_plan_from_the_command_line_compiles_no_dataclass_method(tmp_path: Path) -> None:
    """The console script's first plan writes its cache; the second finds every text there
    (the file untouched) and gives the same plan."""
    request = tmp_path / "request.json"
    limits = {"torque": [2.5, 2.5], "velocity": [2.0, 2.0]}
    request.write_text(json.dumps({"waypoints": [[0.1, -0.1], [-0.1, 0.1]], "limits": limits}))
    env = {**os.environ, "SPM_CACHE_DIR": str(tmp_path / "cache")}
    script = "import sys; from api.cli import main; sys.argv[0] = 'spm-planner'; main()"
    command = [sys.executable, "-c", script, "plan", str(request)]
    first = subprocess.run(command, capture_output=True, cwd=REPO_ROOT, env=env, check=True)
    (path,) = (tmp_path / "cache").glob("dataclass-code-plan-*.marshal")
    assert len(marshal.loads(path.read_bytes())) > 200
    mtime = path.stat().st_mtime_ns
    second = subprocess.run(command, capture_output=True, cwd=REPO_ROOT, env=env, check=True)
    assert path.stat().st_mtime_ns == mtime
    assert json.loads(second.stdout)["duration"] == json.loads(first.stdout)["duration"]
