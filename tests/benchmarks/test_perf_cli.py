"""benchmarks.perf.cli: one interleaved run of each command, the project byte-compiled first."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

from benchmarks.perf import cli


def test_one_run_of_each_command_and_the_ratio(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["--runs", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0].strip() for line in lines] == [*cli.COMMANDS, "plan / baseline"]
    seconds = [float(re.search(r": (\S+) s", line)[1]) for line in lines[:-1]]  # type: ignore[index]
    assert all(s > 0 for s in seconds)
    assert float(lines[-1].split(": ")[1]) == pytest.approx(seconds[1] / seconds[0], rel=1e-2)


def test_the_packages_are_byte_compiled() -> None:
    cli.compile_packages()
    for name in cli.PACKAGES:
        spec = importlib.util.find_spec(name)
        assert spec is not None and spec.origin is not None
        cached = importlib.util.cache_from_source(spec.origin)
        assert Path(cached).exists(), cached
