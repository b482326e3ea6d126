"""What the editor shows of one document: its diagnostics, hovers and completions, as plain data.

Diagnostics are the parser's and the checker's own (the ones ``icarus
check`` prints); hovers and completions come from the token index and the
world's vocabulary, so they work while the file does not parse. Nothing here
knows the protocol: :mod:`icarus_lang.lsp.server` turns these into messages.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from .. import nodes as n
from ..builtins import BUILTINS
from ..check import check
from ..errors import Diagnostic, IcarusCheckError, IcarusSyntaxError
from ..parser import FIELDS, parse
from ..world import Vocabulary
from .index import KEYWORDS, Index, Token

# Built-ins carry no docs of their own (builtins.py is the table the interpreter runs).
BUILTIN_DOCS = {
    "abs": "the absolute value of a number, in its units",
    "min": "the smallest of its arguments",
    "max": "the largest of its arguments",
    "sqrt": "the square root of a non-negative number",
    "floor": "the largest whole number not above the argument",
    "ceil": "the smallest whole number not below the argument",
    "sign": "-1, 0 or 1: the sign of a number",
    "or-else": "its first argument, or the second where the first is missing (a sensor's None)",
}
FIELD_DOCS = {
    ":objective": "clause by clause: all True makes the plan True (nothing to do); an Action is returned at once",
    ":requires": "a conjunction: a False clause makes the plan False (it does not apply); binds what :means sees",
    ":means": "the options: with more than one, the choice point, where the chooser (or the learner) picks",
}
KEYWORD_DOCS = {
    "*not*": "*not* statement: swaps True and False; an Action passes through",
    "bind": "bind (?var, expression): binds a new variable (False when the value is missing), or unifies a bound one",
    "sequence": "sequence [ step ... ]: its steps in order across cycles, resuming at the step it reached",
    "commit": ":means commit [...]: the options ordered before they are investigated; the first not False is taken",
    "true": "the truth value true",
    "false": "the truth value false",
}
# A unit named in a sensor's doc, e.g. "the agent's speed (mph)" or "seconds until ...".
_UNIT = re.compile(r"\((mph|ft|ft/s|s)\)|\b(seconds)\b")


@dataclass(frozen=True)
class Analysis:
    """One version of a document: its token index, and its diagnostics (empty when it checks clean)."""

    source: str
    index: Index
    diagnostics: tuple[Diagnostic, ...]
    program: n.Program | None  # the parsed plans, None while the text does not parse


@dataclass(frozen=True)
class Completion:
    """One completion: what to insert, what it is, and the characters of the line it replaces."""

    label: str
    kind: str  # plan, sensor, action, fact, builtin, keyword, field or variable
    detail: str
    doc: str
    start: int  # first character of the typed prefix, which the completion replaces


def analyse(source: str, file: str, vocabulary: Vocabulary) -> Analysis:
    """Parse and check ``source`` against ``vocabulary``: every problem the command line would report."""
    program = None
    try:
        program = parse(source, file)
        diagnostics = check(program, vocabulary).warnings
    except (IcarusSyntaxError, IcarusCheckError) as error:
        diagnostics = error.diagnostics
    return Analysis(source, Index(source, parses=program is not None), tuple(diagnostics), program)


def arity_text(arities: tuple[int, ...]) -> str:
    """(0,) -> '0 arguments', (0, 1) -> '0 or 1 arguments', (2, 3, 4) -> '2 to 4 arguments'."""
    if len(arities) == 1:
        return f"{arities[0]} argument{'s' * (arities[0] != 1)}"
    if list(arities) == list(range(arities[0], arities[-1] + 1)) and len(arities) > 2:
        return f"{arities[0]} to {arities[-1]} arguments"
    return f"{', '.join(map(str, arities[:-1]))} or {arities[-1]} arguments"


def describe_name(name: str, analysis: Analysis, vocabulary: Vocabulary) -> tuple[str, str] | None:
    """(one-line summary, description) of a plan, sensor, action, fact or built-in; None if unknown."""
    plan = analysis.index.plan(name)
    if plan is not None:
        calls = len(analysis.index.references(name))
        params = len(plan.params)
        summary = (f"plan · {params} parameter{'s' * (params != 1)} · line {plan.name.line + 1} · "
                   f"called from {calls} place{'s' * (calls != 1)}")
        return summary, "\n\n".join(part for part in (plan.doc, _options(analysis.program, name)) if part)
    if name in vocabulary.sensors:
        spec = vocabulary.sensors[name]
        unit = _UNIT.search(spec.doc)
        units = f" · units: {unit.group(1) or unit.group(2)}" if unit else ""
        return f"sensor · {arity_text(spec.arities)} · returns {spec.returns}{units}", spec.doc
    if name in vocabulary.actions:
        return f"primitive action · {arity_text(vocabulary.actions[name].arities)}", vocabulary.actions[name].doc
    if name in vocabulary.facts:
        return f"fact relation · {arity_text((vocabulary.facts[name].arity,))}", vocabulary.facts[name].doc
    if name in BUILTINS:
        return f"built-in function · {arity_text(BUILTINS[name][1])} · returns number", BUILTIN_DOCS.get(name, "")
    return None


def _options(program: n.Program | None, name: str) -> str:
    """A plan's choice point, from the parsed plans (nothing while the file does not parse)."""
    plans = [p for p in (program.plans if program else ()) if p.name == name]
    if not plans or plans[0].means is None or len(plans[0].means.options) < 2:
        return ""
    options = [o.name if isinstance(o, n.Call) else type(o).__name__.lower() for o in plans[0].means.options]
    return f"`:means` is a choice point among {len(options)} options: {', '.join(options)}"


