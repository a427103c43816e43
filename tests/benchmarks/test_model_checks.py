"""The model-accuracy benchmark reports what the tests require, on a coarse grid."""

from __future__ import annotations

import json
from pathlib import Path

from benchmarks.model_checks import main


def test_model_checks_at_a_coarse_grid(tmp_path: Path) -> None:
    assert main(["--out", str(tmp_path), "--step", "1.0"]) == 0
    numbers = json.loads((tmp_path / "model_checks.json").read_text())
    assert numbers["round_trip_poses"] > 1500
    assert numbers["ik_fk_round_trip_max_rad"] < 1e-10
    assert numbers["jacobian_fd_max_relative_error"] < 1e-6
    assert numbers["energy_balance_relative_residual"] < 1e-8
