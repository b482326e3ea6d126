"""What an Icarus program means: a plain evaluator of the checked tree, one branch per form.

This is the language of docs/language.md written as code to be read, in the
spirit of Norvig's lispy ``eval``: each cycle walks the tree from the top
plan and returns the top plan's value (True, False or an Action) and its
calling stack. It trusts its input, as lispy does after ``expand``: the
checker has resolved every name, arity and variable slot.

``compiler.py`` renders the same meaning as closures, for speed;
tests/test_reference.py holds the two equal on generated programs and
worlds. Where they differ, this module is right.
"""

from __future__ import annotations

import operator
from numbers import Real

import numpy as np

from . import nodes as n
from .builtins import BUILTINS, TAKES_MISSING
from .choice import Candidate, ChoicePoint, FirstChooser, OptionSite, choice_point
from .outcomes import recursive_calls
from .runtime import UNBOUND, Action, CallSite, CompiledPlan, Decision, Frame, runtime_error

ARITHMETIC = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}
COMPARISON = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge,
              "==": operator.eq, "!=": operator.ne}
_UNMEASURED = object()


class Reference:
    """Evaluates a checked program in a world, one cycle per :meth:`decide`, by walking its tree."""

    def __init__(self, program, world, chooser=None, max_depth: int = 100):
        self.program, self.world = program, world
        self.chooser = chooser or FirstChooser()
        self.max_depth = max_depth
        self.plans = {name: CompiledPlan(plan, program.layouts[name]) for name, plan in program.plans.items()}
        self.recursive = recursive_calls(program.plans)
        self.sites: dict[int, object] = {}  # id(call node) -> its site: frames and sequences are keyed by sites
        for plan in self.plans.values():
            if plan.node.means is not None and plan.node.means.options:
                plan.point = choice_point(plan.node, program.kind_of, self.plans)
        self.cycle = 0
        self.sequences: dict[tuple, tuple[int, int]] = {}  # calling path -> (position, last cycle evaluated)

    def decide(self) -> Decision:
        self.cycle += 1
        self.measured: dict = {}  # sensor values of this cycle: each is measured at most once
        self.pending: list = []  # sequence positions reached this cycle; rejected options drop theirs
        self.depth = 0
        value = self.run(Frame(self.plans[self.program.top], None, (), None))
        for key, position in self.pending:
            self.sequences[key] = (position, self.cycle)
        return Decision(value, self.cycle)

    # -- a plan: objective, requires, means -----------------------------------

    def run(self, fr: Frame):
        plan = fr.plan.node
        if plan.objective is not None:
            # An output parameter the objective bound before failing is unbound again for :requires.
            unbound = [i for i in self.program.layouts[plan.name].output_params if fr.env[i] is UNBOUND]
            for clause in plan.objective:
                value = self.statement(clause, fr)
                if value is False:
                    for i in unbound:
                        fr.env[i] = UNBOUND
                    break
                if value is not True:
                    return value  # an action: a process is a goal
            else:
                return True  # every objective clause holds: nothing to do
        value = self.requires(plan.requires or (), fr)
        if value is not True:
            return value
        return self.means(plan, fr)

    def requires(self, clauses, fr: Frame):
        """A conjunction; a fact pattern that binds tries its next match when a later clause fails."""
        for at, clause in enumerate(clauses):
            if self._binding_fact(clause, fr):
                for _ in self.facts(clause, fr):
                    saved = fr.env[:]
                    value = self.requires(clauses[at + 1:], fr)
                    if value is not False:
                        return value
                    fr.env[:] = saved
                return False
            value = self.statement(clause, fr)
            if value is not True:
                return value
        return True

    def means(self, plan: n.Plan, fr: Frame):
        if plan.means is None or not plan.means.options:
            return False
        if len(plan.means.options) == 1:
            return self.statement(plan.means.options[0], fr)  # one option is no choice
        point = fr.plan.point
        if point.commit:
            return self.commit(point, plan.means.options, fr)
        return self.investigate(point, plan.means.options, fr)

    def investigate(self, point: ChoicePoint, options, fr: Frame):
        """Every option is evaluated; the chooser picks among those that return an action."""
        found, spans, done = [], [], False
        for site, option in zip(point.options, options):
            start = len(self.pending)
            args = self.option_arguments(site, option, fr)
            value, callee = self.option(site, option, args, fr)
            if value is False:
                del self.pending[start:]  # an option that does not apply advances no sequence
            elif value is True:
                done = True
            else:
                found.append(Candidate(site, args, value, callee))
                spans.append((start, len(self.pending)))
        if not found:
            return done
        pick = found[0] if len(found) == 1 else self.chooser.choose(point, fr, found)
        for candidate, (start, end) in reversed(list(zip(found, spans))):
            if candidate is not pick:
                del self.pending[start:end]
        fr.choice, fr.candidates = pick, found
        return pick.value

    def commit(self, point: ChoicePoint, options, fr: Frame):
        """The chooser orders the options by their arguments; the first that is not False is taken."""
        node_of = dict(zip(point.options, options))
        candidates = [Candidate(site, self.option_arguments(site, option, fr))
                      for site, option in zip(point.options, options)]
        ordered = self.chooser.rank(point, fr, candidates) if len(candidates) > 1 else candidates
        tried = []
        for candidate in ordered:
            value, callee = self.option(candidate.site, node_of[candidate.site], candidate.args, fr)
            tried.append(candidate._replace(value=value, frame=callee))
            if value is not False:
                fr.choice, fr.candidates = tried[-1], tuple(tried)
                return value
        fr.candidates = tuple(tried)
        return False

    def option_arguments(self, site: OptionSite, option, fr: Frame) -> tuple:
        return () if site.kind == "statement" else self.arguments(option, fr)
    def option(self, site: OptionSite, option, args: tuple, fr: Frame):
        """(value, the callee's frame or the action) of one option, given its argument values."""
        if site.kind == "statement":
            return self.statement(option, fr), None
        if site.kind == "action":
            action = Action(option.name, args, site, fr)
            return action, action
        child = Frame(self.plans[option.name], site, args, fr)
        return self.call_plan(option, child, fr), child

    # -- statements: True, False or an Action -------------------------------

    def statement(self, stmt, fr: Frame):
        if isinstance(stmt, n.Bind):
            value = self.value(stmt.expr, fr)
            if value is None:
                return False  # a missing value binds nothing
            slot = self.slot(stmt.var, fr)
            if fr.env[slot] is UNBOUND:
                fr.env[slot] = value
                return True
            return fr.env[slot] == value  # bound already: unify
        if isinstance(stmt, n.Not):
            value = self.statement(stmt.operand, fr)
            if value is True:
                return False
            if value is False:
                return True
            return value  # an action passes through
        if isinstance(stmt, n.Sequence):
            return self.sequence(stmt, fr)
        if isinstance(stmt, n.Call) and self.kind(stmt) == "sensor" and self.returns(stmt) == "boolean":
            return self.value(stmt, fr) is True  # a missing boolean is False
        if isinstance(stmt, n.Boolean | n.Compare) or \
                (isinstance(stmt, n.Call) and self.kind(stmt) in ("plan", "action", "fact")):
            return self.value(stmt, fr)
        value = self.value(stmt, fr)
        if isinstance(value, bool | Action):
            return value
        if value is None:
            return False  # a missing object
        if isinstance(value, Real | str):
            raise runtime_error(f"statement evaluated to {value!r}, not True, False or an action", fr, stmt.span)
        return True  # an object that is there

    def sequence(self, stmt: n.Sequence, fr: Frame):
        """Resume at the step reached last cycle; True steps are done, a False one resets."""
        key, frame = [id(stmt)], fr
        while frame is not None:  # the calling path: the same sequence called from two places is two
            key.append(id(frame.site))
            frame = frame.parent
        key = tuple(key)
        position, seen = self.sequences.get(key, (0, -1))
        if seen != self.cycle - 1:
            position = 0  # not evaluated last cycle: start again
        while position < len(stmt.steps):
            step = stmt.steps[position]
            value = self.statement(step, fr)
            if value is True:
                position += 1
            elif value is False:
                self.pending.append((key, 0))
                return False
            else:
                primitive = isinstance(step, n.Call) and self.kind(step) == "action"
                self.pending.append((key, position + 1 if primitive else position))  # a primitive is done once
                return value
        self.pending.append((key, 0))
        return True

    # -- expressions: values, None when missing -----------------------------

    def value(self, expr, fr: Frame):
        if isinstance(expr, n.Number | n.String | n.Boolean):
            return expr.value
        if isinstance(expr, n.Var):
            slot = self.slot(expr, fr)
            value = fr.env[slot]
            # UNBOUND is read here only from a variable passed for a plan to bind (an error if it did
            # not), or from an output parameter handed on to a plan that binds it.
            if value is UNBOUND and slot in self.program.layouts[fr.plan.name].checked_slots:
                raise runtime_error(f"variable {expr.name} was not bound by the plan it was passed to", fr, expr.span)
            return value
        if isinstance(expr, n.Negate):
            value = self.value(expr.operand, fr)
            if value is None:
                return None
            try:
                return -value
            except TypeError:
                raise runtime_error(f"cannot negate {value!r}", fr, expr.span) from None
        if isinstance(expr, n.Arith):
            a, b = self.value(expr.left, fr), self.value(expr.right, fr)
            if a is None or b is None:
                return None
            try:
                return ARITHMETIC[expr.op](a, b)
            except ZeroDivisionError:
                raise runtime_error("division by zero", fr, expr.span) from None
            except TypeError:
                raise runtime_error(f"cannot compute {a!r} {expr.op} {b!r}", fr, expr.span) from None
        if isinstance(expr, n.Compare):
            a, b = self.value(expr.left, fr), self.value(expr.right, fr)
            if a is None or b is None:
                return False  # a missing value fails every comparison
            try:
                return COMPARISON[expr.op](a, b)
            except TypeError:
                raise runtime_error(f"cannot compare {a!r} {expr.op} {b!r}", fr, expr.span) from None
        kind = self.kind(expr)
        if kind == "plan":
            child = Frame(self.plans[expr.name], self.site(expr), self.arguments(expr, fr), fr)
            return self.call_plan(expr, child, fr)
        if kind == "action":
            return Action(expr.name, self.arguments(expr, fr), self.site(expr), fr)
        if kind == "fact":
            return next(self.facts(expr, fr), False)
        if kind == "builtin":
            return self.builtin(expr, fr)
        return self.sensor(expr, fr)

    def arguments(self, call: n.Call, fr: Frame) -> tuple:
        """Argument values; an unbound variable passed for a plan to bind goes as UNBOUND."""
        outs = self.program.layouts[fr.plan.name].out_args.get(id(call), ())
        return tuple(UNBOUND if i in outs else self.value(a, fr) for i, a in enumerate(call.args))

    def call_plan(self, call: n.Call, child: Frame, fr: Frame):
        """Run ``child``; a plan that did not fail hands values back through the variables passed unbound."""
        counted = (fr.plan.name, call.name) in self.recursive
        if counted:
            self.depth += 1
        try:
            if counted and self.depth > self.max_depth:
                raise runtime_error(f"recursion deeper than {self.max_depth} plans", fr, call.span)
            value = self.run(child)
        finally:
            if counted:
                self.depth -= 1
        layout = self.program.layouts[fr.plan.name]
        if value is not False:
            for i in (*layout.out_args.get(id(call), ()), *layout.relay_args.get(id(call), ())):
                slot = layout.var_slots[id(call.args[i])]
                if fr.env[slot] is UNBOUND:
                    fr.env[slot] = child.env[i]
        return value

    def builtin(self, call: n.Call, fr: Frame):
        values = self.arguments(call, fr)
        if None in values and call.name not in TAKES_MISSING:
            return None
        try:
            return BUILTINS[call.name][0](*values)
        except (ValueError, TypeError, OverflowError) as error:
            raise runtime_error(f"{call.name}{values!r} failed: {error}", fr, call.span) from None

    def sensor(self, call: n.Call, fr: Frame):
        values = self.arguments(call, fr)
        if any(v is None for v in values):  # a missing argument: the reading is missing too, as for a built-in
            return None
        key = (call.name, *values)
        try:
            value = self.measured.get(key, _UNMEASURED)
        except TypeError:  # an unhashable argument: measured every time
            key, value = None, _UNMEASURED
        if value is not _UNMEASURED:
            return value
        try:
            raw = self.world.sensor_functions[call.name](*values)
        except Exception as error:  # a sensor is user code
            raise runtime_error(f"sensor {call.name} raised {type(error).__name__}: {error}", fr, call.span) from error
        value = _typed(raw, self.returns(call))
        if value is _UNMEASURED:
            raise runtime_error(f"sensor {call.name} returned {raw!r}, expected a {self.returns(call)}", fr, call.span)
        if key is not None:
            self.measured[key] = value
        return value

    def facts(self, call: n.Call, fr: Frame):
        """For each fact that matches the pattern: bind its variables, then yield."""
        layout = self.program.layouts[fr.plan.name]
        binds = layout.fact_binds[id(call)]
        key = ("facts", call.name)
        if key not in self.measured:
            try:
                self.measured[key] = [tuple(f) for f in self.world.fact_functions[call.name]()]
            except Exception as error:
                raise runtime_error(f"facts {call.name} raised {type(error).__name__}: {error}", fr,
                                    call.span) from error
        wanted = [None if b else self.value(a, fr) for a, b in zip(call.args, binds)]
        slots = [layout.var_slots[id(a)] if b else None for a, b in zip(call.args, binds)]
        for fact in self.measured[key]:
            if len(fact) != len(call.args):
                raise runtime_error(f"fact {call.name}{fact!r} has {len(fact)} fields, expected {len(call.args)}",
                                    fr, call.span)
            tests_hold = all(b or fact[i] == wanted[i] for i, b in enumerate(binds))
            # A variable written twice matches only equal fields.
            repeats_hold = all(fact[i] == fact[slots.index(s)] for i, s in enumerate(slots)
                               if s is not None and slots.index(s) < i)
            if tests_hold and repeats_hold:
                for i, slot in enumerate(slots):
                    if slot is not None:
                        fr.env[slot] = fact[i]
                yield True
        for slot in slots:
            if slot is not None:
                fr.env[slot] = UNBOUND

    # -- what the checker resolved ------------------------------------------

    def kind(self, call: n.Call) -> str:
        return self.program.kind_of(call.name)

    def returns(self, call: n.Call) -> str:
        return self.program.vocabulary.sensors[call.name].returns

    def slot(self, var: n.Var, fr: Frame) -> int:
        return self.program.layouts[fr.plan.name].var_slots[id(var)]

    def _binding_fact(self, stmt, fr: Frame) -> bool:
        return isinstance(stmt, n.Call) and self.kind(stmt) == "fact" and \
            any(self.program.layouts[fr.plan.name].fact_binds[id(stmt)])

    def site(self, call: n.Call) -> CallSite:
        return self.sites.setdefault(id(call), CallSite(call.span, call.name))


def _typed(value, returns: str):
    """A sensor's value as its declared kind (numpy scalars become Python ones); _UNMEASURED if it is not one."""
    if value is None or returns in ("object", "any"):
        return value
    if returns == "number":
        if type(value) in (int, float):
            return value
        return float(value) if isinstance(value, Real) and not isinstance(value, bool | np.bool_) else _UNMEASURED
    if returns == "boolean":
        return value if type(value) is bool else bool(value) if isinstance(value, np.bool_) else _UNMEASURED
    return value if type(value) is str else _UNMEASURED
