"""The language server's token index and analysis (plain Python, no pygls): what hover, definition,
references and the outline are built on, on files that parse and on files that do not."""

from __future__ import annotations

from pathlib import Path

from icarus_lang.freeway.vocabulary import freeway_vocabulary
from icarus_lang.lsp.analysis import analyse, arity_text, completions, hover
from icarus_lang.lsp.index import Index

DRIVE = (Path(__file__).resolve().parent.parent / "plans" / "drive.icarus").read_text()


def test_heads_are_names_outside_brackets_and_calls_are_the_rest():
    index = Index("A (?x) :means [ b-c(?x) A(1) ]\n; A(2) in a comment\nb-c (?y) :requires [ ?y-1 > 0 ]\n")
    assert [(p.name.text, p.params, p.name.line) for p in index.plans] == [("A", ("?x",), 0), ("b-c", ("?y",), 2)]
    assert [(t.text, t.line, t.start) for t in index.uses] == [("b-c", 0, 16), ("A", 0, 24)]
    assert index.plan("b-c").variables == ["?y"]  # ?y-1 is ?y minus 1, as the grammar reads it


def test_a_file_that_does_not_parse_still_has_its_plans_and_calls():
    broken = DRIVE.replace("Too-close ()\n", "Too-close (\n")
    analysis = analyse(broken, "drive.icarus", freeway_vocabulary())
    assert analysis.program is None and len(analysis.diagnostics) == 1
    assert [p.name.text for p in analysis.index.plans] == [p.name.text for p in Index(DRIVE).plans]
    assert len(analysis.index.references("Too-close")) == 3


def test_a_plans_description_is_the_comment_right_above_its_head():
    index = Index("; not this one\n\n; Two lines\n; of doc.\nA () :means [ b() ]\nB () :means [ b() ]\n")
    assert index.plan("A").doc == "Two lines of doc."
    assert index.plan("B").doc == ""


def test_the_cursor_just_after_a_word_is_on_it():
    index = Index("A () :means [ cruise() ]")
    assert index.token_at(0, 14).text == "cruise" and index.token_at(0, 20).text == "cruise"
    assert index.token_at(0, 21) is None  # on '(' after the end: punctuation is not asked about


def test_hover_and_completion_of_variables_are_the_enclosing_plans():
    source = "A (?a) :requires [ bind (?b, lane()) ] :means [ B(?b) ]\nB (?c) :means [ cruise() ]\n"
    analysis = analyse(source, "x", freeway_vocabulary())
    token, text = hover(analysis, freeway_vocabulary(), 0, 4)
    assert token.text == "?a" and text == "**?a** parameter of plan A"
    assert [c.label for c in completions(analysis, freeway_vocabulary(), 0, 26)] == ["?a", "?b"]
    assert [c.label for c in completions(analysis, freeway_vocabulary(), 1, 5)] == ["?c"]


def test_arities_read_as_english():
    assert [arity_text(a) for a in ((0,), (1,), (0, 1), (2, 3, 4), (1, 3))] == [
        "0 arguments", "1 argument", "0 or 1 arguments", "2 to 4 arguments", "1 or 3 arguments"]


def test_nothing_is_offered_inside_a_comment_or_a_string():
    source = 'A () :requires [ bind (?s, "lane") ] ; a comment\n'
    analysis = analyse(source, "x", freeway_vocabulary())
    offered = [len(completions(analysis, freeway_vocabulary(), 0, c)) for c in
               (source.index('"') + 2, source.index(";") + 3, source.index("bind") + 2, source.index('")') + 1)]
    assert offered[:2] == [0, 0] and offered[2] > 20 and offered[3] > 20  # after the closing quote: code again
