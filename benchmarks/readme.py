"""docs/benchmarks.md and the README's headline, generated: ``python -m benchmarks.readme
--results DIR --readme README.md [--docs docs/benchmarks.md]`` (the last step of ``make bench``).

``docs/benchmarks.md`` (written whole) holds, whichever of them exist in DIR:
- the paper replayed: ``DIR/paper.md`` (its title dropped, its headings moved under the
  page's), and the key figures of ``DIR/paper.json``;
- the planners compared: the summary of ``DIR/planners.json`` (``benchmarks.planners``);
- speed: the tables of ``DIR/perf.json`` (``benchmarks.perf``), the speed targets first;
- the plans in MuJoCo: the summary of ``DIR/simulate.json`` (``benchmarks.simulate``).
Every figure it shows is copied from DIR into ``docs/benchmarks/`` and linked from the page.

The README's text between ``<!-- benchmarks:start -->`` and ``<!-- benchmarks:end -->`` (the
markers are kept; without them the section is appended at the end, markers included) becomes
the headline: the planners' summary table of the first limit set, the speed targets (each
figure with a target of ``DIR/perf.json``'s "targets": measured, its ratio to the floor, met or
not), a line of the load test and soak, and a link to the page. No
number in either is typed by hand, and regenerating both is one command.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "DOCS_PAGE",
    "END",
    "START",
    "main",
    "render_headline",
    "render_page",
    "replace_section",
    "soak_headline",
    "speed_headline",
]

START = "<!-- benchmarks:start -->"
END = "<!-- benchmarks:end -->"
DOCS_DIR = Path("docs") / "benchmarks"  # figures, relative to the README's folder
DOCS_PAGE = Path("docs") / "benchmarks.md"  # the generated page, relative to the README's folder
PAGE_LEVEL = 1  # "# Benchmarks", the page's title
SECTION_LEVEL = 2  # "## Benchmarks", the README's section
KEY_PAPER_FIGURES = ("fig15_", "fig18_", "opt_eq29_", "opt_eq30_")  # prefixes of the key figures
MAX_PAPER_FIGURES = 4  # paper figures shown when none has a key prefix
KEY_PLANNER_FIGURES = ("planners_durations_", "planners_effort_duration_")
KEY_PERF_FIGURES = ("perf_toppra.png", "perf_scaling.png", "perf_service.png")
IMAGE_LINK = re.compile(r"(!\[[^\]]*\]\()([^)\s]+\.png)(\))")
HEADING = re.compile(r"^(#+)(\s)", re.MULTILINE)


def _load(path: Path) -> dict[str, Any] | None:
    return json.loads(path.read_text()) if path.exists() else None


def _demote(markdown: str, levels: int) -> str:
    """Every heading ``levels`` deeper; the first line's title, if a heading, dropped."""
    lines = markdown.strip().splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    return HEADING.sub(lambda m: "#" * (len(m.group(1)) + levels) + m.group(2), "\n".join(lines))


class _Figures:
    """Copies figures from the results folder into the docs folder, and links them."""

    def __init__(self, results: Path, docs: Path, page: Path) -> None:
        self.results = results
        self.docs = docs  # where the figures go
        self.page = page  # the page that links them
        self.copied: list[str] = []

    def link(self, name: str) -> str | None:
        source = self.results / name
        if not source.is_file():
            return None
        self.docs.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, self.docs / source.name)
        self.copied.append(source.name)
        return Path(os.path.relpath(self.docs / source.name, self.page.parent)).as_posix()

    def relink(self, markdown: str) -> str:
        """Image links to files of the results folder, pointed at their copies."""

        def swap(match: re.Match[str]) -> str:
            target = self.link(match.group(2))
            return match.group(0) if target is None else match.group(1) + target + match.group(3)

        return IMAGE_LINK.sub(swap, markdown)

    def block(self, figures: dict[str, str], chosen: Sequence[str]) -> list[str]:
        lines = []
        for name in chosen:
            target = self.link(name)
            if target is not None:
                lines.append(f"![{figures.get(name, name)}]({target})")
        return [*lines, ""] if lines else []


