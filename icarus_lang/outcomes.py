"""Which of True, False and an Action each plan can return, and what that makes unreachable.

A small abstract interpretation over the three values, iterated to a fixed
point because plans may recurse. It finds clauses that can never be reached,
options that can never apply, and a top plan that can never act.
"""

from __future__ import annotations

from collections.abc import Callable

from . import nodes as n
from .runtime import Outcome

TRUE, FALSE, ACTION = Outcome.TRUE, Outcome.FALSE, Outcome.ACTION


def statement_outcomes(stmt, plans: dict[str, frozenset], kind_of: Callable) -> frozenset:
    if isinstance(stmt, n.Boolean):
        return frozenset({TRUE if stmt.value else FALSE})
    if isinstance(stmt, n.Not):
        inner = statement_outcomes(stmt.operand, plans, kind_of)
        return frozenset({TRUE: FALSE, FALSE: TRUE, ACTION: ACTION}[v] for v in inner)
    if isinstance(stmt, n.Sequence):
        steps = set()
        for step in stmt.steps:
            steps |= statement_outcomes(step, plans, kind_of)
        return frozenset({TRUE, FALSE} | ({ACTION} & steps))
    if isinstance(stmt, n.Compare) and isinstance(stmt.left, n.Number) and isinstance(stmt.right, n.Number):
        return frozenset({TRUE if _compare(stmt.op, stmt.left.value, stmt.right.value) else FALSE})
    if isinstance(stmt, n.Call):
        kind = kind_of(stmt.name)
        if kind == "plan":
            return plans[stmt.name]
        if kind == "action":
            return frozenset({ACTION})
    return frozenset({TRUE, FALSE})


def _compare(op: str, left: float, right: float) -> bool:
    return {"<": left < right, "<=": left <= right, ">": left > right, ">=": left >= right,
            "==": left == right, "!=": left != right}[op]


def plan_outcomes(plan: n.Plan, plans: dict[str, frozenset], kind_of: Callable, notes: list | None = None) -> frozenset:
    """The values ``plan`` can return, given those of the plans it calls.

    With ``notes``, appends (severity, message, span, hint) for what cannot be reached.
    """
    result: set[str] = set()
    go_on = plan.objective is None  # a missing objective is False: go on to :requires
    for index, clause in enumerate(plan.objective or ()):
        values = statement_outcomes(clause, plans, kind_of)
        result |= values & {ACTION}
        go_on = go_on or FALSE in values
        if TRUE not in values:
            _unreachable(notes, plan.objective[index + 1:], clause, values)
            break
    else:
        if plan.objective is not None:
            result.add(TRUE)
    if not go_on:
        if notes is not None and (plan.requires or plan.means):
            notes.append(("warning", f"the :requires and :means of {plan.name} are never reached",
                          plan.name_span, "its objective never evaluates to False"))
        return frozenset(result)
    for index, clause in enumerate(plan.requires or ()):
        values = statement_outcomes(clause, plans, kind_of)
        result |= values & {ACTION, FALSE}
        if TRUE not in values:
            _unreachable(notes, plan.requires[index + 1:], clause, values)
            if notes is not None and plan.means and not plan.requires[index + 1:]:
                notes.append(("warning", f"the :means of {plan.name} is never reached", plan.means.span,
                              "the last requirement never evaluates to True"))
            return frozenset(result)
    if plan.means is None or not plan.means.options:
        result.add(FALSE)
        return frozenset(result)
    every_false = True
    for option in plan.means.options:
        values = statement_outcomes(option, plans, kind_of)
        result |= values & {ACTION, TRUE}
        every_false = every_false and FALSE in values
        if notes is not None and ACTION not in values:
            what = "can never apply" if TRUE not in values else "never returns an action"
            notes.append(("warning", f"this option of {plan.name} {what}", _head(option), ""))
    if every_false:
        result.add(FALSE)
    return frozenset(result)


def _head(stmt) -> n.Span:
    return stmt.span


def _unreachable(notes, rest, clause, values) -> None:
    if notes is not None and rest:
        why = "returns an action" if values == {ACTION} else "never evaluates to True"
        notes.append(("warning", "this statement is never reached", rest[0].span,
                      f"the statement before it (line {clause.span.line}) always {why}" if values == {ACTION}
                      else f"the statement before it (line {clause.span.line}) {why}"))


def reachability(plans: dict[str, n.Plan], top: str, kind_of: Callable) -> list[tuple]:
    """Warnings about what no cycle can reach, and the top plan's possible results."""
    # A worklist: a plan is evaluated again only when a plan it calls changed. Values only grow
    # in the lattice of subsets of {TRUE, FALSE, ACTION}, so each plan changes at most three times.
    values = {name: frozenset() for name in plans}
    callers: dict[str, set[str]] = {name: set() for name in plans}
    for name, plan in plans.items():
        for call in calls_in(plan):
            if call.name in plans and kind_of(call.name) == "plan":
                callers[call.name].add(name)
    todo, queued = list(plans), set(plans)
    while todo:
        name = todo.pop()
        queued.discard(name)
        new = plan_outcomes(plans[name], values, kind_of) | values[name]
        if new != values[name]:
            values[name] = new
            for caller in callers[name] - queued:
                queued.add(caller)
                todo.append(caller)
    notes: list[tuple] = []
    for plan in plans.values():
        plan_outcomes(plan, values, kind_of, notes)
    if ACTION not in values[top]:
        notes.append(("warning", f"the top plan {top} can never return an action", plans[top].name_span, ""))
    called = _called_from(top, plans, kind_of)
    for name, plan in plans.items():
        if name not in called:
            notes.append(("warning", f"plan {name} is never called from the top plan {top}", plan.name_span, ""))
    return notes


def _called_from(top: str, plans: dict[str, n.Plan], kind_of: Callable) -> set[str]:
    seen, todo = {top}, [top]
    while todo:
        for call in calls_in(plans[todo.pop()]):
            if kind_of(call.name) == "plan" and call.name not in seen:
                seen.add(call.name)
                todo.append(call.name)
    return seen


def calls_in(plan: n.Plan):
    """Every Call node in a plan's fields, in source order."""
    stack = list(reversed([*(plan.objective or ()), *(plan.requires or ()),
                           *(plan.means.options if plan.means else ())]))
    while stack:
        node = stack.pop()
        if isinstance(node, n.Call):
            yield node
            stack.extend(reversed(node.args))
        elif isinstance(node, (n.Not, n.Negate)):
            stack.append(node.operand)
        elif isinstance(node, (n.Arith, n.Compare)):
            stack.extend((node.right, node.left))
        elif isinstance(node, n.Bind):
            stack.append(node.expr)
        elif isinstance(node, n.Sequence):
            stack.extend(reversed(node.steps))


def recursive_calls(plans: dict[str, n.Plan]) -> set[tuple[str, str]]:
    """(caller, callee) pairs on a cycle of the call graph: only these calls count recursion depth."""
    graph = {name: {c.name for c in calls_in(plan) if c.name in plans} for name, plan in plans.items()}
    reach = {}
    for start in graph:
        seen, todo = set(), [start]
        while todo:
            for callee in graph[todo.pop()]:
                if callee not in seen:
                    seen.add(callee)
                    todo.append(callee)
        reach[start] = seen
    return {(a, b) for a, callees in graph.items() for b in callees if a in reach[b]}
