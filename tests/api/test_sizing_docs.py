"""The sizing table docs/planners.md and docs/cli.md show is what ``spm-planner size`` prints
for the files of docs/sizing/ now (the paper's Table 1 mechanism on eq. 29, three gear ratios):
never typed by hand. Regenerate: run the command a page shows, from the checkout, and paste."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from api.cli import cli

REPO_ROOT = Path(__file__).resolve().parents[2]
SHOWN = re.compile(r"```sh\n(spm-planner size [^\n]*)\n```\n+```text\n(.*?)```", re.S)


def shown_table(page: Path) -> tuple[str, str]:
    """The ``spm-planner size`` command a page shows and the text block after it."""
    found = SHOWN.search(page.read_text())
    assert found, f"{page} shows no spm-planner size example"
    return found.group(1), found.group(2)


@pytest.mark.parametrize("page", ["planners.md", "cli.md"])
def test_the_pages_show_what_the_command_prints(page: str, monkeypatch: pytest.MonkeyPatch) -> None:
    command, text = shown_table(REPO_ROOT / "docs" / page)
    monkeypatch.chdir(REPO_ROOT)
    result = CliRunner().invoke(cli, command.split()[1:], catch_exceptions=False)
    assert result.exit_code == 0, result.stderr
    assert result.stdout == text, (
        f"docs/{page} shows another table than `{command}` prints now: paste its output"
    )