def _key(figures: dict[str, str], prefixes: Sequence[str], fallback: int = 0) -> list[str]:
    chosen = [n for p in prefixes for n in figures if n.startswith(p)]
    return list(dict.fromkeys(chosen)) or list(figures)[:fallback]


def render_page(results: Path, docs: Path, page: Path) -> tuple[str, list[str]]:
    """docs/benchmarks.md's markdown and the figures it copied into ``docs``."""
    from benchmarks.perf import report as perf_report
    from benchmarks.planners import report as planners
    from benchmarks.simulate import report as simulate_report

    figures = _Figures(results, docs, page)
    h = "#" * PAGE_LEVEL
    parts = [
        f"{h} Benchmarks",
        "",
        "Generated by `python -m benchmarks.readme` from the outputs of `python -m "
        "benchmarks.paper`, `python -m benchmarks.planners`, `python -m benchmarks.perf` and "
        "`python -m benchmarks.simulate` (`make bench` runs all of them); do not edit by hand.",
        "",
    ]
    found = []
    paper_md = results / "paper.md"
    paper = _load(results / "paper.json")
    if paper_md.exists() or paper is not None:
        found.append("paper")
        parts += [f"{h}# The paper replayed", ""]
        if paper_md.exists():
            text = figures.relink(_demote(paper_md.read_text(), PAGE_LEVEL))
            parts += [text, ""]
        shown = set(figures.copied)
        paper_figures = (paper or {}).get("figures", {})
        key = [
            n for n in _key(paper_figures, KEY_PAPER_FIGURES, MAX_PAPER_FIGURES) if n not in shown
        ]
        parts += figures.block(paper_figures, key)
    compared = _load(results / "planners.json")
    if compared is not None:
        found.append("planners")
        parts += [planners.render_markdown(compared, detail=False, level=PAGE_LEVEL + 1), ""]
        fig = compared.get("figures", {})
        parts += figures.block(fig, _key(fig, KEY_PLANNER_FIGURES))
    speed = _load(results / "perf.json")
    if speed is not None:
        found.append("perf")
        parts += [perf_report.render_markdown(speed, detail=False, level=PAGE_LEVEL + 1), ""]
        fig = speed.get("figures", {})
        parts += figures.block(fig, [n for n in KEY_PERF_FIGURES if n in fig])
    simulated = _load(results / "simulate.json")
    if simulated is not None:
        found.append("simulate")
        parts += [
            simulate_report.render_markdown(simulated, detail=False, level=PAGE_LEVEL + 1),
            "",
        ]
    if not found:
        raise FileNotFoundError(
            f"{results} holds none of paper.md, paper.json, planners.json, perf.json, simulate.json"
        )
    return _tidy(parts), figures.copied


def render_headline(results: Path) -> str:
    """The README's section (markers excluded): the planners' summary table of the first limit
    set of ``DIR/planners.json``, the speed targets, collocation on new problems and the soak of
    ``DIR/perf.json``, and where the rest is."""
    from benchmarks.perf import collocation
    from benchmarks.planners.report import summary_table

    h = "#" * SECTION_LEVEL
    parts = [
        f"{h} Benchmarks",
        "",
        "Headline figures of the last `make bench`, generated by `python -m benchmarks.readme`; "
        "every table and figure, the paper replayed, speed and simulation, are in "
        f"[{DOCS_PAGE.as_posix()}]({DOCS_PAGE.as_posix()}). Do not edit between the markers "
        "by hand.",
        "",
    ]
    compared = _load(results / "planners.json")
    if compared is not None:
        name, lim = next(iter(compared["settings"]["limit_sets"].items()))
        summary = compared["summary"][name]
        problems = ", ".join(p["name"] for p in compared["problems"])
        parts += [
            f"The planners compared on {problems}, limit set `{name}` (torque {lim['torque']} "
            f"N m, velocity {lim['velocity']} rad/s, acceleration {lim['acceleration']} "
            f"rad/s², jerk {lim['jerk']} rad/s³; {summary['succeeded']} of {summary['runs']} "
            "runs succeeded):",
            "",
            *summary_table(summary),
            "",
        ]
    speed = _load(results / "perf.json")
    parts += speed_headline((speed or {}).get("targets") or {})
    parts += collocation.headline_markdown((speed or {}).get("collocation_new") or {})
    parts += soak_headline((speed or {}).get("load") or {})
    return _tidy(parts)


