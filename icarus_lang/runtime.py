"""What a cycle is made of: frames, actions, the decision, and the unbound marker.

Data only: the compiler builds these as it evaluates, the interpreter
returns them, choosers and learners read them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

from .errors import IcarusRuntimeError

if TYPE_CHECKING:
    from . import nodes as n
    from .check import Layout
    from .choice import ChoicePoint


class _Unbound:
    __slots__ = ()

    def __repr__(self) -> str:
        return "<unbound>"


UNBOUND = _Unbound()
_make = tuple.__new__  # builds a NamedTuple without its Python-level constructor


def literal(value) -> str:
    """A value as Icarus source would write it: ``"left"``, ``true``, ``12``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


class CallSite:
    """A call of a plan or action that is not a choice-point option."""

    __slots__ = ("span", "callee")

    def __init__(self, span: n.Span, callee: str):
        self.span, self.callee = span, callee


class CompiledPlan:
    """A plan ready to run: ``run(frame)`` returns True, False or an Action.

    Here, not in the compiler, because frames, choosers and learners read its
    shape (names, slots) without needing to know how it runs.
    """

    def __init__(self, plan: n.Plan, layout: Layout):
        self.name = plan.name
        self.node = plan
        self.params = tuple(p.name for p in plan.params)
        self.slot_names = layout.slot_names
        self.frame_slots = tuple(layout.frame_slots)
        # Bindings that can be numbers: the features a learner values this plan's frames by.
        self.numeric_slots = tuple(s for s in layout.frame_slots
                                   if layout.slot_kinds.get(s, "any") in ("number", "boolean", "any"))
        self.blank = (UNBOUND,) * (len(layout.slot_names) - len(plan.params))
        self.point: ChoicePoint | None = None
        self.run = None  # set by the compiler once every plan exists (plans call each other)


class Frame:
    """One plan call in one cycle: the plan, its arguments, its variables, its choice.

    ``site`` is the call that made it (None for the top plan); ``choice`` is
    the Candidate picked at the plan's choice point and ``candidates`` those
    that were considered (in investigate mode, the ones that returned an
    action; in commit mode, all options in the order tried).
    """

    __slots__ = ("plan", "site", "args", "parent", "env", "choice", "candidates")

    def __init__(self, plan: CompiledPlan, site, args: tuple, parent: Frame | None):
        self.plan = plan
        self.site = site
        self.args = args
        self.parent = parent
        self.env = [*args, *plan.blank]
        self.choice = None
        self.candidates = ()

    @property
    def name(self) -> str:
        return self.plan.name

    @property
    def params(self) -> dict[str, object]:
        """The plan's parameters and their values (UNBOUND for an unfilled output)."""
        return dict(zip(self.plan.params, self.env))

    @property
    def bindings(self) -> dict[str, object]:
        """Parameters and the variables bound in :objective and :requires, by name."""
        names = self.plan.slot_names
        return {names[s]: self.env[s] for s in self.plan.frame_slots if self.env[s] is not UNBOUND}

    @property
    def context(self) -> dict[str, object]:
        """Bindings inherited from every caller, named ``Plan.?var``, outermost first.

        This is the paper's implicit context (section 2.2): what a caller
        measured is visible to value estimation deeper in the calling tree.
        """
        chain = []
        frame = self.parent
        while frame is not None:
            chain.append(frame)
            frame = frame.parent
        return {f"{f.name}.{name}": value for f in reversed(chain) for name, value in f.bindings.items()}

    def __repr__(self) -> str:
        return f"Frame({self.plan.name}{self.args!r})"


class Action:
    """A primitive action returned by a plan; the last entry of a calling stack.

    ``parent`` is the frame of the plan that called it, ``site`` the call
    (an OptionSite when the action is an option of a choice point).
    """

    __slots__ = ("name", "args", "site", "parent")

    def __init__(self, name: str, args: tuple, site, parent: Frame | None):
        self.name = name
        self.args = args
        self.site = site
        self.parent = parent

    @property
    def context(self) -> dict[str, object]:
        """The bindings of every plan above the action, named ``Plan.?var``."""
        if self.parent is None:
            return {}
        context = self.parent.context
        context.update({f"{self.parent.name}.{k}": v for k, v in self.parent.bindings.items()})
        return context

    def __eq__(self, other) -> bool:
        return isinstance(other, Action) and other.name == self.name and other.args == self.args

    def __hash__(self) -> int:
        return hash((self.name, self.args))

    def __repr__(self) -> str:
        return f"{self.name}({', '.join(map(literal, self.args))})"


class Decision(NamedTuple):
    """What one cycle produced: the top plan's value, and the action if it is one."""

    value: object  # True, False or an Action
    cycle: int

    @property
    def action(self) -> Action | None:
        return self.value if isinstance(self.value, Action) else None

    @property
    def stack(self) -> tuple:
        """The calling stack: frames from the top plan down, then the action."""
        action = self.action
        if action is None:
            return ()
        chain = [action]
        frame = action.parent
        while frame is not None:
            chain.append(frame)
            frame = frame.parent
        return tuple(reversed(chain))


def runtime_error(message: str, frame: Frame | None, span) -> IcarusRuntimeError:
    """The runtime error for ``frame``, with the Icarus calling stack above it."""
    chain = []
    while frame is not None:
        chain.append((frame.plan.name, frame.args, frame.site.span if frame.site else None))
        frame = frame.parent
    return IcarusRuntimeError(message, chain[0][0] if chain else "?", span, tuple(reversed(chain)))
