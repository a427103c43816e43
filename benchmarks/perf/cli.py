"""The time of one ``spm-planner plan``, against Python's own import of numpy and scipy.

``python -m benchmarks.perf.cli [--runs N] [--request FILE]`` runs, interleaved so that both see
the same machine load, N fresh processes of each command below and prints the median wall time
of each and the ratio of the plan's to the baseline's:

- ``baseline``: ``python -c "import numpy, scipy"``;
- ``plan``: ``spm-planner plan REQUEST.json`` (the paper's eq. 29 segment by default), solved in
  its own process as the command does, its JSON written to a pipe;
- ``libraries``: ``python -c "import numpy, click, orjson, pydantic.main, pydantic.fields"``,
  the libraries the plan cannot do without (the arrays, the command line, the JSON writer, and
  pydantic with the fields every model is made of, which bring its ``types`` and
  ``annotated_types``; not its plugin loader, which the plan does not run:
  api.cli.one_shot): the floor of the plan's time, the rest being the project's own modules,
  the validation, the solve and the output.

The project's own modules are byte-compiled first (``compileall``, into their ``__pycache__``,
as ``pip install`` does), so that a run measures the installed command even where
PYTHONDONTWRITEBYTECODE is set, not the compilation of its sources: numpy's and scipy's come
compiled with their wheels. One plan runs before the timed ones, as a user's first plan does,
and fills the cache of its dataclasses' methods (api.cli.dataclass_code, once per machine:
that first plan takes what one took without it). docs/cli.md quotes its output.
"""

from __future__ import annotations

import argparse
import compileall
import importlib.util
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

__all__ = ["COMMANDS", "EQ29", "PACKAGES", "compile_packages", "main", "measure"]

EQ29 = {
    "waypoints": [[10, -10], [-10, 10]],
    "angle_unit": "deg",
    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    "sample_period": 0.05,
}
CLI = "import sys; from api.cli import main; sys.argv[0] = 'spm-planner'; main()"
COMMANDS = {
    "baseline": ["-c", "import numpy, scipy"],
    "plan": ["-c", CLI, "plan"],  # and the request file
    "libraries": ["-c", "import numpy, click, orjson, pydantic.main, pydantic.fields"],
}
PACKAGES = ("api", "planner")  # byte-compiled before the runs


def compile_packages() -> None:
    """Byte-compile PACKAGES where they are imported from, as an installation does."""
    for name in PACKAGES:
        spec = importlib.util.find_spec(name)
        assert spec is not None and spec.submodule_search_locations is not None, name
        for folder in spec.submodule_search_locations:
            compileall.compile_dir(folder, quiet=1)


def _seconds(command: Sequence[str]) -> float:
    """Wall time [s] of one run of ``command``, which must succeed."""
    started = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return time.perf_counter() - started


def measure(runs: int, request: Path) -> dict[str, float]:
    """The median wall time [s] of each of COMMANDS over ``runs`` interleaved runs."""
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    _seconds([sys.executable, *COMMANDS["plan"], str(request)])  # the first plan, untimed
    for _ in range(runs):
        for name, args in COMMANDS.items():
            extra = [str(request)] if name == "plan" else []
            times[name].append(_seconds([sys.executable, *args, *extra]))
    return {name: statistics.median(values) for name, values in times.items()}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--runs", type=int, default=7, help="runs of each command")
    parser.add_argument("--request", type=Path, help="the plan request (default: eq. 29)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        request = args.request
        if request is None:
            request = Path(tmp) / "eq29.json"
            request.write_text(json.dumps(EQ29))
        compile_packages()
        medians = measure(args.runs, request)
    for name, seconds in medians.items():
        print(f"{name:>9}: {seconds:.3f} s (median of {args.runs})")
    print(f"plan / baseline: {medians['plan'] / medians['baseline']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
