"""Checked syntax tree to closures, once per (program, world, cycle state).

Every statement and expression becomes a function of the current
:class:`Frame`; variables are list slots fixed by the checker. Evaluation
then does no name lookups and no tree walking, which is what makes tens of
thousands of cycles per second possible in Python.

Values: True, False and :class:`Action` are a statement's results; None is a
missing value (an absent car), which makes ``bind`` and comparisons False
and arithmetic None. ``reference.py`` says what each form means; this is
the same meaning made fast, and tests/test_reference_evaluator.py holds the
two equal. A form compiled two ways (a "fast path") stays only where
benchmarks/instructions.py showed it pays: each says what it saves, in
instructions per decide of a training cycle (218,068 with all of them).
"""

from __future__ import annotations

import operator
import sys
from numbers import Real
from operator import itemgetter

from . import collector
from . import nodes as n
from .builtins import BUILTINS, TAKES_MISSING
from .check import CheckedProgram
from .compiled_means import ChoicePoints
from .compiled_plans import PlanFields
from .compiled_sensors import WorldReads
from .outcomes import recursive_calls
from .runtime import UNBOUND, Action, CallSite, CompiledPlan, CycleState, Frame, runtime_error
from .stack import make_room, restore

_ARITH = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}


def _short(value) -> str:
    """A number for a message: a 300-digit integer shown as 1e+299, not in full."""
    if isinstance(value, int) and abs(value) > 10**15:
        if abs(value) <= sys.float_info.max:
            return f"{float(value):.3g}"
        return f"an integer of about {int(value.bit_length() * 0.30103):,} digits"  # log10(2) per bit
    return repr(value)


_COMPARE = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge,
            "==": operator.eq, "!=": operator.ne}


def compile_program(checked: CheckedProgram, world, state: CycleState) -> dict[str, CompiledPlan]:
    # Compiling recurses once per level of a statement, never from one plan into another.
    previous = make_room(checked.frames_per_plan())
    try:
        with collector.paused():
            plans = {name: CompiledPlan(plan, checked.layouts[name]) for name, plan in checked.plans.items()}
            has_sequences = any(_has_sequence(p) for p in checked.plans.values())
            recursive = recursive_calls(checked.plans)
            for name, plan in checked.plans.items():
                _PlanCompiler(checked, world, state, plans, plans[name], has_sequences, recursive).compile(plan)
            return plans
    finally:
        restore(previous)


def _has_sequence(plan: n.Plan) -> bool:
    # Statements nest only through *not* and sequence steps; expressions hold no statements.
    stack = [*(plan.objective or ()), *(plan.requires or ()), *(plan.means.options if plan.means else ())]
    while stack:
        node = stack.pop()
        if isinstance(node, n.Sequence):
            return True
        if isinstance(node, n.Not):
            stack.append(node.operand)
    return False


