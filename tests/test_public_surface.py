"""The library's public surface is what it says it is."""

from __future__ import annotations

import importlib
import pkgutil

import planner

EXPECTED = {
    "Mechanism", "WorkingMode", "inverse_kinematics", "forward_kinematics",
    "differential_kinematics", "jacobian", "inverse_jacobian", "condition_number",
    "actuator_path", "actuator_torque", "path_torque_coefficients", "reachable",
    "PlannerError", "InvalidInput", "Unreachable", "Infeasible", "SolverFailed", "SolverTimeout",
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
