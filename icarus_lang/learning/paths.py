"""Calling paths named by the plans' structure, so that learned values survive edits of the plan file.

A value function's key is its calling path: the top plan's name, then one
step per call down to the frame, each ``callee@where`` in the caller::

    Drive>Avoid-trouble-ahead@objective>move-left@means/2>change-left@means/0

An option of a choice point is ``callee@means/i`` (its position among the
options); any other call is named by its field (``@objective``,
``@requires``, or ``@means/i`` inside a statement option), with ``#n`` for
the n-th call of the same callee there. Lines and columns play no part:
editing a comment, the whitespace or the order of plans keeps every key;
renaming a callee changes the keys of the paths through its calls, and of
nothing else.

:func:`carry_over` says which of a model's functions still fit a program,
possibly an edited version of the one it was trained on: a function carries
over when its path exists and its features are the ones that path has now.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .. import nodes as n
from ..checked import CheckedProgram
from ..runtime import CompiledPlan


def _calls(statement) -> list[n.Call]:
    """Every call in a statement, in source order."""
    found, todo = [], [statement]
    while todo:
        node = todo.pop()
        if isinstance(node, n.Call):
            found.append(node)
        todo.extend(reversed(n.children(node)))
    return found


def step_labels(plan: n.Plan) -> dict[n.Span, tuple[str, n.Call]]:
    """Each call in ``plan`` (by its span, which the runtime's call sites carry) -> (step label, the call)."""
    groups = [(name, [c for s in statements or () for c in _calls(s)])
              for name, statements in (("objective", plan.objective), ("requires", plan.requires))]
    for i, option in enumerate(plan.means.options if plan.means else ()):
        if isinstance(option, n.Call):  # the option itself; calls in its arguments are no frames
            groups.append((f"means/{i}", [option]))
        else:
            groups.append((f"means/{i}", _calls(option)))
    labels = {}
    for where, calls in groups:
        seen: dict[str, int] = {}
        for call in calls:
            seen[call.name] = seen.get(call.name, 0) + 1
            count = seen[call.name]
            labels[call.span] = (f"{call.name}@{where}" + (f"#{count}" if count > 1 else ""), call)
    return labels


def step_label(site, caller: n.Plan) -> str:
    """The step of a path through ``site`` (an OptionSite or CallSite) in the plan ``caller``."""
    return step_labels(caller)[site.span][0]


def option_label(callee: str, index: int) -> str:
    """The last step of the paths that end at option ``index`` of a choice point."""
    return f"{callee}@means/{index}"


def feature_names(key: str, checked: CheckedProgram) -> list[str] | None:
    """The features (after the bias and state features) the path ``key`` has in ``checked``; None if the
    program has no such path."""
    first, *steps = key.split(">")
    if first != checked.top:
        return None
    plan, names = checked.plans[first], []
    for i, step in enumerate((None, *steps)):
        if step is not None:
            found = {label: call for label, call in step_labels(plan).values()}.get(step)
            if found is None:
                return None
            if checked.kind_of(found.name) == "action":
                if i != len(steps):
                    return None
                return names + [f"{found.name}.arg{k + 1}" for k in range(len(found.args))]
            if checked.kind_of(found.name) != "plan":
                return None
            plan = checked.plans[found.name]
        compiled = CompiledPlan(plan, checked.layouts[plan.name])
        names += [f"{plan.name}.{compiled.slot_names[s]}" for s in compiled.numeric_slots]
    return names


@dataclass
class CarryOver:
    """Which of a model's value functions fit a program: ``kept`` by key; ``vanished`` (key, why)."""

    kept: dict = field(default_factory=dict)
    vanished: list[tuple[str, str]] = field(default_factory=list)


def carry_over(functions: dict, checked: CheckedProgram) -> CarryOver:
    """Split value functions into those whose path and feature layout exist in ``checked`` and the rest.

    Features are compared after the bias and the state features, which the reward table decides, not
    the plans (a learner makes a function whose state features differ anew, at zero).
    """
    result = CarryOver()
    for key, vf in functions.items():
        names = feature_names(key, checked)
        if names is None:
            result.vanished.append((key, "no such calling path"))
            continue
        root, tail = vf.names[:len(vf.names) - len(names)], vf.names[len(vf.names) - len(names):]
        if tail != names or not root or root[0] != "bias" or not all(r.startswith("state.") for r in root[1:]):
            result.vanished.append((key, "its features changed"))
        else:
            result.kept[key] = vf
    return result


def from_positions(key: str, program: n.Program) -> str | None:
    """A key of an icarus-model version 1 (``Drive>Avoid-trouble-ahead@15:12>...``, steps by line and column)
    as the structural key of the same path in ``program``, the file it was trained on; None if it is not one."""
    first, *steps = key.split(">")
    plans = {p.name: p for p in program.plans}
    if first not in plans:
        return None
    plan, converted = plans[first], [first]
    for step in steps:
        callee, _, position = step.rpartition("@")
        line, _, column = position.partition(":")
        labels = {(span.line, span.column): label for span, (label, call) in step_labels(plan).items()
                  if call.name == callee} if plan is not None else {}
        if not (line.isdigit() and column.isdigit()) or (int(line), int(column)) not in labels:
            return None
        converted.append(labels[int(line), int(column)])
        plan = plans.get(callee)  # None below an action: a step after it finds nothing
    return ">".join(converted)
