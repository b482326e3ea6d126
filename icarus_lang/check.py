"""The one pass at load time: names, arity, binding before use, kinds, vocabulary.

It reports every problem at once, then hands the compiler a
:class:`CheckedProgram` whose per-plan :class:`Layout` says which slot each
variable lives in, so that the interpreter can trust its input and stay fast.

Scopes: a plan's parameters are visible everywhere in it. ``:objective`` and
``:requires`` each extend their own copy of that scope clause by clause (the
objective may stop at any clause, so its bindings do not reach the
requires). Each ``:means`` option, ``*not*`` operand and ``sequence`` step is
a child scope whose bindings end with it. A name bound again in another
scope gets a slot of its own, so no evaluation ever has to undo a binding.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

from . import collector
from . import nodes as n
from .builtins import BUILTINS, RETURNS_ARGUMENT
from .checked import CheckedProgram, Layout, kind_of_name
from .errors import Diagnostic, IcarusCheckError, SourceLines
from .outcomes import reachability
from .stack import FRAMES_PER_LEVEL, FRAMES_PER_PLAN, make_room, restore
from .world import Vocabulary

VALUE_KINDS = {"number", "boolean", "object", "string", "any"}
STATEMENT_KINDS = {"boolean", "object", "any", "plan", "action"}


def check(program: n.Program, vocabulary: Vocabulary | None = None, top: str | None = None) -> CheckedProgram:
    """Check a parsed program; raise :class:`IcarusCheckError` listing every problem."""
    nesting = n.nesting(program.plans)
    # Deciding whether a parameter can return a value walks the plans it is passed on to, so
    # the walk can go through every plan, each at its deepest statement.
    previous = make_room((len(program.plans) + 1) * (FRAMES_PER_PLAN + FRAMES_PER_LEVEL * nesting))
    try:
        with collector.paused():
            return _Checker(program, vocabulary or Vocabulary(), top, nesting).run()
    except RecursionError:  # only past stack._CEILING: tens of thousands of plans passing one variable down
        span = n.Span(program.file, 1, 1, 1, 2)
        raise IcarusCheckError((Diagnostic("error", "plans pass variables down a chain too long to check", span),
                                )) from None
    finally:
        restore(previous)


@dataclass
class _Entry:
    slot: int
    bound: bool
    kind: str = "any"


class _Scope(dict):
    """Visible variable names -> _Entry; children are shallow copies."""

    def child(self) -> _Scope:
        return _Scope({name: _Entry(e.slot, e.bound, e.kind) for name, e in self.items()})


class _Checker:
    def __init__(self, program: n.Program, vocabulary: Vocabulary, top: str | None, nesting: int):
        self.program, self.vocabulary, self.top_name, self.nesting = program, vocabulary, top, nesting
        self.diagnostics: list[Diagnostic] = []
        self.lines = SourceLines(program.source)
        self.close_names: dict[str, list[str]] = {}  # unknown name -> its did-you-mean candidates
        self.plans: dict[str, n.Plan] = {}
        self._capable: dict[tuple[str, int], bool] = {}

    def report(self, severity: str, message: str, span: n.Span, hint: str = "") -> None:
        self.diagnostics.append(
            Diagnostic(severity, message, span, self.lines[span.line], hint))

    def run(self) -> CheckedProgram:
        for plan in self.program.plans:
            self._declare(plan)
        top = self._top()
        layouts = {name: self._layout(plan) for name, plan in self.plans.items()}
        if not any(d.severity == "error" for d in self.diagnostics) and top:
            for severity, message, span, hint in reachability(self.plans, top, self._kind):
                self.report(severity, message, span, hint)
        self.diagnostics.sort(key=lambda d: (d.span.line, d.span.column))
        if any(d.severity == "error" for d in self.diagnostics):
            raise IcarusCheckError(tuple(self.diagnostics))
        return CheckedProgram(self.program, self.vocabulary, top, self.plans, layouts, tuple(self.diagnostics),
                              self.nesting)

    def _kind(self, name: str) -> str | None:
        return kind_of_name(name, self.plans, self.vocabulary)

    def _declare(self, plan: n.Plan) -> None:
        if plan.name in self.plans:
            first = self.plans[plan.name].name_span
            self.report("error", f"plan {plan.name} is defined twice", plan.name_span,
                        f"first defined at line {first.line}")
            return
        taken = ("action" if plan.name in self.vocabulary.actions else "sensor" if plan.name in self.vocabulary.sensors
                 else "fact" if plan.name in self.vocabulary.facts else "built-in" if plan.name in BUILTINS else None)
        if taken:
            article = "an" if taken[0] in "aeiou" else "a"
            self.report("error", f"plan {plan.name} has the name of {article} {taken}", plan.name_span,
                        "rename the plan: calls to the name would be ambiguous")
        seen = set()
        for param in plan.params:
            if param.name in seen:
                self.report("error", f"parameter {param.name} appears twice in {plan.name}", param.span)
            seen.add(param.name)
        self.plans[plan.name] = plan

    def _top(self) -> str | None:
        if not self.program.plans:
            self.report("error", "the file defines no plan", n.Span(self.program.file, 1, 1, 1, 1))
            return None
        name = self.top_name or self.program.plans[0].name
        if name not in self.plans:
            self.report("error", f"top plan {name} is not defined", self.program.plans[0].name_span)
            return None
        if self.plans[name].params:
            self.report("error", f"the top plan {name} cannot take parameters", self.plans[name].name_span,
                        "the interpreter calls it with none each cycle")
        return name

    # -- scopes and binding -------------------------------------------------

    def _layout(self, plan: n.Plan) -> Layout:
        layout = Layout()
        self._walk_plan(plan, layout, pending=frozenset(), errors=True)
        layout.output_params = tuple(i for i in range(len(plan.params)) if self._output_capable(plan.name, i))
        return layout

    def _output_capable(self, plan_name: str, index: int) -> bool:
        """Whether the plan binds parameter ``index`` before reading it, so a caller may pass it unbound."""
        key = (plan_name, index)
        if key not in self._capable:
            self._capable[key] = False  # a recursive call while deciding cannot rely on the answer
            plan = self.plans[plan_name]
            reads: list = []
            self._walk_plan(plan, Layout(), pending=frozenset({plan.params[index].name}), errors=False, reads=reads)
            self._capable[key] = not reads
        return self._capable[key]

    def _walk_plan(self, plan: n.Plan, layout: Layout, pending: frozenset, errors: bool, reads=None) -> None:
        walk = _Walk(self, plan, layout, errors, reads)
        params = _Scope()
        for param in plan.params:
            params[param.name] = _Entry(walk.new_slot(param.name, top=True), param.name not in pending)
            layout.var_slots[id(param)] = params[param.name].slot
        objective, requires = params.child(), params.child()
        for clause in plan.objective or ():
            walk.statement(clause, objective, top=True)
        for clause in plan.requires or ():
            walk.statement(clause, requires, top=True)
        for option in plan.means.options if plan.means else ():
            walk.statement(option, requires.child(), top=False)


class _Walk:
    """One traversal of a plan body, allocating slots and reporting problems."""

    def __init__(self, checker: _Checker, plan: n.Plan, layout: Layout, errors: bool, reads):
        self.checker, self.plan, self.layout, self.errors, self.reads = checker, plan, layout, errors, reads

    def report(self, message: str, span: n.Span, hint: str = "") -> None:
        if self.errors:
            self.checker.report("error", message, span, hint)

    def new_slot(self, name: str, top: bool) -> int:
        self.layout.slot_names.append(name)
        slot = len(self.layout.slot_names) - 1
        if top:
            self.layout.frame_slots.append(slot)
        return slot

    def bind(self, var: n.Var, scope: _Scope, top: bool, kind: str = "any") -> None:
        entry = scope.get(var.name)
        if entry is None:
            entry = scope[var.name] = _Entry(self.new_slot(var.name, top), True, kind)
            self.layout.slot_kinds[entry.slot] = kind
        entry.bound = True
        self.layout.var_slots[id(var)] = entry.slot

    def statement(self, stmt, scope: _Scope, top: bool) -> None:
        if isinstance(stmt, n.Bind):
            kind = self.expr(stmt.expr, scope, top)
            if kind not in VALUE_KINDS:
                self.report(f"bind needs a value, and {_describe(kind)} is not one", stmt.expr.span)
            self.bind(stmt.var, scope, top, kind)
        elif isinstance(stmt, n.Not):
            self.statement(stmt.operand, scope.child(), top=False)
        elif isinstance(stmt, n.Sequence):
            if not stmt.steps:
                self.report("a sequence needs at least one step", stmt.span)
            for step in stmt.steps:
                self.statement(step, scope.child(), top=False)
        else:
            kind = self.expr(stmt, scope, top)
            if kind not in STATEMENT_KINDS:
                hint = "compare it, e.g. ?x > 0" if kind == "number" else ""
                self.report(f"{_describe(kind)} is not a statement: a statement is True, False or an action",
                            stmt.span, hint)

    def var(self, var: n.Var, scope: _Scope) -> str:
        entry = scope.get(var.name)
        if entry is None:
            self.report(f"variable {var.name} is used before it is bound", var.span,
                        f"bind it first, e.g. bind ({var.name}, ...) in :requires")
            if self.errors:  # reported once: later uses in this scope would only repeat it
                self.bind(var, scope, top=False)
            return "any"
        self.layout.var_slots[id(var)] = entry.slot
        if not entry.bound:  # a parameter under test for output use (see _output_capable)
            self.reads.append(var)
        return entry.kind

    def expr(self, expr, scope: _Scope, top: bool) -> str:
        if isinstance(expr, n.Number):
            return "number"
        if isinstance(expr, n.String):
            return "string"
        if isinstance(expr, n.Boolean):
            return "boolean"
        if isinstance(expr, n.Var):
            return self.var(expr, scope)
        if isinstance(expr, n.Call):
            return self.call(expr, scope, top)
        if isinstance(expr, (n.Not, n.Bind, n.Sequence)):
            self.report("this statement cannot be used inside an expression", expr.span,
                        "put it in parentheses only at the start of a statement")
            return "any"
        if isinstance(expr, n.Negate):
            self.operand(expr.operand, scope, top, "-")
            return "number"
        if isinstance(expr, n.Arith):
            self.operand(expr.left, scope, top, expr.op)
            self.operand(expr.right, scope, top, expr.op)
            return "number"
        # Compare
        ordering = expr.op in ("<", "<=", ">", ">=")
        for side in (expr.left, expr.right):
            kind = self.expr(side, scope, top)
            if kind not in VALUE_KINDS or (ordering and kind not in ("number", "any")):
                self.report(f"'{expr.op}' cannot compare {_describe(kind)}", side.span)
        return "boolean"

    def operand(self, expr, scope: _Scope, top: bool, op: str) -> None:
        kind = self.expr(expr, scope, top)
        if kind not in ("number", "any"):
            self.report(f"'{op}' needs numbers, not {_describe(kind)}", expr.span)

    def call(self, call: n.Call, scope: _Scope, top: bool) -> str:
        kind = self.checker._kind(call.name)
        if kind is None:
            self._unknown(call)
            for arg in call.args:
                self.expr(arg, scope, top)
            return "any"
        self._arity(call, kind)
        if kind == "plan":
            return self._plan_call(call, scope, top)
        if kind == "fact":
            binds = []
            for arg in call.args:
                unbound = isinstance(arg, n.Var) and (arg.name not in scope or not scope[arg.name].bound)
                binds.append(unbound)
                if not unbound:
                    self.value_arg(arg, scope, top)
            for arg, unbound in zip(call.args, binds):
                if unbound:
                    self.bind(arg, scope, top)
            self.layout.fact_binds[id(call)] = tuple(binds)
            return "boolean"
        kinds = [self.value_arg(arg, scope, top) for arg in call.args]
        if kind == "action":
            return "action"
        if kind == "builtin":
            if call.name in RETURNS_ARGUMENT and kinds:  # one argument passed through: a kind where they agree
                return kinds[0] if len(set(kinds)) == 1 else "any"
            return "number"
        return self.checker.vocabulary.sensors[call.name].returns

    def value_arg(self, arg, scope: _Scope, top: bool) -> str:
        kind = self.expr(arg, scope, top)
        if kind not in VALUE_KINDS:
            self.report(f"{_describe(kind)} cannot be passed as an argument", arg.span)
        return kind

    def _plan_call(self, call: n.Call, scope: _Scope, top: bool) -> str:
        outputs = []
        plan = self.checker.plans[call.name]
        relays = []
        for index, arg in enumerate(call.args):
            entry = scope.get(arg.name) if isinstance(arg, n.Var) else None
            if (entry is not None and entry.bound and self.errors and entry.slot < len(self.plan.params)
                    and index < len(plan.params) and self.checker._output_capable(self.plan.name, entry.slot)
                    and self.checker._output_capable(call.name, index)):
                relays.append(index)
            if isinstance(arg, n.Var) and (entry is None or not entry.bound) and index < len(plan.params):
                if self.checker._output_capable(call.name, index):
                    outputs.append((index, arg))
                    continue
                self.report(f"variable {arg.name} is used before it is bound", arg.span,
                            f"{call.name} reads its parameter {plan.params[index].name} before binding it, "
                            "so it cannot return a value through it")
                self.bind(arg, scope, top)  # reported once: later uses would only repeat it
                continue
            self.value_arg(arg, scope, top)
        for _, arg in outputs:
            self.bind(arg, scope, top)
            self.layout.checked_slots.add(self.layout.var_slots[id(arg)])
        if outputs:
            self.layout.out_args[id(call)] = tuple(index for index, _ in outputs)
        if relays:
            self.layout.relay_args[id(call)] = tuple(relays)
        return "plan"

    def _arity(self, call: n.Call, kind: str) -> None:
        vocabulary = self.checker.vocabulary
        source = ""
        if kind == "plan":
            arities = (len(self.checker.plans[call.name].params),)
        elif kind == "fact":
            arities = (vocabulary.facts[call.name].arity,)
        elif kind == "builtin":
            arities = BUILTINS[call.name][1]
        else:
            spec = (vocabulary.actions if kind == "action" else vocabulary.sensors)[call.name]
            arities, source = spec.arities, spec.source
        if len(call.args) not in arities:
            wanted = _one_of([str(a) for a in arities])
            self.report(f"{kind} {call.name} takes {wanted} argument{'s' * (arities != (1,))}, "
                        f"not {len(call.args)}", call.span, _arity_hint(kind, source))

    def _unknown(self, call: n.Call) -> None:
        cache = self.checker.close_names
        if call.name not in cache:  # a name misspelt many times is looked up once
            known = set(self.checker.plans) | self.checker.vocabulary.names() | set(BUILTINS)
            cache[call.name] = difflib.get_close_matches(call.name, sorted(known), n=1)
        close, worldless = cache[call.name], not self.checker.vocabulary.names()
        if call.name.lower() in ("true", "false") and not call.args:
            hint = f"the truth values are written in lower case: {call.name.lower()}, not {call.name}()"
        elif close and not (worldless and close[0].lower() == call.name.lower()):
            hint = f"did you mean {close[0]}?"
        elif worldless:  # a world's action, most likely (cruise): a plan that differs only in case would mislead
            hint = ("checked without a world's names (--world none): the world's sensors and actions are unknown; "
                    "check against the world it runs in (--world, --env)")
        else:
            hint = ""
        end = call.span.column + len(call.name)
        span = n.Span(call.span.file, call.span.line, call.span.column, call.span.line, end)
        self.report(f"unknown plan or function {call.name}", span, hint)


def _arity_hint(kind: str, source: str) -> str:
    """Where a world's sensor or action got the arity a call disagrees with."""
    if source.startswith("the Python function"):
        return (f"the world took the {kind}'s arity from {source}: give the function a parameter per argument "
                "(defaults for optional ones), or declare arity= when registering it")
    return f"the {kind}'s arity was {source}" if source else ""


def _one_of(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]


def _describe(kind: str) -> str:
    return {"plan": "a plan's result", "action": "an action", "number": "a number", "string": "a string",
            "boolean": "a truth value", "object": "an object"}.get(kind, "a value")
