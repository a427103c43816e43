"""benchmarks.perf at --quick size (the real server included), and its pieces."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchmarks.perf import (
    CLIENTS,
    QUICK_GRIDPOINTS,
    QUICK_PER_SEGMENT,
    growth_exponent,
    main,
    make_inverse_dynamics,
)
from planner.dynamics import actuator_torque
from planner.kinematics import actuator_rates, differential_kinematics, inverse_kinematics

pytestmark = pytest.mark.slow

DURATION_RTOL = 1e-2  # ours and the baseline find the same duration, to 1 % at the least
SOCP_GAP = 1e-3  # socp's time on the same grid as toppra's, relative
FILES = ("perf.json", "perf.md", "perf_toppra.png", "perf_scaling.png", "perf_service.png")


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("perf")
    assert main(["--out", str(out), "--quick"]) == 0
    return out, json.loads((out / "perf.json").read_text())


def test_files(quick: tuple[Path, dict[str, Any]]) -> None:
    out, results = quick
    for name in FILES:
        assert (out / name).stat().st_size > 0, name
    assert set(results["figures"]) == set(FILES[2:])
    md = (out / "perf.md").read_text()
    assert "ours against the toppra-package baseline" in md and "under load" in md


def test_toppra_against_the_baseline(quick: tuple[Path, dict[str, Any]]) -> None:
    _, results = quick
    top = results["toppra"]
    assert [r["gridpoints"] for r in top["rows"]] == list(QUICK_GRIDPOINTS)
    for r in top["rows"]:
        assert r["relative_difference"] < DURATION_RTOL
        assert r["ours_duration"] == pytest.approx(r["baseline_duration"], rel=DURATION_RTOL)
        assert r["ratio"] > 1.0  # ours is faster
        assert r["repeats"] >= 3 and len(r["baseline_times"]) == r["repeats"]
    assert np.isfinite(top["ours_exponent"]) and np.isfinite(top["baseline_exponent"])


def test_scaling_of_the_other_methods(quick: tuple[Path, dict[str, Any]]) -> None:
    _, results = quick
    toppra = {r["gridpoints"]: r["ours_duration"] for r in results["toppra"]["rows"]}
    for r in results["socp"]["rows"]:
        assert r["duration"] == pytest.approx(toppra[r["gridpoints"]], rel=SOCP_GAP)
    col = results["collocation"]["rows"]
    assert [r["per_segment"] for r in col] == list(QUICK_PER_SEGMENT)
    assert all(r["effort"] > 0 and r["warm_median"] > 0 for r in col)
    ruckig = results["ruckig"]
    assert ruckig["rows"] and "skipped" not in ruckig
    for r in ruckig["rows"]:
        assert r["per_segment"] == pytest.approx(r["median"] / r["segments"])
        assert r["duration"] > 0


def test_service_under_load(quick: tuple[Path, dict[str, Any]]) -> None:
    _, results = quick
    svc = results["service"]
    assert [lv["clients"] for lv in svc["levels"]] == list(CLIENTS)
    if svc["plan_available"]:
        assert {"toppra", "socp"} <= set(svc["methods"])
        assert any(label.startswith("socp") for label in svc["mix"])
    else:
        assert "404" in svc["note"]
    for lv in svc["levels"]:
        assert lv["errors"] == 0, lv["error_kinds"]
        assert lv["requests"] >= lv["clients"] and lv["throughput"] > 0
        assert 0 < lv["p50"] <= lv["p99"] <= lv["max"]


def test_inverse_dynamics_callback_is_the_model() -> None:
    """The baseline's per-point callback gives the vectorised model's torque."""
    rng = np.random.default_rng(3)
    phi = np.radians(rng.uniform(-10, 10, (5, 2)))
    phi_dot, phi_ddot = rng.normal(size=(5, 2)), rng.normal(size=(5, 2))
    theta = inverse_kinematics(phi)
    theta_dot, theta_ddot = actuator_rates(differential_kinematics(phi), phi_dot, phi_ddot)
    inv_dyn = make_inverse_dynamics()
    per_point = np.array(
        [inv_dyn(*args) for args in zip(theta, theta_dot, theta_ddot, strict=True)]
    )
    np.testing.assert_allclose(per_point, actuator_torque(phi, phi_dot, phi_ddot), atol=1e-10)


def test_growth_exponent() -> None:
    n = np.array([100.0, 200.0, 500.0, 1000.0])
    assert growth_exponent(n, 3e-6 * n**2) == pytest.approx(2.0)
    assert growth_exponent(n, 0.5 * n) == pytest.approx(1.0)
    assert growth_exponent([100.0], [1.0]) is None
