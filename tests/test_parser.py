"""The grammar: the paper's tables as printed, names and operators, and syntax errors with positions."""

from __future__ import annotations

from pathlib import Path

import pytest

from icarus_lang import IcarusSyntaxError, parse
from icarus_lang import nodes as n

TABLE_1 = """Drive ()
  :objective
  [ *not* (Emergency-brake())
    *not* (Avoid-trouble-ahead())
    Get-to-target-speed()
    *not* (Avoid-trouble-behind())
    Cruise()]
"""

TABLE_2 = """Avoid-trouble-ahead ()
:requires
[ bind (?c, car-ahead-center())
   velocity() > velocity(?c)
   bind (?tti, time-to-impact())
   bind (?rd, distance-ahead())
   bind (?rt, target-speed() - velocity())
   bind (?art, abs(?rt)) ]
:means
[ safe-cruise(?tti, ?rd, ?art)
   safe-slow-down (?tti, ?rd, ?rt)
   move-left (?art)
   move-right (?art) ]
"""


def call(name, *args):
    return n.Call(name, tuple(args), None)


def var(name):
    return n.Var(name, None)


def test_table_1_parses_as_printed():
    (plan,) = parse(TABLE_1).plans
    assert plan.name == "Drive" and plan.params == () and plan.requires is None and plan.means is None
    assert plan.objective == (
        n.Not(call("Emergency-brake"), None),
        n.Not(call("Avoid-trouble-ahead"), None),
        call("Get-to-target-speed"),
        n.Not(call("Avoid-trouble-behind"), None),
        call("Cruise"),
    )


def test_table_2_parses_as_printed():
    (plan,) = parse(TABLE_2).plans
    assert plan.objective is None
    assert plan.requires == (
        n.Bind(var("?c"), call("car-ahead-center"), None),
        n.Compare(">", call("velocity"), call("velocity", var("?c")), None),
        n.Bind(var("?tti"), call("time-to-impact"), None),
        n.Bind(var("?rd"), call("distance-ahead"), None),
        n.Bind(var("?rt"), n.Arith("-", call("target-speed"), call("velocity"), None), None),
        n.Bind(var("?art"), call("abs", var("?rt")), None),
    )
    assert plan.means.commit is False
    assert plan.means.options == (
        call("safe-cruise", var("?tti"), var("?rd"), var("?art")),
        call("safe-slow-down", var("?tti"), var("?rd"), var("?rt")),
        call("move-left", var("?art")),
        call("move-right", var("?art")),
    )


def test_spans_point_at_source():
    (plan,) = parse(TABLE_2, "t.icarus").plans
    compare = plan.requires[1]
    assert (compare.span.file, compare.span.line, compare.span.column) == ("t.icarus", 4, 4)
    assert compare.right.args[0].span.column == 26
    assert plan.name_span.end_column == len("Avoid-trouble-ahead") + 1


def expr(text):
    return parse(f"P () :means [ go({text}) ]").plans[0].means.options[0].args[0]


@pytest.mark.parametrize("text, expected", [
    ("a-b()", call("a-b")),
    ("a - b()", None),
    ("?x-1", n.Arith("-", var("?x"), n.Number(1, None), None)),
    ("?x-y", var("?x-y")),
    ("1 + 2 * 3", n.Arith("+", n.Number(1, None), n.Arith("*", n.Number(2, None), n.Number(3, None), None), None)),
    ("(1 + 2) * 3", n.Arith("*", n.Arith("+", n.Number(1, None), n.Number(2, None), None), n.Number(3, None), None)),
    ("10 - 2 - 3", n.Arith("-", n.Arith("-", n.Number(10, None), n.Number(2, None), None), n.Number(3, None), None)),
    ("-2 * 3", n.Arith("*", n.Negate(n.Number(2, None), None), n.Number(3, None), None)),
    ("1 + 2 < 4", n.Compare("<", n.Arith("+", n.Number(1, None), n.Number(2, None), None), n.Number(4, None), None)),
    ("?a = ?b", n.Compare("==", var("?a"), var("?b"), None)),
    ("2.5", n.Number(2.5, None)),
    (".5e1", n.Number(5.0, None)),
    ('"left"', n.String("left", None)),
    ("true", n.Boolean(True, None)),
    ("bind-it()", call("bind-it")),
])
def test_expressions(text, expected):
    if expected is None:  # `a - b()`: the name a needs parentheses, so this is a syntax error
        with pytest.raises(IcarusSyntaxError):
            expr(text)
        return
    assert expr(text) == expected


def test_integers_stay_integers():
    assert type(expr("3").value) is int and type(expr("3.0").value) is float


def test_comments_and_layout():
    program = parse("; a comment\nP ( ?a , ?b ) ; another\n :means [ ; inside\n go(?a) ]\nQ() :objective [ ]")
    assert [p.name for p in program.plans] == ["P", "Q"]
    assert [v.name for v in program.plans[0].params] == ["?a", "?b"]
    assert program.plans[1].objective == ()


def test_commit_and_sequence():
    plan = parse("P () :means commit [ a() b() ] :objective [ sequence [ a() *not* b() ] ]").plans[0]
    assert plan.means.commit is True
    assert plan.objective == (n.Sequence((call("a"), n.Not(call("b"), None)), None),)


