"""The library's public surface is what it says it is."""

from __future__ import annotations

import ast
import importlib
import pkgutil
from collections import Counter
from pathlib import Path

import pytest

import planner

EXPECTED = {
    "Mechanism", "WorkingMode", "inverse_kinematics", "forward_kinematics",
    "differential_kinematics", "jacobian", "inverse_jacobian", "condition_number",
    "actuator_path", "actuator_torque", "path_torque_coefficients", "reachable",
    "PlannerError", "InvalidInput", "Unreachable", "Infeasible", "SolverFailed", "SolverTimeout",
    "plan", "PlanInput", "Limits", "Trajectory", "Drive", "Duty",
}  # fmt: skip


def test_the_package_exports_the_model_and_the_errors() -> None:
    assert EXPECTED <= set(planner.__all__)
    assert all(hasattr(planner, name) for name in planner.__all__)


def test_every_module_declares_what_it_exports() -> None:
    for info in pkgutil.walk_packages(planner.__path__, "planner."):
        module = importlib.import_module(info.name)
        exported = getattr(module, "__all__", None)
        assert exported is not None, f"{info.name} has no __all__"
        missing = [name for name in exported if not hasattr(module, name)]
        assert not missing, f"{info.name} exports missing names {missing}"


# -- the layout rules of STYLE.md: one concern a module, no import cycle, each rule once --------

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("planner", "api", "benchmarks")
MAX_MODULE_LINES = 600  # [lines] a module is one concern, roughly a screen of contents
# [lines] the longest function of each package: a longer one does several things
MAX_FUNCTION_LINES = {"planner": 80, "api": 80, "benchmarks": 120}
MAX_PREFIXED = 2  # modules of one folder named PREFIX_*.py: three or more are a package PREFIX/


def _modules() -> dict[str, Path]:
    """Every module of PACKAGES, by dotted name."""
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


def _imports(path: Path, name: str, known: set[str]) -> set[str]:
    """The project modules ``path`` imports anywhere (top level, functions, TYPE_CHECKING)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        found |= {t for t in targets if t in known and t != name}
    return found


def test_no_module_is_over_600_lines() -> None:
    long = {
        str(path.relative_to(ROOT)): n
        for path in _modules().values()
        if (n := len(path.read_text().splitlines())) > MAX_MODULE_LINES
    }
    assert not long, long


def test_no_function_is_longer_than_its_package_allows() -> None:
    long = []
    for path in _modules().values():
        package = path.relative_to(ROOT).parts[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                assert node.end_lineno is not None
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES[package]:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({lines})")
    assert not long, long


@pytest.mark.parametrize("root", [*PACKAGES, "tests"])
def test_folders_not_name_prefixes(root: str) -> None:
    crowded = []
    for folder in {p.parent for p in (ROOT / root).rglob("*.py")}:
        stems = [p.stem.removeprefix("test_") for p in folder.glob("*.py")]
        prefixes = Counter(stem.split("_")[0] for stem in stems if "_" in stem.strip("_"))
        crowded += [
            f"{folder.relative_to(ROOT)}/{k}_*" for k, n in prefixes.items() if n > MAX_PREFIXED
        ]
    assert not crowded, crowded


def test_no_import_cycle() -> None:
    modules = _modules()
    known = set(modules)
    graph = {name: _imports(path, name, known) for name, path in modules.items()}
    # a package's __init__ importing its own submodules is how it exports them, not a cycle
    graph = {n: {t for t in ts if not t.startswith(n + ".")} for n, ts in graph.items()}
    cycles = []
    state: dict[str, int] = {}  # 1 on the stack, 2 done

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for target in sorted(graph[node]):
            if state.get(target) == 1:
                cycles.append([*stack[stack.index(target) :], target])
            elif target not in state:
                visit(target, [*stack, target])
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert not cycles, cycles


def test_one_objectives_table() -> None:
    from planner import planning, problem

    assert set(problem.OBJECTIVES) == set(planning.METHODS)
    assert problem.OBJECTIVES["ruckig"] == ("time",)
