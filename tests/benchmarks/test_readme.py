"""benchmarks.readme on a temporary README: docs/benchmarks.md and the headline between the
README's markers are generated from small real runs of benchmarks.planners and benchmarks.perf,
a stand-in paper.md, a stand-in simulate.json and stand-in speed targets (the members
benchmarks.perf.targets.measure returns, which start servers of their own)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.perf import run as perf
from benchmarks.planners import run as planners
from benchmarks.readme import (
    DOCS_DIR,
    DOCS_PAGE,
    END,
    START,
    main,
    replace_section,
    soak_headline,
    speed_headline,
)

pytestmark = pytest.mark.slow

PAPER_MD = """# The paper replayed

Replayed in a test.

## Section 5, statement by statement

| Statement | Paper | Ours |
|---|---|---|
| peak | 248 | 239.7 |

![Fig. 15](fig15_eq30_actuator_acceleration.png)
"""
PAPER_FIGURES = {
    "fig15_eq30_actuator_acceleration.png": "Fig. 15",
    "fig18_condition_number.png": "Fig. 18",
}
PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 16  # copied, never decoded
SIMULATE = {  # the members benchmarks.simulate.report reads, for one motion
    "settings": {
        "mujoco": "3.2.0", "timestep": 1e-4, "integrator": "implicitfast", "solref": [0.002, 1.0],
        "solimp_d": 0.9999, "kp": [400.0, 400.0], "kd": [40.0, 40.0], "link_mass_real": 0.5,
    },
    "thresholds": {"kinematics_max_error": 1e-9, "torque_agreement_max_abs": 1e-3,
                   "tracking_ratio": 10.0},
    "passed": {"kinematics": True, "inverse_dynamics": True, "tracking": True},
    "kinematics_max_error": 1.5e-12, "torque_agreement_max_abs": 6e-6,
    "tracking_error_max_feedforward": 1e-5, "tracking_error_max_pd_only": 4e-3,
    "tracking_ratio_min": 400.0, "open_loop_drift_max": 0.02,
    "motions": {"eq29 toppra": {"kinematics_max_error": 1.5e-12, "tracking_ratio": 400.0}},
}  # fmt: skip
TARGETS = {  # the members benchmarks.perf.targets.render_markdown and readme.speed_headline read
    "floor": {"circle": {"gridpoints": 879, "seconds": 0.05},
              "n1000": {"gridpoints": 1000, "seconds": 0.1}},
    "figures": [
        {"name": "toppra, eq. 30 circle, over HTTP", "seconds": 0.08, "ratio_to_floor": 1.6,
         "target": "ratio to the floor on the same grid <= 2", "met": True},
        {"name": "toppra, eq. 30 circle, in-process", "seconds": 0.07, "ratio_to_floor": 1.4,
         "target": "-", "met": None},
        {"name": "ruckig, eq. 30 (73 waypoints), in-process", "seconds": 0.125,
         "ratio_to_floor": 2.5, "target": "<= 100 ms", "met": False},
    ],
    "load": {"clients": 16, "plans_per_second": 41.5, "p50_ms": 300.0, "p99_ms": 700.0,
             "statuses": {"200": 160}, "errors": 0},
    "load_target_met": True,
    "socp_over_toppra": [1.5, 1.25],
    "growth_floor_exponent": 1.0, "growth_waypoints_exponent": 0.5,
    "growth_waypoints": [{"waypoints": 19, "seconds": 0.05}, {"waypoints": 73, "seconds": 0.1}],
}  # fmt: skip

COLLOCATION_NEW = {  # the members benchmarks.perf.collocation's markdown reads, for one kind
    "problems_per_kind": 20, "seed": 2027, "warm_up_structures": [[4, 5, ["time"]]],
    "warm_up_seconds": 4.5, "load_average": {"before": [0.1, 0.2, 0.3], "after": [1, 1, 1]},
    "kinds": [{
        "kind": "min-time, 4 waypoints", "objective": "time", "problems": 20, "first": 0.223,
        "median": 0.16, "worst": 0.553, "median_cpu": 0.159, "fallbacks": 0, "errors": 0,
        "rescued": 0, "median_iterations": 42.5,
        "targets": {"median": 0.15, "worst": 0.45, "no_fallback": False, "first": 1.0},
        "met": {"median": False, "worst": False, "no_fallback": None, "first": True},
        "rows": [],
    }],
}  # fmt: skip


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("results")
    args = ["--out", str(out), "--paper-paths", "eq29", "--count", "0"]
    assert planners.main([*args, "--methods", "toppra", "socp", "--workers", "1"]) == 0
    assert perf.main(["--out", str(out), "--quick", "--sections", "toppra"]) == 0
    speed = json.loads((out / "perf.json").read_text())
    speed = {**speed, "targets": TARGETS, "collocation_new": COLLOCATION_NEW}
    (out / "perf.json").write_text(json.dumps(speed))
    (out / "paper.md").write_text(PAPER_MD)
    (out / "paper.json").write_text(json.dumps({"figures": PAPER_FIGURES}))
    for name in PAPER_FIGURES:
        (out / name).write_bytes(PNG)
    (out / "simulate.json").write_text(json.dumps(SIMULATE))
    return out


def test_page_and_headline(results: Path, tmp_path: Path) -> None:
    readme = tmp_path / "README.md"
    readme.write_text(f"# Project\n\nintro\n\n{START}\nold text\n{END}\n\n## After\n\noutro\n")
    assert main(["--results", str(results), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert "old text" not in text and text.count(START) == text.count(END) == 1
    assert text.startswith("# Project\n\nintro\n\n" + START)
    assert text.endswith(END + "\n\n## After\n\noutro\n")
    headline = text[text.index(START) : text.index(END)]
    compared = json.loads((results / "planners.json").read_text())
    gap = compared["summary"]["default"]["certificate"]["max_abs_relative_gap"]
    assert "\n## Benchmarks\n" in headline and f"]({DOCS_PAGE.as_posix()})" in headline
    assert f"| toppra vs socp on the same grid, largest relative gap | {gap:.3g} |" in headline
    assert "### " not in headline  # the tables are on the page, not in the README
    # the speed targets' rows that have a target, and the load figure
    assert "| toppra, eq. 30 circle, over HTTP | 80.0 | 1.60 | ratio to the floor" in headline
    assert "| ruckig, eq. 30 (73 waypoints), in-process | 125.0 | 2.50 | <= 100 ms | **no** |" in (
        headline
    )
    assert "in-process | 70.0" not in headline and "41.5 plans/s" in headline
    # collocation from its new problems: first, median, worst and the targets met or not
    assert (
        "| min-time, 4 waypoints | 223 | 160 | 553 | 0 | median <= 150 ms: **no**; "
        "worst <= 450 ms: **no**; first <= 1000 ms: yes |"
    ) in headline
    page = (tmp_path / DOCS_PAGE).read_text()
    assert page.startswith("# Benchmarks\n")
    for heading in (
        "## The paper replayed",
        "### Section 5, statement by statement",  # paper.md's headings moved down
        "## The planners compared",
        "## Speed",
        "## The plans replayed in MuJoCo",
    ):
        assert f"\n{heading}\n" in page, heading
    # the numbers come from the results
    toppra = next(r for r in compared["runs"] if r["method"] == "toppra")
    assert f"| eq29 | 2 | {toppra['duration']:.4f} |" in page
    speed = json.loads((results / "perf.json").read_text())
    row = speed["toppra"]["rows"][0]
    assert f"| {row['gridpoints']} | {row['ours_median'] * 1e3:.1f} |" in page
    # the targets' table first in the Speed part, under it
    speed_part = page[page.index("\n## Speed\n") :]
    assert speed_part.index("\n### Speed against the floor\n") < speed_part.index(
        "\n### toppra: ours against"
    )
    assert "| toppra, eq. 30 circle, in-process | 70.0 | 1.40 | - | - |" in speed_part
    assert "| eq29 toppra | 1.5e-12 |" in page
    # every figure linked is copied beside the page, and linked relative to it
    docs = tmp_path / DOCS_DIR
    for name in [*PAPER_FIGURES, "planners_durations_default.png", "perf_toppra.png"]:
        assert (docs / name).is_file(), name
        assert f"](benchmarks/{name})" in page, name
    # regenerating gives the same files
    assert main(["--results", str(results), "--readme", str(readme)]) == 0
    assert readme.read_text() == text and (tmp_path / DOCS_PAGE).read_text() == page


def test_without_markers_the_section_is_appended(results: Path, tmp_path: Path) -> None:
    readme = tmp_path / "README.md"
    readme.write_text("# Project\n\nintro\n")
    assert main(["--results", str(results), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith("# Project\n\nintro\n\n" + START + "\n## Benchmarks\n")
    assert text.endswith(END + "\n")
    assert (tmp_path / DOCS_PAGE).is_file()


def test_replace_section_rejects_an_end_before_a_start() -> None:
    with pytest.raises(ValueError, match="without"):
        replace_section(f"{END}\n{START}\n", "x\n")


def test_the_soak_line_and_sections_left_out() -> None:
    loaded = {
        "load": [
            {"clients": 16, "throughput": 42.25, "share_503": 0.0},
            {"clients": 64, "throughput": 40.5, "share_503": 0.125},
        ],
        "soak": {"load": {"plans": 2000, "clients": 16}, "max_growth": 0.034},
    }
    assert soak_headline(loaded) == [
        "The service on loopback (`benchmarks.load`): at 64 clients 40.5 plans/s, 12.5% "
        "answered 503; a soak of 2000 plans at 16 clients, resident memory grown by 3.4% at "
        "the most.",
        "",
    ]
    assert soak_headline({}) == [] and speed_headline({}) == []
    assert speed_headline({"skipped": "benchmarks.perf.targets is not in this tree"}) == []
