"""Random text and random token soups: the parser and checker raise only the project's own errors."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import icarus_lang
from icarus_lang import IcarusCheckError, IcarusSyntaxError
from icarus_lang.freeway.vocabulary import freeway_vocabulary

VOCABULARY = freeway_vocabulary()
TOKENS = [
    "Drive", "P", "Q", "(", ")", "[", "]", ",", ":objective", ":requires", ":means", ":bogus", "commit",
    "*not*", "bind", "sequence", "true", "false", "?x", "?y", "?tti", "velocity", "cruise", "abs", "-", "+",
    "*", "/", "<", ">=", "=", "!=", "3", "2.5", '"s"', "; c\n", "\n", " ", "time-to-impact", "hard-brake",
    "car-ahead-center", "#", "{", "?", "1e", "-x",
]
SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def load(source: str) -> None:
    try:
        program = icarus_lang.loads(source, VOCABULARY, file="fuzz.icarus")
    except (IcarusSyntaxError, IcarusCheckError) as error:
        for d in error.diagnostics:
            assert d.span.line >= 1 and d.span.column >= 1
            d.render()
        return
    assert program.top in program.plans


@SETTINGS
@given(st.text(max_size=200))
def test_random_text(source):
    load(source)


@SETTINGS
@given(st.lists(st.sampled_from(TOKENS), max_size=60))
def test_token_soup(tokens):
    load(" ".join(tokens))


@SETTINGS
@given(st.lists(st.sampled_from(TOKENS), max_size=40))
def test_token_soup_inside_a_plan(tokens):
    load("Drive () :requires [ " + " ".join(tokens) + " ] :means [ cruise() ]")


def test_deep_nesting_is_a_syntax_error_not_a_crash():
    load("P () :requires [ " + "(" * 3000 + "true" + ")" * 3000 + " ] :means [ cruise() ]")
    load("P () :requires [ " + "*not* " * 3000 + "true ] :means [ cruise() ]")
