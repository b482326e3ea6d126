"""Every relative link in the README and docs/ names a file that exists, and an #anchor one of its headings."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)")
CODE = re.compile(r"```.*?```", re.S)


def slugs(page: Path) -> set[str]:
    """The anchors GitHub gives a page's headings: lower case, punctuation dropped, spaces as hyphens,
    a repeated heading numbered -1, -2, ..."""
    found: dict[str, int] = {}
    for heading in re.findall(r"^#{1,6} (.+)$", CODE.sub("", page.read_text(encoding="utf-8")), re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        found[slug] = found.get(slug, -1) + 1
        if found[slug]:
            found[f"{slug}-{found[slug]}"] = 0
    return set(found)


def test_a_heading_becomes_githubs_anchor(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("# A: b (c), d's\n## Notes\n```\n# not a heading\n```\n## Notes\n", encoding="utf-8")
    assert slugs(page) == {"a-b-c-ds", "notes", "notes-1"}


def broken_links(page: Path) -> list[str]:
    broken = []
    for target in LINK.findall(CODE.sub("", page.read_text(encoding="utf-8"))):
        if re.match(r"[a-z]+:", target):  # https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        if not file.exists():
            broken.append(f"{target}: no such file")
        elif anchor and file.suffix == ".md" and anchor not in slugs(file):
            broken.append(f"{target}: no heading with that anchor")
    return broken


def test_a_missing_file_or_heading_is_a_broken_link(tmp_path):
    (tmp_path / "other.md").write_text("# Diagnostics\n", encoding="utf-8")
    page = tmp_path / "p.md"
    page.write_text("# Top\n[a](other.md#diagnostics) [b](other.md#settings) [c](gone.md) [d](#top) [e](#tops)\n"
                    "[f](https://example.com/x#y)\n```\n[g](in-code.md)\n```\n", encoding="utf-8")
    assert broken_links(page) == ["other.md#settings: no heading with that anchor", "gone.md: no such file",
                                  "#tops: no heading with that anchor"]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_relative_links_resolve(page):
    assert not broken_links(page)
