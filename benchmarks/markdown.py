"""What every benchmark report writes alike: the figures section of a markdown page."""

from __future__ import annotations

from typing import Any

__all__ = ["figures_section"]


def figures_section(results: dict[str, Any], heading: str) -> list[str]:
    """Lines of a "Figures" section at ``heading`` (e.g. "###") listing ``results["figures"]``
    ({file name: caption}) as images; none when there are no figures."""
    figures = results.get("figures", {})
    if not figures:
        return []
    return [f"{heading} Figures", "", *(f"![{c}]({name})" for name, c in figures.items()), ""]
