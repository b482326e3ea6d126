"""Text to syntax tree: Lark parses ``grammar/icarus.lark``; a transformer builds nodes.

No Lark object leaves this module: callers get :class:`nodes.Program` or an
:class:`IcarusSyntaxError` whose diagnostic points at the offending token.
"""

from __future__ import annotations

import math
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path

import lark
from lark import Lark, Token, Tree, v_args
from lark.visitors import Transformer_NonRecursive

from . import collector
from . import nodes as n
from .errors import Diagnostic, IcarusSyntaxError, source_line
from .stack import NESTING_LIMIT, make_room, restore

# The longest plan file, in tokens (names, numbers, brackets, ...) and in characters. Loading costs
# about 60 us of CPU a statement (parse, check, compile and the plan tree; a statement can be
# one token, `true`), so a file at the limit loads in about a second; plans/drive.icarus has
# 491 tokens, a 33rd of the limit.
MAX_TOKENS = 16_384
MAX_SOURCE = 2**20
# Counts tokens the way the grammar splits them, at the speed of re. It may count more than Lark
# lexes (a comment is one) but never fewer before the first character Lark rejects: a name joins
# parts with '-' only before a letter, as NAME does, so '1-1-1' and '-----' count every '-'
# (tests/test_parser.py checks it against Lark's lexer). The language server indexes names with it.
TOKEN_PATTERN = re.compile(r';[^\n]*|"[^"\n]*"|\*not\*|[?:]?[A-Za-z_]\w*(?:-[A-Za-z_]\w*)*'
                           r'|\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+|\S')

# Lark's deepest stack, when it first builds the parser from the grammar (about 150 measured).
_PARSER_FRAMES = 400

FIELDS = (":objective", ":requires", ":means")

# Names of grammar terminals as a plan author would call them.
_TOKEN_NAMES = {
    "NAME": "a name", "VAR": "a ?variable", "NUMBER": "a number", "STRING": "a string",
    "FIELD_NAME": "a field (:objective, :requires or :means)", "LSQB": "'['", "RSQB": "']'",
    "LPAR": "'('", "RPAR": "')'", "COMMA": "','", "NOT": "*not*", "BIND": "bind",
    "SEQUENCE": "sequence", "COMMIT": "commit", "TRUE": "true", "FALSE": "false",
    "COMP_OP": "a comparison", "PLUS": "'+'", "MINUS": "'-'", "MUL_OP": "'*' or '/'",
    "$END": "the end of the file",
}


def _grammar_text() -> str:
    # Installed, the grammar ships inside the package (pyproject maps grammar/
    # to icarus_lang/grammar); in a source checkout it sits beside the package.
    shipped = resources.files("icarus_lang").joinpath("grammar/icarus.lark")
    if shipped.is_file():
        return shipped.read_text(encoding="utf-8")
    return (Path(__file__).resolve().parent.parent / "grammar" / "icarus.lark").read_text(encoding="utf-8")


@lru_cache(maxsize=1)
def _lark() -> Lark:
    return Lark(_grammar_text(), parser="lalr", propagate_positions=True, maybe_placeholders=True)


def parse(source: str, file: str = "<string>") -> n.Program:
    """Parse Icarus source text into a :class:`nodes.Program`.

    Lark's LALR parser and the tree builder are both iterative; nesting beyond
    :data:`stack.NESTING_LIMIT` is refused here so that the recursive passes
    after this one have a known bound.
    """
    too_long = (f"{len(source):,} characters, and plan files are at most {MAX_SOURCE:,}" if len(source) > MAX_SOURCE
                else "")
    if not too_long:
        tokens = TOKEN_PATTERN.subn("", source)[1]
        if tokens > MAX_TOKENS:
            too_long = f"about {tokens:,} tokens, and plan files are at most {MAX_TOKENS:,}"
    if too_long:
        raise IcarusSyntaxError(Diagnostic("error", f"the file is too long: {too_long}", n.Span(file, 1, 1, 1, 1),
                                           "", "split it, or generate fewer plans"))
    with collector.paused():
        previous = make_room(_PARSER_FRAMES)
        try:
            tree = _lark().parse(source)
        except lark.exceptions.UnexpectedInput as error:
            raise IcarusSyntaxError(_diagnose(error, source, file)) from None
        finally:
            restore(previous)
        try:
            _refuse_deep_nesting(tree, file, source)
            return _Build(file, source).transform(tree)
        except lark.exceptions.VisitError as error:
            if isinstance(error.orig_exc, IcarusSyntaxError):
                raise error.orig_exc from None
            raise


# Rules that frame statements rather than nest them: a sequence's steps are one level below it.
_FRAMING = {"start", "plan", "field", "block"}


