"""The project's errors and the diagnostics they carry.

Every problem in a plan file is a :class:`Diagnostic` with a span; rendering it
as text (file:line:column, the source line and a caret run) happens here so
that the CLI and the library give the same message.
"""

from __future__ import annotations

import unicodedata
from dataclasses import dataclass
from typing import Literal

from .nodes import Span

Severity = Literal["error", "warning"]

# A quoted source line longer than this shows only a window of it around the caret (characters).
QUOTE_WIDTH = 100
# Context kept before the caret when a line is cut to QUOTE_WIDTH (characters).
QUOTE_BEFORE = 40
# Diagnostics rendered before "... and N more": the rest only repeat the pattern of the first ones.
MAX_SHOWN = 10


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One problem found in a plan file."""

    severity: Severity
    message: str
    span: Span
    source_line: str = ""
    hint: str = ""

    def render(self) -> str:
        """The diagnostic as plain text: location, message, source line (a window of a long one), caret."""
        lines = [f"{self.span}: {self.severity}: {self.message}"]
        if self.source_line:
            number = str(self.span.line)
            gutter = " " * len(number)
            width = 1
            if self.span.end_line == self.span.line:
                width = max(1, self.span.end_column - self.span.column)
            width = min(width, max(1, len(self.source_line) - self.span.column + 1))
            quoted, column = _window(self.source_line, self.span.column)
            width = min(width, max(1, len(quoted) - column + 1))
            # Under the characters as a terminal draws them: a wide one (日) takes two cells.
            caret = " " * cells(quoted[:column - 1]) + "^" * max(1, cells(quoted[column - 1:column - 1 + width]))
            lines.append(f" {number} | {quoted}")
            lines.append(f" {gutter} | {caret}")
        if self.hint:
            lines.append(f"   = hint: {self.hint}")
        return "\n".join(lines)


def _window(text: str, column: int) -> tuple[str, int]:
    """At most QUOTE_WIDTH characters of ``text`` around 1-based ``column``, and the column in them."""
    if len(text) <= QUOTE_WIDTH:
        return text, column
    start = max(0, min(column - 1 - QUOTE_BEFORE, len(text) - QUOTE_WIDTH))
    quoted = text[start:start + QUOTE_WIDTH]
    head, tail = "..." if start else "", "..." if start + QUOTE_WIDTH < len(text) else ""
    return head + quoted + tail, column - start + len(head)


def cells(text: str) -> int:
    """The terminal cells ``text`` takes: two for a wide East Asian character, none for a combining mark."""
    if text.isascii():
        return len(text)
    return sum(0 if unicodedata.combining(c) else 2 if unicodedata.east_asian_width(c) in "WF" else 1 for c in text)


def source_line(source: str, line: int) -> str:
    """The text of 1-based ``line`` of ``source``, tabs expanded to one space."""
    return SourceLines(source)[line]


class SourceLines:
    """A source's lines for quoting, split once: many diagnostics on one line share its text."""

    def __init__(self, source: str):
        self._lines = source.splitlines()
        self._quoted: dict[int, str] = {}

    def __getitem__(self, line: int) -> str:
        if line not in self._quoted:
            self._quoted[line] = self._lines[line - 1].replace("\t", " ") if 1 <= line <= len(self._lines) else ""
        return self._quoted[line]


def render_all(diagnostics, limit: int = MAX_SHOWN) -> tuple[list[Diagnostic], str]:
    """The first ``limit`` diagnostics, and ``... and N more errors`` for the rest ('' if none)."""
    rest = diagnostics[limit:]
    if not rest:
        return list(diagnostics), ""
    counts = [(sum(d.severity == s for d in rest), s) for s in ("error", "warning")]
    parts = [f"{k:,} more {s}{'s' * (k != 1)}" for k, s in counts if k]
    return list(diagnostics[:limit]), "... and " + " and ".join(parts)


class IcarusError(Exception):
    """Base of every error this project raises on purpose."""


class IcarusSyntaxError(IcarusError):
    """A plan file that does not parse."""

    def __init__(self, diagnostic: Diagnostic):
        super().__init__(diagnostic.render())
        self.diagnostic = diagnostic
        self.diagnostics = (diagnostic,)


class IcarusCheckError(IcarusError):
    """A plan file that parses but fails the load-time checks; holds all problems."""

    def __init__(self, diagnostics: tuple[Diagnostic, ...]):
        errors = sum(d.severity == "error" for d in diagnostics)
        shown, more = render_all(diagnostics)
        lines = [f"{errors:,} error{'s' * (errors != 1)} in plan file", *(d.render() for d in shown)]
        super().__init__("\n".join(lines + [more] if more else lines))
        self.diagnostics = diagnostics
        self.note = ""  #: what the command adds about why this plan was checked against these names


class IcarusRuntimeError(IcarusError):
    """A failure while evaluating a cycle: names the plan, the position and the stack.

    ``stack`` lists the Icarus calling stack from the top plan down to the
    failing plan, each entry ``(plan name, argument values, call span)``.
    """

    def __init__(self, message: str, plan: str, span: Span | None, stack: tuple = ()):
        self.reason = message
        self.plan = plan
        self.span = span
        self.stack = stack
        where = f"{span}: " if span else ""
        lines = [f"\n  in {name}({', '.join(_show(a) for a in args)})" + (f" called at {at}" if at else "")
                 for name, args, at in stack]
        if len(lines) > 12:  # runaway recursion: the top and the bottom tell the story
            lines = [*lines[:4], f"\n  ... {len(lines) - 8} more ...", *lines[-4:]]
        self.trail = "".join(lines).lstrip("\n")  #: the calling stack, one "in Plan(args) called at ..." a line
        super().__init__(f"{where}in plan {plan}: {message}" + "".join(lines))

    def diagnostic(self, source: str) -> Diagnostic:
        """The error as a plan file's diagnostic, quoting its line of ``source`` (the plan file's text)."""
        return Diagnostic("error", f"in plan {self.plan}: {self.reason}", self.span, source_line(source, self.span.line))


class WorldError(IcarusError):
    """The world's own code failed during a cycle (an action, ``advance``, a reward feature, ``episode_over``,
    ``reset``): names the cycle, the exception and the line of the world's file it came from."""


class ConfigError(IcarusError):
    """A bad reward, model, vocabulary or settings file: names the file and the key."""

    def __init__(self, file: str, key: str, expected: str):
        self.file, self.key, self.expected = file, key, expected
        super().__init__(f"{file}: {key}: {expected}" if key else f"{file}: {expected}")


def _show(value: object) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return repr(value) if isinstance(value, str) else str(value)
