"""benchmarks.paper at --quick size: its files, and its numbers recomputed independently."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from benchmarks.paper.figures import QUICK_FIGURES
from benchmarks.paper.plans import PAPER_TORQUE_BOUND
from benchmarks.paper.replay import (
    QUICK_GRID_PERIOD,
    printed_eq28_torque,
    time_grid,
    unsigned_theta2,
)
from benchmarks.paper.run import main
from planner.model.dynamics import MODEL_NAMES, actuator_torque
from planner.model.kinematics import actuator_rates, differential_kinematics, reachable
from planner.model.mechanism import TABLE1
from planner.paper_motions import eq29, eq30

MOTIONS = {"eq29": eq29, "eq30": eq30}
PEAK_KEYS = (
    "peak_abs_theta",
    "peak_abs_theta_dot",
    "peak_abs_theta_ddot",
    "peak_abs_torque",
    "peak_abs_torque_no_gravity",
)
RTOL = 1e-9  # the JSON against the same computation done here, on the same grid
PAPER_PEAK_DEG = 248.0  # [deg/s^2] the paper's peak actuator-2 acceleration for eq. 30

pytestmark = pytest.mark.slow  # one --quick run of the benchmark, shared by the module


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("paper")
    assert main(["--out", str(out), "--quick"]) == 0
    return out, json.loads((out / "paper.json").read_text())


def replayed(name: str) -> dict[str, Any]:
    t = time_grid(QUICK_GRID_PERIOD)
    phi, phi_dot, phi_ddot = MOTIONS[name](t)
    state = differential_kinematics(phi)
    theta_dot, theta_ddot = actuator_rates(state, phi_dot, phi_ddot)
    torque = {
        (model, g): actuator_torque(phi, phi_dot, phi_ddot, model, gravity=g)
        for model in MODEL_NAMES
        for g in (True, False)
    }
    return {"t": t, "phi": phi, "phi_dot": phi_dot, "phi_ddot": phi_ddot, "state": state,
            "theta_dot": theta_dot, "theta_ddot": theta_ddot, "torque": torque}  # fmt: skip


def finite_numbers(value: Any) -> bool:
    if isinstance(value, dict):
        return all(finite_numbers(v) for v in value.values())
    if isinstance(value, list):
        return all(finite_numbers(v) for v in value)
    if isinstance(value, bool | str) or value is None:
        return True
    return isinstance(value, int | float) and math.isfinite(value)


def test_files_are_written(run: tuple[Path, dict[str, Any]]) -> None:
    out, results = run
    assert (out / "paper.md").read_text().count("\n|") > 10
    for file in QUICK_FIGURES:
        data = (out / file).read_bytes()
        with Image.open(io.BytesIO(data)) as image:
            assert image.format == "PNG" and image.size[0] > 100
    assert set(results["figures"]) == set(QUICK_FIGURES)


def test_json_has_every_key_with_finite_numbers(run: tuple[Path, dict[str, Any]]) -> None:
    _, results = run
    for name in MOTIONS:
        for model in ("paper", "rigid_body"):
            for key in PEAK_KEYS:
                pair = results[name][model][key]
                assert len(pair) == 2 and all(math.isfinite(v) for v in pair), (name, model, key)
    assert finite_numbers(results)


def test_peaks_equal_a_direct_computation(run: tuple[Path, dict[str, Any]]) -> None:
    _, results = run
    for name in MOTIONS:
        r = replayed(name)
        for model in MODEL_NAMES:
            got = results[name][model]
            np.testing.assert_allclose(
                got["peak_abs_theta"], np.abs(r["state"].theta).max(axis=0), rtol=RTOL
            )
            np.testing.assert_allclose(
                got["peak_abs_theta_dot"], np.abs(r["theta_dot"]).max(axis=0), rtol=RTOL
            )
            np.testing.assert_allclose(
                got["peak_abs_theta_ddot"], np.abs(r["theta_ddot"]).max(axis=0), rtol=RTOL
            )
            np.testing.assert_allclose(
                got["peak_abs_torque"], np.abs(r["torque"][(model, True)]).max(axis=0), rtol=RTOL
            )
            np.testing.assert_allclose(
                got["peak_abs_torque_no_gravity"],
                np.abs(r["torque"][(model, False)]).max(axis=0),
                rtol=RTOL,
            )


def test_the_two_models_differ_where_phi_x_is_not_zero(run: tuple[Path, dict[str, Any]]) -> None:
    _, results = run
    for name in MOTIONS:
        assert max(results[name]["model_difference"]["max_abs_torque_difference"]) > 1e-3


def test_gravity_dominates_eq29_and_not_eq30(run: tuple[Path, dict[str, Any]]) -> None:
    _, results = run
    shares = {}
    for name in MOTIONS:
        r = replayed(name)
        with_g, without = r["torque"][("rigid_body", True)], r["torque"][("rigid_body", False)]
        gravity = np.trapezoid(np.abs(with_g - without), r["t"], axis=0)
        inertial = np.trapezoid(np.abs(without), r["t"], axis=0)
        shares[name] = gravity / (gravity + inertial)
        np.testing.assert_allclose(results[name]["rigid_body"]["gravity_share"], shares[name])
    assert np.all(shares["eq29"] > 0.8)
    assert np.all(shares["eq30"] < shares["eq29"])


def test_eq30_exact_acceleration_against_the_papers_way(run: tuple[Path, dict[str, Any]]) -> None:
    _, results = run
    exact = results["eq30"]["rigid_body"]["peak_abs_theta_ddot"][1]
    assert math.degrees(exact) == pytest.approx(PAPER_PEAK_DEG, rel=0.05)
    rows = {row["step"]: row for row in results["eq30"]["paper_way"]["finite_differences"]}
    fine, coarse = rows[min(rows)], rows[max(rows)]
    # differences of the correct (signed) angle converge to the exact peak ...
    assert fine["peak_abs_theta2_ddot_of_exact_theta2"] == pytest.approx(exact, rel=0.01)
    # ... those of the unsigned arccos spike at a kink, more the finer the step
    assert fine["peak_abs_theta2_ddot"] > 3 * exact
    assert fine["peak_abs_theta2_ddot"] > coarse["peak_abs_theta2_ddot"]
    assert min(abs(fine["peak_time"] - k) for k in (0.5, 1.0, 1.5)) < 1e-9
    assert results["eq30"]["paper_way"]["theta22_zero_times"] == [0.0, 0.5, 1.0, 1.5, 2.0]


def test_unsigned_theta2_is_right_on_one_side_of_the_yz_plane() -> None:
    t = np.linspace(0.0, 2.0, 401)
    phi = eq30(t)[0]
    exact = differential_kinematics(phi).theta[:, 1]
    naive = unsigned_theta2(phi)[0]
    p2x = np.sin(phi[:, 0]) * np.sin(phi[:, 1])
    np.testing.assert_allclose(naive[p2x <= 0], exact[p2x <= 0], atol=1e-7)
    assert np.max(np.abs(naive - exact)[p2x > 0]) > math.radians(3.0)


def test_printed_eq28_flips_the_static_torque_of_actuator_1() -> None:
    phi = np.radians([[10.0, 0.0], [8.0, -5.0]])
    zero = np.zeros_like(phi)
    state = differential_kinematics(phi)
    printed = printed_eq28_torque(phi, zero, zero, state)
    corrected = actuator_torque(phi, zero, zero, "paper")
    assert np.all(np.sign(printed[:, 0]) == -np.sign(corrected[:, 0]))
    assert np.all(np.abs(corrected[:, 0]) > 0.1)


def test_workspace_edges(run: tuple[Path, dict[str, Any]]) -> None:
    _, results = run
    ws = results["workspace"]
    assert 0.5 < ws["reachable_fraction"] < 1.0
    assert ws["condition_min"] == pytest.approx(1.0, abs=1e-6)  # at the home pose
    assert ws["inner_reachable_fraction"] == 1.0
    edge, margin = ws["leg1_min_phi_y"], math.radians(0.1)
    assert reachable(np.array([[edge + margin, 0.0], [edge - margin, 0.0]])).tolist() == [
        True,
        False,
    ]


def test_optimal_plans(run: tuple[Path, dict[str, Any]]) -> None:
    _, results = run
    for name in MOTIONS:
        opt = results["optimal"][name]
        # the paper's own motion meets these limits with (nearly) these end speeds, in 2 s
        assert opt["time_optimal"]["paper_end_speeds"]["toppra"]["duration"] <= 2.0
        rest = opt["time_optimal"]["rest_to_rest"]["toppra"]["duration"]
        assert 0.5 < rest < 5.0
        effort = opt["min_effort"]
        assert effort["duration"] == pytest.approx(2.0, abs=1e-9)
        assert max(effort["peak_abs_torque"]) <= PAPER_TORQUE_BOUND * (1 + 1e-6)
        assert effort["effort_ratio"] == pytest.approx(effort["effort"] / effort["paper_effort"])
        r = replayed(name)
        paper_effort = np.trapezoid(np.sum(r["torque"][("rigid_body", True)] ** 2, axis=1), r["t"])
        assert effort["paper_effort"] == pytest.approx(paper_effort, rel=RTOL)


def test_markdown_numbers_come_from_the_json(run: tuple[Path, dict[str, Any]]) -> None:
    out, results = run
    text = (out / "paper.md").read_text()
    peak = math.degrees(results["eq30"]["rigid_body"]["peak_abs_theta_ddot"][1])
    assert f"Exact: {peak:.1f} deg/s²" in text
    assert f"{results['optimal']['eq29']['min_effort']['effort']:.4f}" in text
    assert TABLE1.mass == results["settings"]["mechanism"]["mass"]