def _refuse_deep_nesting(tree: Tree, file: str, source: str) -> None:
    """A syntax error at the first statement or expression nested past the limit."""
    todo = [(tree, 0)]
    while todo:
        node, level = todo.pop()
        if node.data not in _FRAMING:
            level += 1
            if level > NESTING_LIMIT:
                meta = node.meta
                span = n.Span(file, meta.line, meta.column, meta.line, meta.column + 1)
                raise IcarusSyntaxError(Diagnostic(
                    "error", f"statements and expressions nested more than {NESTING_LIMIT} deep", span,
                    source_line(source, meta.line),
                    "each *not*, '-', call and operator nests one level, a chain such as a + b + c one per "
                    "operator: bind parts to variables first"))
        todo.extend((child, level) for child in node.children if isinstance(child, Tree))


def parse_file(path: str | Path) -> n.Program:
    """Read and parse a ``.icarus`` file; the file name goes into every span."""
    path = Path(path)
    size = path.stat().st_size
    if size > 4 * MAX_SOURCE:  # not read at all: even at 4 bytes a character it is too long
        span = n.Span(str(path), 1, 1, 1, 1)
        raise IcarusSyntaxError(Diagnostic(
            "error", f"the file is too long: {size:,} bytes, and plan files are at most {MAX_SOURCE:,} characters", span))
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as error:
        span = n.Span(str(path), 1, 1, 1, 2)
        raise IcarusSyntaxError(Diagnostic("error", f"not a text file (not UTF-8 at byte {error.start})", span)) from None
    return parse(text, str(path))


def _span(file: str, meta) -> n.Span:
    if getattr(meta, "empty", False):
        return n.Span(file, 1, 1, 1, 1)
    return n.Span(file, meta.line, meta.column, meta.end_line, meta.end_column)


def _token_span(file: str, token: Token) -> n.Span:
    return n.Span(file, token.line, token.column, token.end_line, token.end_column)


def _diagnose(error: lark.exceptions.UnexpectedInput, source: str, file: str) -> Diagnostic:
    line, column = getattr(error, "line", 1) or 1, getattr(error, "column", 1) or 1
    width = 1
    if isinstance(error, lark.exceptions.UnexpectedCharacters):
        char = source[error.pos_in_stream] if error.pos_in_stream < len(source) else ""
        message = f"unexpected character {char!r}"
        hint = "comments start with ';'" if char in "#/" else ""
    elif isinstance(error, lark.exceptions.UnexpectedToken):
        token = error.token
        if token.type == "$END":
            lines = source.splitlines() or [""]
            line, column = len(lines), len(lines[-1]) + 1
            found = "end of the file"
        else:
            width = max(1, len(str(token)))
            found = repr(str(token))
        message = f"unexpected {found}; expected {_one_of(_expected_names(set(error.expected)))}"
        hint = _truth_hint(source, token) or _hint(error, token)
    else:  # UnexpectedEOF
        lines = source.splitlines() or [""]
        line, column = len(lines), len(lines[-1]) + 1
        message, hint = "unexpected end of the file", ""
    span = n.Span(file, line, column, line, column + width)
    return Diagnostic("error", message, span, source_line(source, line), hint)


_STATEMENT_START = {"NOT", "BIND", "SEQUENCE", "NAME", "VAR", "NUMBER", "STRING", "TRUE", "FALSE", "LPAR", "MINUS"}
_OPERATORS = {"COMP_OP", "PLUS", "MINUS", "MUL_OP"}


def _expected_names(expected: set[str]) -> list[str]:
    """Lark's expected terminals, with the usual groups named as one thing."""
    names = []
    if _STATEMENT_START <= expected:
        expected -= _STATEMENT_START
        names.append("a statement")
    if _OPERATORS <= expected | {"MINUS"} and "COMP_OP" in expected:
        expected -= _OPERATORS
        names.append("an operator")
    names += sorted({_TOKEN_NAMES.get(t, t) for t in expected if not t.startswith("__")})
    return names


def _one_of(names: list[str]) -> str:
    if len(names) <= 1:
        return names[0] if names else "nothing more"
    return ", ".join(names[:-1]) + " or " + names[-1]


_TRUTH_SPELLINGS = {"True": "true", "TRUE": "true", "False": "false", "FALSE": "false"}
_WORD_BEFORE = re.compile(r"([A-Za-z_][A-Za-z0-9_-]*)\s*$")


def _truth_hint(source: str, token: Token) -> str:
    """``True`` is a name (a call without its parentheses); the keyword is ``true``."""
    word = str(token) if token.type == "NAME" else ""
    if word not in _TRUTH_SPELLINGS and token.start_pos is not None:
        before = _WORD_BEFORE.search(source, max(0, token.start_pos - 40), token.start_pos)
        word = before.group(1) if before else ""
    if word in _TRUTH_SPELLINGS:
        return f"the truth values are written in lower case: {_TRUTH_SPELLINGS[word]}, not {word}"
    return ""


