"""benchmarks.perf at --quick size (the real server included), and its pieces.

The "targets" section (benchmarks.perf.targets, which starts servers of its own) is left out of
the quick run; its wiring is tested with a stand-in module and with the module missing."""

from __future__ import annotations

import json
import math
import sys
import types
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchmarks.perf import run as perf
from benchmarks.perf.methods import (
    QUICK_GRIDPOINTS,
    QUICK_PER_SEGMENT,
    growth_exponent,
    make_inverse_dynamics,
)
from benchmarks.perf.run import SECTIONS, main
from benchmarks.perf.service import CLIENTS, QUICK_LOAD_COUNTS
from planner.model.dynamics import actuator_torque
from planner.model.kinematics import actuator_rates, differential_kinematics, inverse_kinematics

pytestmark = pytest.mark.slow(seconds=30)

DURATION_RTOL = 1e-2  # ours and the baseline find the same duration, to 1 % at the least
SOCP_GAP = 1e-3  # socp's time on the same grid as toppra's, relative
FILES = ("perf.json", "perf.md", "perf_toppra.png", "perf_scaling.png", "perf_service.png")
QUICK_SECTIONS = [s for s in SECTIONS if s != "targets"]


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("perf")
    assert main(["--out", str(out), "--quick", "--sections", *QUICK_SECTIONS]) == 0
    return out, json.loads((out / "perf.json").read_text())


def test_files(quick: tuple[Path, dict[str, Any]]) -> None:
    out, results = quick
    for name in FILES:
        assert (out / name).stat().st_size > 0, name
    assert set(results["figures"]) == set(FILES[2:])
    assert results["sections"] == QUICK_SECTIONS and "targets" not in results
    md = (out / "perf.md").read_text()
    assert "ours against the toppra-package baseline" in md and "under load" in md
    # the load tables come under the service's section
    assert (
        md.index("## The service under load")
        < md.index("### Load and soak")
        < md.index("## Figures")
    )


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
    assert {"toppra", "socp", "ruckig"} <= set(svc["methods"])
    assert svc["left_out"] == ["collocation"]  # --quick: no NLP builds in the workers
    assert not any(label.startswith("collocation") for label in svc["mix"])
    assert any(label.startswith("socp") for label in svc["mix"])
    for lv in svc["levels"]:
        assert lv["errors"] == 0, lv["error_kinds"]
        assert lv["requests"] >= lv["clients"] and lv["throughput"] > 0
        assert 0 < lv["p50"] <= lv["p99"] <= lv["max"]


def test_load_and_soak_on_the_same_server(quick: tuple[Path, dict[str, Any]]) -> None:
    out, results = quick
    loaded = results["load"]
    assert loaded["counts"] == {**QUICK_LOAD_COUNTS, "levels": list(QUICK_LOAD_COUNTS["levels"])}
    solved = loaded["latency"]["solved"]
    assert solved["plans"] == QUICK_LOAD_COUNTS["latency_plans"] and solved["errors"] == 0
    assert [lv["clients"] for lv in loaded["load"]] == [16, 64]
    for lv in [solved, *loaded["load"], loaded["soak"]["load"]]:
        assert lv["errors"] == 0, lv["statuses"]
        assert set(lv["statuses"]) <= {"200", "503"}
        assert lv["p50_ms"] is not None and 0 < lv["p50_ms"] <= lv["p99_ms"]
    assert loaded["soak"]["load"]["plans"] == QUICK_LOAD_COUNTS["soak_plans"]
    before, after = loaded["soak"]["memory_before"], loaded["soak"]["memory_after"]
    assert len(before["workers"]) == len(after["workers"]) >= 1
    assert all(math.isfinite(g) for g in loaded["soak"]["growth"].values())
    md = (out / "perf.md").read_text()
    assert f"| 1 | {solved['throughput']:.1f} |" in md and "| server |" in md


def _stand_in_targets(monkeypatch: pytest.MonkeyPatch) -> list[bool]:
    """A benchmarks.perf.targets of measure and render_markdown; what measure was called with."""
    quick_calls: list[bool] = []

    def measure(quick: bool, log: Any) -> dict[str, Any]:
        quick_calls.append(quick)
        return {"figures": [{"name": "circle over HTTP", "seconds": 0.0625}]}

    def render_markdown(results: dict[str, Any], level: int) -> str:
        (f,) = results["figures"]
        return f"{'#' * level} Stand-in targets\n\n| {f['name']} | {f['seconds'] * 1e3:.1f} |\n"

    module = types.ModuleType("benchmarks.perf.targets")
    module.measure = measure  # type: ignore[attr-defined]
    module.render_markdown = render_markdown  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "benchmarks.perf.targets", module)
    return quick_calls


def test_targets_come_first(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    calls = _stand_in_targets(monkeypatch)
    results = perf.run(tmp_path, quick=True, sections=["ruckig", "targets"], progress=False)
    assert calls == [True] and results["sections"] == ["targets", "ruckig"]
    assert results["targets"]["figures"][0]["seconds"] == 0.0625
    md = (tmp_path / "perf.md").read_text()
    assert "\n## Stand-in targets\n\n| circle over HTTP | 62.5 |\n" in md
    assert md.index("## Stand-in targets") < md.index("## Scaling of the other methods")
    assert json.loads((tmp_path / "perf.json").read_text())["targets"] == results["targets"]


def test_targets_skipped_when_the_module_is_missing(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(perf, "TARGETS_MODULE", "benchmarks.perf_targets_not_here")
    targets = perf.measure_targets(quick=True, log=lambda message: None)
    assert "benchmarks.perf_targets_not_here is not in this tree" in targets["skipped"]
    from benchmarks.perf.report import render_targets

    assert render_targets(targets, 2).startswith("## Targets\n\nSkipped: benchmarks.")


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
