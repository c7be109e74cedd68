"""The documentation's structure: docs/index.md lists every page, and no relative link is broken."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs"
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")
"""The target of a markdown link or image, without its anchor."""


def _relative_links(page: Path) -> list[str]:
    return [t for t in LINK.findall(page.read_text()) if "://" not in t and not t.startswith("mailto:")]


def test_the_index_lists_every_page() -> None:
    linked = {Path(t).name for t in _relative_links(DOCS / "index.md")}
    pages = {p.name for p in DOCS.glob("*.md")} - {"index.md"}
    assert not pages - linked, f"docs/index.md does not link {sorted(pages - linked)}"


def test_every_relative_link_resolves() -> None:
    pages = [REPO / "README.md", REPO / "homotopy_core" / "README.md", REPO / "docker" / "README.md",
             *sorted(DOCS.glob("*.md"))]
    broken = [(p.relative_to(REPO), t) for p in pages for t in _relative_links(p) if not (p.parent / t).exists()]
    assert not broken, f"broken links: {broken}"


def test_the_readme_is_one_page() -> None:
    """The newcomer's page stays short: the reference lives in docs/."""
    text = (REPO / "README.md").read_text()
    assert len(text.encode()) <= 20_000 and len(text.splitlines()) <= 250