def _hint(error: lark.exceptions.UnexpectedToken, token: Token) -> str:
    expected = set(error.expected)
    if token.type == "COMMA" and "RSQB" in expected:
        return "statements in a field are separated by spaces or new lines, not commas"
    if token.type == "$END" and "RSQB" in expected:
        return "a field's '[' has no matching ']'"
    if token.type == "$END" and "RPAR" in expected:
        return "a '(' has no matching ')'"
    if token.type == "LSQB" and "FIELD_NAME" in expected:
        return "a field starts with its name: :objective, :requires or :means"
    if token.type == "NAME" and "LPAR" in expected:
        return "a plan's head needs parentheses, e.g. Drive ()"
    if token.type == "COMP_OP" and "COMP_OP" not in expected:
        if expected & {"PLUS", "MUL_OP"}:  # after a value: a second comparison of it
            return "comparisons do not chain; write two statements"
        return "two comparison operators in a row: a comparison is a value, one operator, a value (?x = 3)"
    return ""


class _Build(Transformer_NonRecursive):
    """Lark tree to nodes; each method is one grammar rule or alias."""

    def __init__(self, file: str, source: str):
        super().__init__()
        self.file, self.source = file, source

    def _fail(self, message: str, span: n.Span, hint: str = ""):
        raise IcarusSyntaxError(Diagnostic("error", message, span, source_line(self.source, span.line), hint))

    def start(self, plans):
        return n.Program(self.file, tuple(plans), self.source)

    @v_args(meta=True)
    def plan(self, meta, children):
        name, *rest = children
        params = tuple(n.Var(str(t), _token_span(self.file, t)) for t in rest if isinstance(t, Token))
        fields = {}
        for field_name, value, span in (c for c in rest if isinstance(c, tuple)):
            if field_name in fields:
                self._fail(f"plan {name} has two {field_name} fields", span)
            fields[field_name] = value
        return n.Plan(
            str(name), params, fields.get(":objective"), fields.get(":requires"), fields.get(":means"),
            _span(self.file, meta), _token_span(self.file, name),
        )

    def field(self, children):
        name, commit, block = children
        span = _token_span(self.file, name)
        if str(name) not in FIELDS:
            self._fail(f"unknown field {name}", span, "the fields are :objective, :requires and :means")
        if commit is not None and str(name) != ":means":
            self._fail(f"commit applies to :means, not {name}", _token_span(self.file, commit))
        statements, block_span = block
        if str(name) == ":means":
            return (str(name), n.Means(statements, commit is not None, block_span), span)
        return (str(name), statements, span)

    @v_args(meta=True)
    def block(self, meta, statements):
        return tuple(statements), _span(self.file, meta)

    @v_args(meta=True)
    def negation(self, meta, children):
        return n.Not(children[1], _span(self.file, meta))

    @v_args(meta=True)
    def bind(self, meta, children):
        _, var, expr = children
        return n.Bind(n.Var(str(var), _token_span(self.file, var)), expr, _span(self.file, meta))

    @v_args(meta=True)
    def sequence(self, meta, children):
        return n.Sequence(children[1][0], _span(self.file, meta))

    @v_args(meta=True)
    def compare(self, meta, children):
        left, op, right = children
        return n.Compare("==" if op == "=" else str(op), left, right, _span(self.file, meta))

    @v_args(meta=True)
    def arith(self, meta, children):
        left, op, right = children
        return n.Arith(str(op), left, right, _span(self.file, meta))

    @v_args(meta=True)
    def negate(self, meta, children):
        return n.Negate(children[1], _span(self.file, meta))

    @v_args(meta=True)
    def number(self, meta, children):
        text = str(children[0])
        # Integers beyond 15 digits are floats: exact ints that large would only overflow
        # later, when arithmetic mixes them with the sensors' floats.
        value = int(text) if text.isdigit() and len(text) <= 15 else float(text)
        if not math.isfinite(value):
            self._fail("number too large: numbers are at most about 1.8e308", _span(self.file, meta))
        return n.Number(value, _span(self.file, meta))

    @v_args(meta=True)
    def string(self, meta, children):
        return n.String(str(children[0])[1:-1], _span(self.file, meta))

    @v_args(meta=True)
    def true(self, meta, children):
        return n.Boolean(True, _span(self.file, meta))

    @v_args(meta=True)
    def false(self, meta, children):
        return n.Boolean(False, _span(self.file, meta))

    @v_args(meta=True)
    def var(self, meta, children):
        return n.Var(str(children[0]), _span(self.file, meta))

    @v_args(meta=True)
    def call(self, meta, children):
        name, *args = children
        return n.Call(str(name), tuple(a for a in args if a is not None), _span(self.file, meta))
