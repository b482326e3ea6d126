"""The small expressions of a binding file: a sensor or reward feature computed from an observation.

Written in Python's syntax, limited to arithmetic: numbers, the names the
binding offers (``obs`` and, for reward features, ``reward``,
``terminated`` and ``truncated``), ``obs[i]``, ``+ - * / ** %``,
comparisons, ``and or not``, ``x if c else y`` and the functions in
:data:`FUNCTIONS`. Each is compiled once into a closure over a *scope*, the
dict of those names' current values. Anything else is a ValueError saying
what is allowed, which the binding's loader turns into a ConfigError.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable

FUNCTIONS: dict[str, Callable] = {"abs": abs, "min": min, "max": max, "sqrt": math.sqrt, "sin": math.sin,
                                  "cos": math.cos, "atan2": math.atan2, "exp": math.exp, "log": math.log}
_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
           ast.Pow: operator.pow, ast.Mod: operator.mod}
_COMPARE = {ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge,
            ast.Eq: operator.eq, ast.NotEq: operator.ne}
MAX_LENGTH = 1000  # characters: a binding's expressions are one-liners

Scope = dict[str, object]


class Expression:
    """A compiled expression: call it with a scope; ``boolean`` if its value is a truth value."""

    __slots__ = ("text", "evaluate", "boolean", "indices", "names")

    def __init__(self, text: str, names: tuple[str, ...]):
        if len(text) > MAX_LENGTH:
            raise ValueError(f"an expression of at most {MAX_LENGTH} characters")
        try:
            tree = ast.parse(text.strip(), mode="eval").body
        except SyntaxError as error:
            raise ValueError(f"not an expression: {error.msg}") from None
        except (RecursionError, MemoryError):
            raise ValueError("an expression nested too deeply") from None
        self.text, self.indices, self.names = text, [], set()  # the obs[i] and the names it reads
        try:
            self.evaluate = self._compile(tree, names)
        except RecursionError:
            raise ValueError("an expression nested too deeply") from None
        self.boolean = isinstance(tree, (ast.Compare, ast.BoolOp)) or (
            isinstance(tree, ast.UnaryOp) and isinstance(tree.op, ast.Not))

    def __call__(self, scope: Scope):
        return self.evaluate(scope)

    def _compile(self, node: ast.expr, names: tuple[str, ...]) -> Callable[[Scope], object]:
        c = self._compile
        if isinstance(node, ast.Constant) and type(node.value) in (int, float, bool):
            # Whole numbers as floats: 9 ** 9 ** 9 then overflows at once instead of computing for hours.
            value = float(node.value) if type(node.value) is int else node.value
            return lambda scope: value
        if isinstance(node, ast.Name):
            if node.id not in names:
                raise ValueError(f"unknown name {node.id!r}; the names here are {', '.join(names)}")
            name = node.id
            self.names.add(name)
            return lambda scope: scope[name]
        if isinstance(node, ast.Subscript):
            if not (isinstance(node.value, ast.Name) and node.value.id == "obs"):
                raise ValueError("only obs can be indexed, as obs[0]")
            index = node.slice
            if isinstance(index, ast.UnaryOp) and isinstance(index.op, ast.USub):
                raise ValueError("an index counts from 0: obs[0] is the first component")
            if not (isinstance(index, ast.Constant) and type(index.value) is int):
                raise ValueError("an index is a whole number, as obs[2]")
            i = index.value
            self.indices.append(i)
            self.names.add("obs")
            return lambda scope: scope["obs"][i]
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            op, left, right = _BINARY[type(node.op)], c(node.left, names), c(node.right, names)
            return lambda scope: op(left(scope), right(scope))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd, ast.Not)):
            operand = c(node.operand, names)
            if isinstance(node.op, ast.USub):
                return lambda scope: -operand(scope)
            if isinstance(node.op, ast.Not):
                return lambda scope: not operand(scope)
            return operand
        if isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _COMPARE:
            op, left, right = _COMPARE[type(node.ops[0])], c(node.left, names), c(node.comparators[0], names)
            return lambda scope: op(left(scope), right(scope))
        if isinstance(node, ast.BoolOp):
            parts = [c(value, names) for value in node.values]
            if isinstance(node.op, ast.And):
                return lambda scope: all(part(scope) for part in parts)
            return lambda scope: any(part(scope) for part in parts)
        if isinstance(node, ast.IfExp):
            test, body, orelse = c(node.test, names), c(node.body, names), c(node.orelse, names)
            return lambda scope: body(scope) if test(scope) else orelse(scope)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
            if node.func.id not in FUNCTIONS:
                raise ValueError(f"unknown function {node.func.id!r}; the functions are {', '.join(FUNCTIONS)}")
            function, args = FUNCTIONS[node.func.id], [c(arg, names) for arg in node.args]
            return lambda scope: function(*(arg(scope) for arg in args))
        raise ValueError(f"{ast.unparse(node)!r} is not allowed: use numbers, {', '.join(names)}, obs[i], "
                         "arithmetic, comparisons, and/or/not, x if c else y, and the functions "
                         f"{', '.join(FUNCTIONS)}")
