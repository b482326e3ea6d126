"""A plan compiled: its fields run in the paper's order, and its calls of other plans.

Part of the compiler (``compiler.py`` mixes :class:`PlanFields` into its
plan compiler); the meaning it implements is ``reference.py``'s ``run``,
``requires`` and ``call_plan``.
"""

from __future__ import annotations

from . import nodes as n
from .runtime import UNBOUND, CallSite, CompiledPlan, Frame


class PlanFields:
    """The plan compiler's methods for a plan's fields and for calls of plans."""

    def compile(self, plan: n.Plan) -> None:
        objective = tuple(self.statement(s) for s in plan.objective) if plan.objective is not None else None
        requires = self.requires(plan.requires or ())
        means = self.means(plan) if plan.means and plan.means.options else None
        self.target.run = _plan_runner(objective, requires, means, self.layout.output_params)

    def requires(self, clauses):
        facts = [i for i, c in enumerate(clauses) if self._is_binding_fact(c)]
        if not facts:
            return tuple(self.statement(c) for c in clauses)
        # A fact pattern that binds may match several facts: if a later
        # requirement fails, try the next match (Prolog-style backtracking).
        steps = [(self.fact_solutions(c) if i in facts else self.statement(c), i in facts)
                 for i, c in enumerate(clauses)]

        def conjunction(fr, at=0):
            while at < len(steps):
                step, alternatives = steps[at]
                if alternatives:
                    for _ in step(fr):
                        saved = fr.env[:]  # later requirements' bindings must not survive a retry
                        value = conjunction(fr, at + 1)
                        if value is not False:
                            return value
                        fr.env[:] = saved
                    return False
                value = step(fr)
                if value is not True:
                    return value
                at += 1
            return True

        return (conjunction,)

    def _is_binding_fact(self, stmt) -> bool:
        return (isinstance(stmt, n.Call) and self.checked.kind_of(stmt.name) == "fact"
                and any(self.layout.fact_binds[id(stmt)]))

    def runner(self, callee: CompiledPlan, span: n.Span):
        """A depth-counting ``callee.run`` for a call that can recurse; None for the others,
        whose depth the program bounds (they call ``callee.run`` directly)."""
        if (self.target.name, callee.name) not in self.recursive:
            return None
        state = self.state

        def counted(child):
            state.depth += 1
            try:
                if state.depth > state.max_depth:
                    raise self.error(f"recursion deeper than {state.max_depth} plans", child.parent, span)
                return callee.run(child)
            finally:
                state.depth -= 1
        return counted

    def plan_call(self, call: n.Call):
        callee, args, site = self.plans[call.name], self.arguments(call), CallSite(call.span, call.name)
        out_slots = self._copy_back(call)
        if (self.target.name, callee.name) not in self.recursive and not out_slots:
            def plan_call(fr):  # the common case, kept free of depth counting and output copying
                return callee.run(Frame(callee, site, args(fr), fr))
            return plan_call
        run = self.runner(callee, call.span)

        def plan_call(fr):
            child = Frame(callee, site, args(fr), fr)
            value = run(child) if run else callee.run(child)
            if out_slots and value is not False:
                env = fr.env
                for i, slot in out_slots:
                    if env[slot] is UNBOUND:
                        env[slot] = child.env[i]
            return value
        return plan_call

    def _copy_back(self, call: n.Call) -> tuple[tuple[int, int], ...]:
        """(argument position, caller slot) for the values a plan call may return through its arguments."""
        positions = (*self.layout.out_args.get(id(call), ()), *self.layout.relay_args.get(id(call), ()))
        return tuple((i, self.layout.var_slots[id(call.args[i])]) for i in positions)


def _plan_runner(objective, requires, means, output_params=()):
    """The paper's evaluation order: objective, then requires, then means.

    Most plans have no :objective; they get a runner without that loop, and
    only plans with output parameters check them (a fast path: 12,735
    instructions of a decide, 5.8%, against one runner for all). An output
    parameter that arrived unbound and was bound by an objective that
    then failed is unbound again before :requires (the objective's bindings
    do not reach it).
    """
    if means is None:
        def means(fr):
            return False

    def run_requires(fr):
        for clause in requires:
            value = clause(fr)
            if value is not True:
                return value
        return means(fr)

    if objective is None:
        return run_requires
    if output_params:
        plain = _plan_runner(objective, requires, means)

        def run_resetting(fr):
            env = fr.env
            unbound = [i for i in output_params if env[i] is UNBOUND]
            if not unbound:
                return plain(fr)
            for clause in objective:
                value = clause(fr)
                if value is True:
                    continue
                if value is False:
                    for i in unbound:
                        env[i] = UNBOUND
                    return run_requires(fr)
                return value
            return True
        return run_resetting

    def run(fr):
        for clause in objective:
            value = clause(fr)
            if value is True:
                continue
            if value is False:
                return run_requires(fr)
            return value
        return True  # every objective clause holds: nothing to do
    return run