def soak_headline(loaded: dict[str, Any]) -> list[str]:
    """One line of perf.json's "load" section (``benchmarks.load``): the largest load level and
    the soak with its largest memory growth (none when the section is missing)."""
    if not loaded.get("load"):
        return []
    top = max(loaded["load"], key=lambda lv: lv["clients"])
    text = (
        f"The service on loopback (`benchmarks.load`): at {top['clients']} clients "
        f"{top['throughput']:.1f} plans/s, {top['share_503']:.1%} answered 503"
    )
    soaked = loaded.get("soak")
    if soaked:
        level = soaked["load"]
        text += (
            f"; a soak of {level['plans']} plans at {level['clients']} clients, resident memory "
            f"grown by {soaked['max_growth']:.1%} at the most"
        )
    return [text + ".", ""]


def speed_headline(targets: dict[str, Any]) -> list[str]:
    """The figures of perf.json's "targets" section that have a target, as a table (markdown
    lines; none when the section is missing or was skipped)."""
    rows = [f for f in targets.get("figures", []) if f.get("met") is not None]
    if not rows:
        return []
    floor = targets["floor"]["circle"]
    lines = [
        "Speed against the targets, each also as a ratio to toppra's bare core on the "
        f"circle's {floor['gridpoints']}-point grid ({1e3 * floor['seconds']:.1f} ms in the same "
        "run):",
        "",
        "| figure | measured [ms] | / floor | target | met |",
        "|---|---|---|---|---|",
    ]
    for f in rows:
        lines.append(
            f"| {f['name']} | {1e3 * f['seconds']:.1f} | {f['ratio_to_floor']:.2f} | "
            f"{f['target']} | {'yes' if f['met'] else '**no**'} |"
        )
    load = targets.get("load")
    if load:
        lines += [
            "",
            f"At {load['clients']} clients: {load['plans_per_second']:.1f} plans/s of distinct "
            f"3-waypoint toppra plans (target >= 40: "
            f"{'met' if targets.get('load_target_met') else '**not met**'}).",
        ]
    return [*lines, ""]


def _tidy(parts: list[str]) -> str:
    text = "\n".join(parts)
    return re.sub(r"\n{3,}", "\n\n", text).strip() + "\n"


def replace_section(readme_text: str, section: str) -> tuple[str, bool]:
    """``readme_text`` with the section between the markers replaced; (text, markers found)."""
    start, end = readme_text.find(START), readme_text.find(END)
    block = f"{START}\n{section}{END}"
    if start < 0 and end < 0:
        return readme_text.rstrip("\n") + "\n\n" + block + "\n", False
    if start < 0 or end < start:
        raise ValueError(f"the README has {END!r} without a {START!r} before it")
    return readme_text[:start] + block + readme_text[end + len(END) :], True


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.readme",
        description="Write docs/benchmarks.md and the README's headline from the outputs.",
    )
    parser.add_argument("--results", type=Path, required=True, help="folder of the outputs")
    parser.add_argument("--readme", type=Path, default=Path("README.md"), help="README to edit")
    parser.add_argument(
        "--docs", type=Path, default=None, help="page to write (default: docs/benchmarks.md)"
    )
    args = parser.parse_args(argv)
    page_path = args.docs or args.readme.parent / DOCS_PAGE
    docs = args.readme.parent / DOCS_DIR
    page, copied = render_page(args.results, docs, page_path)
    page_path.parent.mkdir(parents=True, exist_ok=True)
    page_path.write_text(page)
    text, had_markers = replace_section(args.readme.read_text(), render_headline(args.results))
    args.readme.write_text(text)
    where = "between its markers" if had_markers else "at its end (no markers were there)"
    print(
        f"wrote {page_path} ({len(copied)} figures copied to {docs}) and the headline into "
        f"{args.readme} {where}",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
