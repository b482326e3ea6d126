"""Every relative link in the README and docs/ names a file that exists, and an #anchor one of its headings."""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCED = re.compile(r"^ *```.*?^ *```", re.S | re.M)
LIST_ITEM = re.compile(r"^( *)(?:[-*+]|\d+[.)])( +|$)")
INLINE = re.compile(r"`[^`\n]*`")
LINK = re.compile(r"\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
REFERENCE = re.compile(r"^ {0,3}\[[^\]]+\]:\s*(\S+)", re.M)


def _prose(text: str) -> str:
    """The text without its code: fenced blocks, and indented ones (CommonMark's: four spaces past the
    content of the list item they are in, after a blank line), so that a list item's own lines indented
    that far are still prose."""
    kept, items, blank, code = [], [0], True, False  # items: the content column of each open list item
    for line in FENCED.sub("", text).splitlines():
        body = line.lstrip(" ")
        if not body:
            kept.append(line)
            blank = True
            continue
        indent = len(line) - len(body)
        if (code or blank) and indent >= items[-1] + 4:
            code, blank = True, False
            continue
        code = False
        item = LIST_ITEM.match(line)
        if item or blank:  # a new item, or a paragraph after a blank line, closes the items it is left of
            while len(items) > 1 and indent < items[-1]:
                items.pop()
        if item:
            items.append(len(item.group(0)) if item.group(2) else indent + 2)
        kept.append(line)
        blank = False
    return "\n".join(kept)


def slug(heading: str) -> str:
    """GitHub's anchor for a heading (github-slugger): its text as rendered, lower case, with only letters,
    combining marks, decimal digits, hyphens, underscores and spaces kept, and spaces as hyphens."""
    text = re.sub(r"\s+#+\s*$", "", heading.strip())  # a closing sequence of #s
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link or image: its text
    text = re.sub(r"<[^>]+>", "", text)
    kept = "".join(ch for ch in text.lower()
                   if unicodedata.category(ch)[0] in "LM" or unicodedata.category(ch) == "Nd" or ch in "-_ ")
    return kept.replace(" ", "-")


def slugs(page: Path) -> set[str]:
    """The anchors of a page's headings; a repeated one numbered -1, -2, ... as github-slugger numbers them."""
    occurrences: dict[str, int] = {}
    for heading in re.findall(r"^ {0,3}#{1,6} (.+)$", _prose(page.read_text(encoding="utf-8")), re.M):
        base = result = slug(heading)
        while result in occurrences:
            occurrences[base] += 1
            result = f"{base}-{occurrences[base]}"
        occurrences[result] = 0
    return set(occurrences)


def broken_links(page: Path) -> list[str]:
    text = INLINE.sub("", _prose(page.read_text(encoding="utf-8")))
    broken = []
    for target in LINK.findall(text) + REFERENCE.findall(text):
        if re.match(r"[a-z]+:", target):  # https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        file = page if not path else (ROOT / path.lstrip("/")) if path.startswith("/") else page.parent / path
        if not file.exists():
            broken.append(f"{target}: no such file")
        elif anchor and file.suffix == ".md" and anchor not in slugs(file):
            broken.append(f"{target}: no heading with that anchor")
    return broken


@pytest.mark.parametrize("heading, anchor", [
    ("A: b (c), d's", "a-b-c-ds"), ("Road rage: 10× the cutoffs — measured", "road-rage-10-the-cutoffs--measured"),
    ("`icarus train` ≥ 90%?", "icarus-train--90"), ("x² and ½", "x-and-"), ("See [the docs](x.md)", "see-the-docs"),
    ("Closed ##", "closed"), ("Café", "café")])
def test_a_heading_becomes_githubs_anchor(heading, anchor):
    assert slug(heading) == anchor


def test_repeated_headings_are_numbered_as_github_numbers_them(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("# Notes 1\n## Notes\n```\n# not a heading\n```\n## Notes\n", encoding="utf-8")
    assert slugs(page) == {"notes-1", "notes", "notes-2"}


def test_a_missing_file_or_heading_is_a_broken_link(tmp_path):
    (tmp_path / "other.md").write_text("# Diagnostics\n", encoding="utf-8")
    page = tmp_path / "p.md"
    page.write_text("# Top\n[a](other.md#diagnostics) [b](other.md#settings) [c](gone.md \"title\") [d](#top)\n"
                    "[e](#tops) [f](https://example.com/x#y) `[g](in-code.md)`\n```\n[h](fenced.md)\n```\n"
                    "    [i](indented.md)\n[ref]: lost.md\n", encoding="utf-8")
    assert broken_links(page) == ["other.md#settings: no heading with that anchor", "gone.md: no such file",
                                  "#tops: no heading with that anchor", "lost.md: no such file"]


def test_code_is_left_out_but_a_nested_list_items_lines_are_prose(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("# Top\n\n- item\n  - nested, [a](gone-a.md)\n\n        [b](code-b.md)\n\n"
                    "      - deeper item, [c](gone-c.md)\n\n          its paragraph, [d](gone-d.md)\n\n"
                    "Back at the margin.\n\n    [e](code-e.md)\n\n1. one\n\n   ```\n   [f](fenced-f.md)\n   ```\n",
                    encoding="utf-8")
    assert broken_links(page) == ["gone-a.md: no such file", "gone-c.md: no such file", "gone-d.md: no such file"]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_relative_links_resolve(page):
    assert not broken_links(page)
