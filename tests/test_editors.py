"""The editor files: the TextMate grammar scopes plans/drive.icarus as the language's own lexer splits it,
and the VS Code extension's files are valid and point at each other."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
VSCODE = ROOT / "editors" / "vscode"
sys.path.insert(0, str(ROOT / "editors"))
import textmate  # noqa: E402

from icarus_lang.builtins import BUILTINS  # noqa: E402
from icarus_lang.lsp.index import Index  # noqa: E402

DRIVE = (ROOT / "plans" / "drive.icarus").read_text()


@pytest.fixture(scope="module")
def scoped() -> list[list[tuple[str, str | None]]]:
    compiled = textmate.rules()
    return [textmate.scope_line(line, compiled) for line in DRIVE.splitlines()]


def scope_at(scoped, line: int, start: int) -> tuple[str, str | None]:
    """The piece of the scoped line that begins at character ``start``."""
    position = 0
    for text, scope in scoped[line]:
        if position == start:
            return text, scope
        position += len(text)
    raise AssertionError(f"no piece starts at {line}:{start}")


def test_the_grammar_is_json_and_every_pattern_compiles_with_re():
    grammar = json.loads(textmate.GRAMMAR.read_text())
    assert grammar["scopeName"] == "source.icarus"
    for rule in grammar["repository"].values():
        re.compile(rule["match"])
    assert {p["include"] for p in grammar["patterns"]} == {f"#{k}" for k in grammar["repository"]}


def test_every_token_gets_the_scope_of_its_kind(scoped):
    # The lexer's kinds (the parser's own token pattern) against the grammar's scopes, token by token.
    expected = {"comment": "comment.line.semicolon.icarus", "string": "string.quoted.double.icarus",
                "var": "variable.other.icarus", "field": "keyword.other.field.icarus",
                "number": "constant.numeric.icarus"}
    index = Index(DRIVE)
    heads = {(plan.name.line, plan.name.start) for plan in index.plans}
    seen = set()
    for token in index.tokens:
        text, scope = scope_at(scoped, token.line, token.start)
        if token.kind in expected:
            want = expected[token.kind]
        elif token.kind == "keyword":
            want = "keyword.operator.logical.not.icarus" if token.text == "*not*" else "keyword.control.icarus"
        elif token.kind == "name":
            want = ("entity.name.function.definition.icarus" if (token.line, token.start) in heads
                    else "support.function.builtin.icarus" if token.text in BUILTINS
                    else "entity.name.function.call.icarus")
        else:
            continue
        assert (text, scope) == (token.text, want), f"line {token.line + 1}: {token.text}"
        seen.add(want)
    assert len(seen) == 9  # drive.icarus has every kind but strings and booleans


def test_keywords_inside_names_and_numbers_after_names_are_not_highlighted():
    compiled = textmate.rules()
    pieces = dict((text, scope) for text, scope in textmate.scope_line("  [ rebind-x(?v1) bind (?x, 1) ]", compiled))
    assert pieces["rebind-x"] == "entity.name.function.call.icarus"
    assert pieces["?v1"] == "variable.other.icarus" and pieces["1"] == "constant.numeric.icarus"
    assert pieces["bind"] == "keyword.control.icarus"


def test_the_extension_files_refer_to_each_other():
    package = json.loads((VSCODE / "package.json").read_text())
    [language] = package["contributes"]["languages"]
    [grammar] = package["contributes"]["grammars"]
    assert language["extensions"] == [".icarus"] and grammar["language"] == language["id"]
    assert (VSCODE / grammar["path"]).resolve() == textmate.GRAMMAR
    configuration = json.loads((VSCODE / language["configuration"]).read_text())
    assert configuration["comments"]["lineComment"] == ";"
    word = re.compile(configuration["wordPattern"])
    assert word.fullmatch("time-to-impact") and word.fullmatch("?tti") and word.fullmatch(":means")
    assert (VSCODE / package["main"]).is_file() and "vscode-languageclient" in package["dependencies"]
    assert package["contributes"]["configuration"]["properties"]["icarus.server.command"]["default"] == ["icarus", "lsp"]
