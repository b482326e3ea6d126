"""Where each name stands in a document: plan heads, calls, variables, found from its tokens.

An editor asks about a file that is half typed most of the time, and such a
file does not parse. This index needs only the tokens, split the way the
grammar splits them (the parser's own token pattern), so go-to-definition,
references, the outline and hover keep working between two keystrokes. A
name at bracket depth 0 outside a head's parentheses is a plan head (the
grammar allows nothing else there); every other name is a use. In a file
that does not parse, an unclosed bracket would hide every plan below it, so
there a line that starts with a head (``name (?a, ?b)``) starts a plan
whatever the depth.

Lines and characters count from 0, in code points; the server converts them
to the client's units.
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass, field

from ..parser import TOKEN_PATTERN

KEYWORDS = ("bind", "sequence", "commit", "true", "false")
_NAME = r"[A-Za-z_]\w*(?:-[A-Za-z_]\w*)*"
HEAD_LINE = re.compile(rf"{_NAME}\s*\(\s*(?:\?{_NAME}(?:\s*,\s*\?{_NAME})*)?\s*\)\s*(?:[:;].*)?$")


@dataclass(frozen=True, slots=True)
class Token:
    """One token: ``kind`` is name, keyword, var, field, comment, string, number or punct."""

    kind: str
    text: str
    line: int
    start: int
    end: int

    def contains(self, line: int, character: int) -> bool:
        """Whether a cursor at (line, character) touches this token (its end counts: the cursor after a word)."""
        return line == self.line and self.start <= character <= self.end


@dataclass
class PlanHead:
    """A plan as the outline sees it: its name token, parameters, the lines it spans, its leading comment."""

    name: Token
    params: tuple[str, ...]
    end_line: int
    end_character: int
    doc: str = ""
    variables: list[str] = field(default_factory=list)  # every ?variable written in it, first use first


def _kind(text: str) -> str:
    first = text[0]
    if first == ";":
        return "comment"
    if first == '"':
        return "string"
    if first == "?":
        return "var"
    if first == ":" and len(text) > 1:
        return "field"
    if text == "*not*":
        return "keyword"
    if first.isalpha() or first == "_":
        return "keyword" if text in KEYWORDS else "name"
    if first.isdigit() or (first == "." and len(text) > 1):
        return "number"
    return "punct"


class Index:
    """The tokens of one document and what they say about its names."""

    def __init__(self, source: str, parses: bool = True):
        self.parses = parses
        self.lines = source.splitlines()
        starts = [0]
        for offset, char in enumerate(source):
            if char == "\n":
                starts.append(offset + 1)
        self.tokens: list[Token] = []
        for match in TOKEN_PATTERN.finditer(source):
            line = bisect.bisect_right(starts, match.start()) - 1
            start = match.start() - starts[line]
            self.tokens.append(Token(_kind(match.group()), match.group(), line, start, start + len(match.group())))
        self.plans: list[PlanHead] = []
        self.uses: list[Token] = []  # names called inside a plan's fields
        self._scan()

    def _scan(self) -> None:
        brackets = parens = 0
        current: PlanHead | None = None
        params: list[str] | None = None  # collecting a head's parameters
        last_code: Token | None = None
        for token in self.tokens:
            if token.kind == "comment":
                continue
            if token.kind == "name" and (brackets or parens) and self._head_line(token):
                brackets = parens = 0
            if token.kind == "name" and brackets == 0 and parens == 0:
                if current:
                    self._close(current, last_code)
                current = PlanHead(token, (), token.line, token.end, self._doc_above(token.line))
                self.plans.append(current)
                params = []
            elif token.kind == "name":
                self.uses.append(token)
            elif token.kind == "var" and current is not None:
                if params is not None and brackets == 0:
                    params.append(token.text)
                if token.text not in current.variables:
                    current.variables.append(token.text)
            brackets += (token.text == "[") - (token.text == "]" and brackets > 0)
            parens += (token.text == "(") - (token.text == ")" and parens > 0)
            if params is not None and token.text == ")" and brackets == 0 and parens == 0 and current:
                current.params, params = tuple(params), None
            last_code = token
        if current:
            self._close(current, last_code)

    def _head_line(self, token: Token) -> bool:
        return not self.parses and token.start == 0 and HEAD_LINE.match(self.lines[token.line]) is not None

    @staticmethod
    def _close(plan: PlanHead, last: Token | None) -> None:
        if last is not None:
            plan.end_line, plan.end_character = last.line, last.end

    def _doc_above(self, line: int) -> str:
        """The comment lines right above a plan's head (no blank line between): the plan's description."""
        comments = []
        while line > 0 and self.lines[line - 1].lstrip().startswith(";"):
            line -= 1
            comments.append(self.lines[line].lstrip().lstrip(";").strip())
        return " ".join(reversed(comments)).strip()

    def token_at(self, line: int, character: int) -> Token | None:
        """The name, variable or field under the cursor (a word's end counts, as after typing it)."""
        for token in self.tokens:
            if token.contains(line, character) and token.kind in ("name", "var", "field", "keyword"):
                return token
        return None

    def definitions(self, name: str) -> list[Token]:
        return [plan.name for plan in self.plans if plan.name.text == name]

    def references(self, name: str) -> list[Token]:
        return [token for token in self.uses if token.text == name]

    def plan(self, name: str) -> PlanHead | None:
        return next((plan for plan in self.plans if plan.name.text == name), None)

    def plan_around(self, line: int) -> PlanHead | None:
        """The plan whose text the line is in (the last head at or above it)."""
        around = None
        for plan in self.plans:
            if plan.name.line <= line:
                around = plan
        return around