def test_an_empty_file_has_no_plans():
    assert parse("; nothing\n").plans == ()


@pytest.mark.parametrize("source, line, column, message, hint", [
    ("P () :objective [ a(), b() ]", 1, 22, "unexpected ','", "separated by spaces"),
    ("P () :objective [ a() ", 1, 23, "unexpected end of the file", "no matching ']'"),
    ("P () :objective [ a( ]", 1, 22, "unexpected ']'", ""),
    ("P ()\n  :require [ a() ]", 2, 3, "unknown field :require", ":objective, :requires and :means"),
    ("P () :objective [ a() ] :objective [ b() ]", 1, 25, "two :objective fields", ""),
    ("P () :requires commit [ a() ]", 1, 16, "commit applies to :means", ""),
    ("P :means [ a() ]", 1, 3, "unexpected ':means'", ""),
    ("P () # c", 1, 6, "unexpected character '#'", "comments start with ';'"),
    ("P () :objective [ a() < b() < c() ]", 1, 29, "unexpected '<'", "do not chain"),
    ("P () :objective [ ?x = = 3 ]", 1, 24, "unexpected '='", "two comparison operators in a row"),
    ("P () :objective [ ?x < = 3 ]", 1, 24, "unexpected '='", "two comparison operators in a row"),
    ("P () :objective [ bind (x, 1) ]", 1, 25, "unexpected 'x'", ""),
    ("P () :objective [ 3 + ]", 1, 23, "unexpected ']'", ""),
    ("P (?a ?b) :means [ a() ]", 1, 7, "unexpected '?b'", ""),
    ("P () :means [ a() ] ]", 1, 21, "unexpected ']'", ""),
    # True is a name, so the parser wants its '(': the hint names the keyword.
    ("P () :requires [ True ] :means [ a() ]", 1, 23, "unexpected ']'", "lower case: true, not True"),
    ("P () :requires [ ?x = False\n] :means [ a() ]", 2, 1, "unexpected ']'", "lower case: false, not False"),
    ("P () :requires [ a() True ] :means [ a() ]", 1, 27, "unexpected ']'", "lower case: true, not True"),
    ("P () :requires [ a True ] :means [ a() ]", 1, 20, "unexpected 'True'", "lower case: true, not True"),
])
def test_syntax_errors_have_position_message_and_caret(source, line, column, message, hint):
    with pytest.raises(IcarusSyntaxError) as raised:
        parse(source, "bad.icarus")
    d = raised.value.diagnostic
    assert (d.span.file, d.span.line, d.span.column) == ("bad.icarus", line, column), d.render()
    assert message in d.message
    assert hint in d.hint
    rendered = d.render().splitlines()
    assert rendered[0].startswith(f"bad.icarus:{line}:{column}: error: ")
    caret = rendered[2].split("|", 1)[1]
    assert caret.index("^") == column  # one space after the bar, then column - 1 spaces


def test_true_in_lower_case_gets_no_truth_hint():
    with pytest.raises(IcarusSyntaxError) as raised:
        parse("P () :requires [ true x ] :means [ a() ]")
    assert raised.value.diagnostic.hint == "" and "unexpected ']'" in raised.value.diagnostic.message


DRIVE = (Path(__file__).resolve().parent.parent / "plans" / "drive.icarus").read_text(encoding="utf-8")


def _lark_tokens_before_an_error(source: str) -> int:
    """How many tokens Lark's lexer yields before the first character it rejects."""
    import lark

    from icarus_lang.parser import _lark

    count = 0
    try:
        for _ in _lark().lex(source):
            count += 1
    except lark.exceptions.UnexpectedInput:
        pass
    return count


@pytest.mark.parametrize("source", [
    "-" * 500, "1-" * 300, "?x-1" * 200, "a-b-c-1-2" * 100, "1.2.3.4.5" * 100, "1e5e5e5" * 100, ":a-b-" * 100,
    "*not**not*" * 100, "x-é-1" * 50, '"s"-"t"' * 100, "; c\n-" * 100, ".5.5" * 100, "a_1-b_2-3" * 100,
    "Drive () :means [ cruise() ]", DRIVE,
])
def test_the_token_limit_counts_at_least_what_lark_lexes(source):
    # The limit is checked with a regular expression before Lark runs; it must not let through
    # a file that Lark would lex into more tokens (a run of 870 KB of '-' once counted as one).
    from icarus_lang.parser import TOKEN_PATTERN

    assert TOKEN_PATTERN.subn("", source)[1] >= _lark_tokens_before_an_error(source)


def test_a_file_of_many_operators_is_too_long():
    with pytest.raises(IcarusSyntaxError, match="the file is too long: about 20,0"):
        parse("P () :requires [ 1 " + "-" * 20_000 + " 1 ] :means [ cruise() ]")


def test_the_driving_plan_is_far_below_the_token_limit():
    # The limit (docs/language.md) leaves a real plan file thirty times the room it needs.
    from icarus_lang.parser import MAX_TOKENS, TOKEN_PATTERN

    assert TOKEN_PATTERN.subn("", DRIVE)[1] * 30 < MAX_TOKENS
