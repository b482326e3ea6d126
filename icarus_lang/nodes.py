"""The Icarus syntax tree: immutable dataclasses, each carrying its source span.

The parser builds these at its boundary (no Lark tree leaves ``parser.py``);
the checker and the compiler read them. Field lists are tuples so that a
program is hashable and cannot be changed after it was checked.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class Span:
    """Where a node stands in its file; lines and columns count from 1."""

    file: str
    line: int
    column: int
    end_line: int
    end_column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


@dataclass(frozen=True, slots=True)
class Number:
    value: int | float
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class String:
    value: str
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Boolean:
    value: bool
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Var:
    name: str
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Call:
    """``name(arg, ...)``: a plan, primitive action, sensor, fact or built-in."""

    name: str
    args: tuple[Expr, ...]
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Negate:
    operand: Expr
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Arith:
    op: str
    left: Expr
    right: Expr
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Compare:
    op: str
    left: Expr
    right: Expr
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Not:
    """``*not* statement``: swaps True and False, passes an Action through."""

    operand: Statement
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Bind:
    """``bind (?var, expr)``: binds a new variable, or unifies a bound one."""

    var: Var
    expr: Expr
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Sequence:
    """``sequence [ step ... ]``: the one construct that remembers across cycles."""

    steps: tuple[Statement, ...]
    span: Span = field(compare=False)


Expr = Number | String | Boolean | Var | Call | Negate | Arith | Compare
Statement = Expr | Not | Bind | Sequence


@dataclass(frozen=True, slots=True)
class Means:
    """The ``:means`` field: the options, and how the interpreter expands them."""

    options: tuple[Statement, ...]
    commit: bool
    span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Plan:
    """A plan: a head ``Name (?param, ...)`` and up to three fields.

    A missing field is None; the interpreter gives it the paper's default
    (objective False, requires True, means False).
    """

    name: str
    params: tuple[Var, ...]
    objective: tuple[Statement, ...] | None
    requires: tuple[Statement, ...] | None
    means: Means | None
    span: Span = field(compare=False)
    name_span: Span = field(compare=False)


@dataclass(frozen=True, slots=True)
class Program:
    """A parsed ``.icarus`` file; ``source`` is kept for diagnostics."""

    file: str
    plans: tuple[Plan, ...]
    source: str = field(compare=False, repr=False)


def children(node) -> tuple:
    """The statements and expressions directly inside ``node``."""
    if isinstance(node, (Not, Negate)):
        return (node.operand,)
    if isinstance(node, (Arith, Compare)):
        return (node.left, node.right)
    if isinstance(node, Bind):
        return (node.var, node.expr)
    if isinstance(node, Sequence):
        return node.steps
    if isinstance(node, Call):
        return node.args
    return ()


def nesting(plans) -> int:
    """The deepest nesting of statements and expressions in ``plans``, in levels (a clause is level 1)."""
    todo = [(s, 1) for p in plans for s in (*(p.objective or ()), *(p.requires or ()),
                                              *(p.means.options if p.means else ()))]
    deepest = 0
    while todo:
        node, level = todo.pop()
        deepest = max(deepest, level)
        todo.extend((child, level + 1) for child in children(node))
    return deepest