def hover(analysis: Analysis, vocabulary: Vocabulary, line: int, character: int) -> tuple[Token, str] | None:
    """The token under the cursor and its description in Markdown; None where there is nothing to say."""
    token = analysis.index.token_at(line, character)
    if token is None:
        return None
    if token.kind == "name":
        described = describe_name(token.text, analysis, vocabulary)
        if described is None:
            return None
        summary, doc = described
        text = f"**{token.text}** {summary}"
    elif token.kind == "var":
        plan = analysis.index.plan_around(line)
        if plan is None:
            return None
        role = "parameter" if token.text in plan.params else "variable"
        text, doc = f"**{token.text}** {role} of plan {plan.name.text}", ""
    else:
        doc = FIELD_DOCS.get(token.text) or KEYWORD_DOCS.get(token.text)
        if doc is None:
            return None
        text = f"**{token.text}**"
    return token, f"{text}\n\n{doc}" if doc else text


_PREFIX = re.compile(r"[?:*]?[A-Za-z0-9_-]*\*?$")


def completions(analysis: Analysis, vocabulary: Vocabulary, line: int, character: int) -> list[Completion]:
    """What may be typed at the cursor: fields after ':', the plan's variables after '?', else names; nothing
    inside a comment or a string."""
    for token in analysis.index.tokens:
        if token.kind in ("comment", "string") and token.line == line and token.start < character <= token.end:
            if token.kind == "comment" or character < token.end:
                return []
    text = analysis.index.lines[line][:character] if line < len(analysis.index.lines) else ""
    prefix = _PREFIX.search(text).group()
    start = character - len(prefix)
    if prefix.startswith(":"):
        return [Completion(f, "field", "field", FIELD_DOCS[f], start) for f in FIELDS]
    if prefix.startswith("?"):
        plan = analysis.index.plan_around(line)
        names = plan.variables if plan else []
        return [Completion(v, "variable", f"variable of {plan.name.text}", "", start) for v in names]
    items = []
    for plan in analysis.index.plans:
        if plan.name.text not in {item.label for item in items}:
            summary, doc = describe_name(plan.name.text, analysis, vocabulary)
            items.append(Completion(plan.name.text, "plan", summary, doc, start))
    kinds = (("sensor", vocabulary.sensors), ("action", vocabulary.actions), ("fact", vocabulary.facts),
             ("builtin", BUILTINS))
    for kind, table in kinds:
        for name in sorted(table):
            summary, doc = describe_name(name, analysis, vocabulary)
            items.append(Completion(name, kind, summary, doc, start))
    for word in ("*not*", *KEYWORDS):
        items.append(Completion(word, "keyword", "keyword", KEYWORD_DOCS[word], start))
    return items