class _PlanCompiler(PlanFields, ChoicePoints, WorldReads):
    """Compiles one plan: statements and expressions here, the rest in the three mixins."""

    def __init__(self, checked, world, state: CycleState, plans, target: CompiledPlan, has_sequences: bool,
                 recursive: set):
        self.checked, self.world, self.state, self.plans = checked, world, state, plans
        self.target, self.layout = target, checked.layouts[target.name]
        self.has_sequences, self.recursive = has_sequences, recursive

    def error(self, message: str, frame: Frame, span: n.Span):
        return runtime_error(message, frame, span)

    def arguments(self, call: n.Call):
        outs = set(self.layout.out_args.get(id(call), ()))
        slots = [self._plain_slot(a) for a in call.args]
        if call.args and not outs and None not in slots:  # fast path: 3,084 (1.4%)
            if len(slots) == 1:
                (only,) = slots
                return lambda fr: (fr.env[only],)
            get = itemgetter(*slots)  # one C call builds the whole argument tuple
            return lambda fr: get(fr.env)
        fns = tuple((lambda fr: UNBOUND) if i in outs else self.expr(a) for i, a in enumerate(call.args))
        if not fns:
            return lambda fr: ()
        if len(fns) == 1:  # unrolled by arity, a fast path: 5,894 (2.7%)
            (a,) = fns
            return lambda fr: (a(fr),)
        if len(fns) == 2:
            a, b = fns
            return lambda fr: (a(fr), b(fr))
        if len(fns) == 3:
            a, b, c = fns
            return lambda fr: (a(fr), b(fr), c(fr))
        return lambda fr: tuple(f(fr) for f in fns)

    def _plain_slot(self, expr) -> int | None:
        """The slot of a variable that needs no unbound check, else None."""
        if isinstance(expr, n.Var):
            slot = self.layout.var_slots[id(expr)]
            if slot not in self.layout.checked_slots:
                return slot
        return None

    # -- statements ----------------------------------------------------------

    def statement(self, stmt):
        if isinstance(stmt, n.Bind):
            return self.bind(stmt)
        if isinstance(stmt, n.Not):
            return self.negation(stmt)
        if isinstance(stmt, n.Sequence):
            return self.sequence(stmt)
        if isinstance(stmt, n.Compare):
            return self.expr(stmt)
        if isinstance(stmt, n.Boolean):
            value = stmt.value
            return lambda fr: value
        if isinstance(stmt, n.Call):
            kind = self.checked.kind_of(stmt.name)
            if kind in ("plan", "action", "fact"):
                return self.expr(stmt)
            if kind == "sensor" and self.checked.vocabulary.sensors[stmt.name].returns == "boolean":
                sensor = self.expr(stmt)
                return lambda fr: sensor(fr) is True
        return self.truth(stmt)

    def truth(self, stmt):
        """A value used as a statement: None is False, an object is True, a number is an error."""
        value_of = self.expr(stmt)

        def truth(fr):
            value = value_of(fr)
            if value is True or value is False or isinstance(value, Action):
                return value
            if value is None:
                return False
            if isinstance(value, (Real, str)):
                raise self.error(f"statement evaluated to {value!r}, not True, False or an action", fr, stmt.span)
            return True
        return truth

    def bind(self, stmt: n.Bind):
        slot = self.layout.var_slots[id(stmt.var)]
        value_of = self.expr(stmt.expr)
        def bind(fr):
            value = value_of(fr)
            if value is None:
                return False
            env = fr.env
            current = env[slot]
            if current is UNBOUND:
                env[slot] = value
                return True
            return current == value
        return bind

    def sequence(self, stmt: n.Sequence):
        steps = tuple(self.statement(s) for s in stmt.steps)
        # A primitive action as a step is done once it has been returned for a
        # cycle; any other step holds the sequence until it evaluates to True.
        once = tuple(isinstance(s, n.Call) and self.checked.kind_of(s.name) == "action" for s in stmt.steps)
        state, node_id, last = self.state, id(stmt), len(stmt.steps)

        def sequence(fr):
            path, frame = [node_id], fr
            while frame is not None:
                path.append(id(frame.site))
                frame = frame.parent
            key = tuple(path)
            entry = state.sequences.get(key)
            position, seen = entry if entry is not None else state.new_sequence(key, stmt, fr)
            if seen != state.cycle - 1 and seen != state.cycle:
                position = 0  # not evaluated last cycle: start again from the first step
            while position < last:
                value = steps[position](fr)
                if value is True:
                    position += 1
                    continue
                if value is False:
                    state.pending_sequences.append((key, 0))
                    return False
                state.pending_sequences.append((key, position + 1 if once[position] else position))
                return value
            state.pending_sequences.append((key, 0))
            return True
        return sequence

    def negation(self, stmt: n.Not):
        inner = self.statement(stmt.operand)

        def negation(fr):
            value = inner(fr)
            if value is True or value is False:
                return not value
            return value  # an Action, which *not* passes on
        return negation

    # -- expressions -------------------------------------------------------

    def expr(self, expr):
        if isinstance(expr, (n.Number, n.String, n.Boolean)):
            value = expr.value
            return lambda fr: value
        if isinstance(expr, n.Var):
            return self.var(expr)
        if isinstance(expr, n.Call):
            return self.call(expr)
        if isinstance(expr, n.Negate):
            operand = self.expr(expr.operand)

            def negate(fr):
                value = operand(fr)
                if value is None:
                    return None
                try:
                    return -value
                except TypeError:
                    raise self.error(f"cannot negate {value!r}", fr, expr.span) from None
            return negate
        if isinstance(expr, n.Arith):
            return self.arith(expr)
        return self.compare(expr)

    def var(self, var: n.Var):
        slot = self.layout.var_slots[id(var)]
        if slot not in self.layout.checked_slots:
            return lambda fr: fr.env[slot]

        def checked(fr):
            value = fr.env[slot]
            if value is UNBOUND:
                raise self.error(f"variable {var.name} was not bound by the plan it was passed to", fr, var.span)
            return value
        return checked

    def arith(self, expr: n.Arith):
        left, right, op = self.expr(expr.left), self.expr(expr.right), _ARITH[expr.op]
        largest, smallest = sys.float_info.max, -sys.float_info.max

        def overflow(fr, a, b):
            return self.error(f"arithmetic overflow: {_short(a)} {expr.op} {_short(b)} is beyond the largest number, "
                              "about 1.8e308", fr, expr.span)

        def arith(fr):
            a, b = left(fr), right(fr)
            if a is None or b is None:
                return None
            try:
                value = op(a, b)
            except ZeroDivisionError:
                raise self.error("division by zero", fr, expr.span) from None
            except OverflowError:  # an int past the float range mixed with a float, or divided
                raise overflow(fr, a, b) from None
            except TypeError:
                raise self.error(f"cannot compute {a!r} {expr.op} {b!r}", fr, expr.span) from None
            # Numbers stay within the float range (docs/language.md): a float overflowing to infinity
            # from finite operands, or an integer as large, stops the cycle; an infinite sensor value
            # goes through IEEE arithmetic as it is. (The range test costs about 240 instructions.)
            try:
                if smallest <= value <= largest:
                    return value
            except TypeError:  # not a number: a value of an untyped sensor, passed on as it always was
                return value
            if not (a - a == 0.0 and b - b == 0.0):  # an operand is infinite or NaN (x - x is 0 when finite)
                return value
            raise overflow(fr, a, b)
        return arith

    def compare(self, expr: n.Compare):
        op, slot = _COMPARE[expr.op], self._plain_slot(expr.left)

        def fail(fr, a, b):
            return self.error(f"cannot compare {a!r} {expr.op} {b!r}", fr, expr.span)

        if slot is not None and isinstance(expr.right, n.Number):
            # The common ``?tti < 2.5``: no closure call per operand. A fast path: 2,667 (1.2%).
            constant = expr.right.value

            def compare_constant(fr):
                a = fr.env[slot]
                try:
                    return a is not None and op(a, constant)  # a missing value compares false
                except TypeError:
                    raise fail(fr, a, constant) from None
            return compare_constant
        left, right = self.expr(expr.left), self.expr(expr.right)

        def compare(fr):
            a, b = left(fr), right(fr)
            if a is None or b is None:
                return False
            try:
                return op(a, b)
            except TypeError:
                raise fail(fr, a, b) from None
        return compare

    def call(self, call: n.Call):
        kind = self.checked.kind_of(call.name)
        if kind == "plan":
            return self.plan_call(call)
        if kind == "action":
            name, args, site = call.name, self.arguments(call), CallSite(call.span, call.name)
            return lambda fr: Action(name, args(fr), site, fr)
        if kind == "fact":
            solutions = self.fact_solutions(call)
            return lambda fr: next(solutions(fr), False)
        if kind == "builtin":
            return self.builtin(call)
        return self.sensor(call)

    def builtin(self, call: n.Call):
        function, args = BUILTINS[call.name][0], self.arguments(call)
        propagates_missing = call.name not in TAKES_MISSING

        def builtin(fr):
            values = args(fr)
            if propagates_missing and None in values:
                return None
            try:
                return function(*values)
            except (ValueError, TypeError, OverflowError) as error:
                raise self.error(f"{call.name}{values!r} failed: {error}", fr, call.span) from None
        return builtin
