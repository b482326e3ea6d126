"""Apply the TextMate grammar in editors/vscode/syntaxes to text, the way an editor does, with Python's re.

The grammar has only single-line ``match`` rules (no begin/end), written in
the part of Oniguruma's syntax that Python's ``re`` shares, so this small
loop scopes a line as VS Code does: at each position the rule whose match
starts first wins, the earlier rule on a tie, and the text it did not match
keeps no scope. The tests check the grammar with it; the session picture
colours its source with it.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

GRAMMAR = Path(__file__).resolve().parent / "vscode" / "syntaxes" / "icarus.tmLanguage.json"


def rules(grammar: dict | None = None) -> list[tuple[str, re.Pattern]]:
    """(scope name, compiled pattern) for each top-level include, in the grammar's order."""
    grammar = grammar or json.loads(GRAMMAR.read_text(encoding="utf-8"))
    compiled = []
    for include in grammar["patterns"]:
        rule = grammar["repository"][include["include"].removeprefix("#")]
        compiled.append((rule["name"], re.compile(rule["match"])))
    return compiled


def scope_line(line: str, compiled: list[tuple[str, re.Pattern]]) -> list[tuple[str, str | None]]:
    """The line cut into (text, scope) pieces; text no rule matched has scope None."""
    pieces: list[tuple[str, str | None]] = []
    position = 0
    while position < len(line):
        best = None
        for scope, pattern in compiled:
            match = pattern.search(line, position)
            if match and match.end() > match.start() and (best is None or match.start() < best[1].start()):
                best = (scope, match)
        if best is None:
            pieces.append((line[position:], None))
            break
        scope, match = best
        if match.start() > position:
            pieces.append((line[position:match.start()], None))
        pieces.append((match.group(), scope))
        position = match.end()
    return pieces
