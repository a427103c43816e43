"""benchmarks.readme on a temporary README: the section between the markers is generated from
small real runs of benchmarks.planners and benchmarks.perf and a stand-in paper.md."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks import perf, planners
from benchmarks.readme import DOCS_DIR, END, START, main, replace_section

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


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("results")
    args = ["--out", str(out), "--paper-paths", "eq29", "--count", "0"]
    assert planners.main([*args, "--methods", "toppra", "socp", "--workers", "1"]) == 0
    assert perf.main(["--out", str(out), "--quick", "--sections", "toppra"]) == 0
    (out / "paper.md").write_text(PAPER_MD)
    (out / "paper.json").write_text(json.dumps({"figures": PAPER_FIGURES}))
    for name in PAPER_FIGURES:
        (out / name).write_bytes(PNG)
    return out


def test_section_between_the_markers(results: Path, tmp_path: Path) -> None:
    readme = tmp_path / "README.md"
    readme.write_text(f"# Project\n\nintro\n\n{START}\nold text\n{END}\n\n## After\n\noutro\n")
    assert main(["--results", str(results), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert "old text" not in text and text.count(START) == text.count(END) == 1
    assert text.startswith("# Project\n\nintro\n\n" + START)
    assert text.endswith(END + "\n\n## After\n\noutro\n")
    section = text[text.index(START) : text.index(END)]
    for heading in (
        "## Benchmarks",
        "### The paper replayed",
        "#### Section 5, statement by statement",  # paper.md's headings moved down
        "### The planners compared",
        "### Speed",
    ):
        assert f"\n{heading}\n" in section, heading
    # the numbers come from the results
    compared = json.loads((results / "planners.json").read_text())
    toppra = next(r for r in compared["runs"] if r["method"] == "toppra")
    assert f"| eq29 | 2 | {toppra['duration']:.4f} |" in section
    speed = json.loads((results / "perf.json").read_text())
    row = speed["toppra"]["rows"][0]
    assert f"| {row['gridpoints']} | {row['ours_median'] * 1e3:.1f} |" in section
    # every figure linked is copied beside the README
    docs = tmp_path / DOCS_DIR
    for name in [*PAPER_FIGURES, "planners_durations_default.png", "perf_toppra.png"]:
        assert (docs / name).is_file(), name
        assert f"]({(DOCS_DIR / name).as_posix()})" in section, name
    # regenerating gives the same README
    assert main(["--results", str(results), "--readme", str(readme)]) == 0
    assert readme.read_text() == text


def test_without_markers_the_section_is_appended(results: Path, tmp_path: Path) -> None:
    readme = tmp_path / "README.md"
    readme.write_text("# Project\n\nintro\n")
    assert main(["--results", str(results), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith("# Project\n\nintro\n\n" + START + "\n## Benchmarks\n")
    assert text.endswith(END + "\n")


def test_replace_section_rejects_an_end_before_a_start() -> None:
    with pytest.raises(ValueError, match="without"):
        replace_section(f"{END}\n{START}\n", "x\n")
