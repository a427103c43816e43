"""The Python examples of README.md and docs/*.md run as written.

An example is a fenced ``python`` block starting at the beginning of a line; a page's blocks run
one after the other in one namespace (docs/planners.md sets its problem up once). A block
indented inside a list is a fragment of the text around it (docs/simulation.md's, which needs
the MJCF file its page downloads first), not an example.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"^```python\n(.*?)^```", flags=re.S | re.M)
WITH_EXAMPLES = {"README.md", "docs/planners.md"}  # pages that must show at least one


def test_the_pages_show_examples() -> None:
    shown = {p.relative_to(ROOT).as_posix() for p in PAGES if BLOCK.search(p.read_text())}
    assert shown >= WITH_EXAMPLES, shown


@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(ROOT).as_posix() for p in PAGES])
def test_every_python_example_runs(page: Path) -> None:
    namespace: dict[str, object] = {}
    for block in BLOCK.findall(page.read_text()):
        exec(compile(block, page.name, "exec"), namespace)
