"""Draw docs/lsp-session.svg: what an editor shows, from a real ``icarus lsp`` session's own answers.

It opens plans/drive.icarus with one name misspelt, as an editor would,
takes the diagnostics the server publishes and its hover on a sensor, and
draws the lines around them: colours from the TextMate grammar (applied by
editors/textmate.py), the diagnostic under its range, the hover box under
the word. It is not a capture of an editor's window; the text in it is the
server's, word for word. Run it from the checkout after changing the server
or the grammar:

    .venv/bin/python editors/session_picture.py            # writes docs/lsp-session.svg
    .venv/bin/python editors/session_picture.py --text     # the same as plain text, on stdout
"""

from __future__ import annotations

import asyncio
import sys
from pathlib import Path

from lsprotocol import types as lsp
from rich.console import Console
from rich.markdown import Markdown
from rich.padding import Padding
from rich.panel import Panel
from rich.text import Text

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "editors"))
import textmate  # noqa: E402

from icarus_lang.lsp.client import session  # noqa: E402

URI = "file:///drive.icarus"
SOURCE = (ROOT / "plans" / "drive.icarus").read_text().replace("hard-brake()", "hard-brak()")
FIRST, LAST = 19, 28  # the lines drawn (0-based, inclusive): Emergency-brake and the start of Avoid-trouble-ahead
HOVERED = ("time-to-impact", 21)  # the word hovered, and its line
STYLES = {
    "comment": "green", "keyword.other.field": "bold blue", "keyword": "magenta", "variable": "cyan",
    "constant": "yellow", "entity.name.function.definition": "bold yellow", "support.function": "bright_cyan",
    "entity.name.function.call": "bright_white", "punctuation": "white",
}


def style_of(scope: str | None) -> str:
    for prefix, style in STYLES.items():
        if scope and scope.startswith(prefix):
            return style
    return "white"


async def script(client, results: dict) -> None:
    client.text_document_did_open(lsp.DidOpenTextDocumentParams(
        lsp.TextDocumentItem(uri=URI, language_id="icarus", version=1, text=SOURCE)))
    results["diagnostics"] = await client.diagnostics_of(1)
    word, line = HOVERED
    position = lsp.Position(line, SOURCE.splitlines()[line].index(word) + 2)
    results["hover"] = await client.ask(client.text_document_hover_async, lsp.HoverParams(
        text_document=lsp.TextDocumentIdentifier(URI), position=position))


def draw(results: dict, console: Console) -> None:
    compiled = textmate.rules()
    lines = SOURCE.splitlines()
    width = len(str(LAST + 1))
    console.print(Text(" drive.icarus  (hard-brake misspelt on purpose)", style="bold"))
    for number in range(FIRST, LAST + 1):
        row = Text(f" {number + 1:>{width}} │ ", style="dim")
        for piece, scope in textmate.scope_line(lines[number], compiled):
            row.append(piece, style=style_of(scope))
        console.print(row)
        gutter = " " * (width + 2) + "│ "
        for diagnostic in results["diagnostics"]:
            if diagnostic.range.start.line == number:
                start, end = diagnostic.range.start.character, diagnostic.range.end.character
                console.print(Text(gutter, style="dim") + Text(" " * start + "~" * max(1, end - start), style="bold red"))
                for part in diagnostic.message.split("\n"):
                    console.print(Text(gutter, style="dim") + Text(" " * start + part, style="red"))
        hover = results["hover"]
        if hover is not None and hover.range.start.line == number:
            box = Panel(Markdown(hover.contents.value), width=62, border_style="bright_black", title="hover",
                        title_align="left")
            console.print(Padding(box, (0, 0, 0, len(gutter) + hover.range.start.character)))


def main() -> None:
    results = asyncio.run(session([], script, str(ROOT)))
    if "--text" in sys.argv:
        draw(results, Console(width=100, color_system=None))
        return
    console = Console(record=True, width=100, file=open("/dev/null", "w"))  # noqa: SIM115 (recorded, not shown)
    draw(results, console)
    svg = console.export_svg(title="icarus lsp: a real session's diagnostics and hover")
    out = ROOT / "docs" / "lsp-session.svg"
    from icarus_lang.models import write_atomically

    write_atomically(out, svg)
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
