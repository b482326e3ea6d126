"""What a cycle is made of: frames, actions, the decision, the unbound marker, and the state compiled code keeps.

Data only: the compiler builds these as it evaluates, the interpreter
returns them, choosers and learners read them. Nothing here imports the
compiler or the interpreter.
"""

from __future__ import annotations

from enum import Enum
from typing import TYPE_CHECKING, NamedTuple

from .errors import IcarusRuntimeError

if TYPE_CHECKING:
    from . import nodes as n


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
    shape (names, slots) without needing to know how it runs. ``layout`` is
    the checker's ``check.Layout`` for the plan; neither it nor ``point`` (a
    ``choice.ChoicePoint``) is imported here, so that this module, which
    they and the checker's analysis read, imports none of them.
    """

    def __init__(self, plan: n.Plan, layout):
        self.name = plan.name
        self.node = plan
        self.params = tuple(p.name for p in plan.params)
        self.slot_names = layout.slot_names
        self.frame_slots = tuple(layout.frame_slots)
        # Bindings that can be numbers: the features a learner values this plan's frames by.
        self.numeric_slots = tuple(s for s in layout.frame_slots
                                   if layout.slot_kinds.get(s, "any") in ("number", "boolean", "any"))
        self.blank = (UNBOUND,) * (len(layout.slot_names) - len(plan.params))
        self.point = None  # the plan's choice point, if its :means offers one
        self.run = None  # set by the compiler once every plan exists (plans call each other)


class CycleState:
    """What compiled code reads and writes as it evaluates: the cycle's number, its sensor values and
    recursion depth, the chooser, and the sequence positions, the one memory that crosses cycles.

    The interpreter owns one and starts each cycle on it; compiled closures hold it, never the interpreter.
    """

    __slots__ = ("chooser", "max_depth", "cycle", "depth", "sensor_cache", "sequences", "pending_sequences",
                 "sequence_names", "restored_sequences")

    def __init__(self, chooser, max_depth: int):
        self.chooser = chooser
        self.max_depth = max_depth
        self.cycle = 0
        self.depth = 0  # nesting of recursive plan calls in the current cycle
        self.sensor_cache: dict = {}  # sensor and fact values measured this cycle
        self.sequences: dict = {}  # key -> (position, last cycle evaluated)
        self.pending_sequences: list = []  # (key, position) written this cycle, in order
        self.sequence_names: dict = {}  # key (object ids) -> a name that holds across processes
        self.restored_sequences: dict = {}  # name -> (position, cycle) from a checkpoint, until seen

    def start(self) -> None:
        """A new cycle: nothing measured, nothing nested, no sequence moved yet."""
        self.cycle += 1
        self.sensor_cache.clear()
        self.depth = 0
        self.pending_sequences.clear()

    def commit_sequences(self) -> None:
        """The cycle is over: the positions its sequences reached hold for the next."""
        # Options rejected at a choice point have already removed their entries (compiler._investigate):
        # investigating an option must not advance it.
        for key, position in self.pending_sequences:
            self.sequences[key] = (position, self.cycle)
        self.pending_sequences.clear()

    def forget_sequences(self) -> None:
        """A new episode: every sequence starts again from its first step."""
        self.sequences.clear()
        self.restored_sequences.clear()

    def new_sequence(self, key: tuple, statement, frame: Frame) -> tuple[int, int]:
        """A sequence's first evaluation at this calling path: name its key, which is made of object
        ids, so that a checkpoint can hold its position; (position, last cycle evaluated)."""
        labels = [f"sequence@{statement.span.line}:{statement.span.column}"]
        while frame is not None:
            site = frame.site
            labels.append(frame.plan.name if site is None else
                          f"{site.callee or 'statement'}@{site.span.line}:{site.span.column}")
            frame = frame.parent
        name = "<".join(labels)
        self.sequence_names[key] = name
        entry = self.restored_sequences.pop(name, None)
        if entry is None:
            return 0, -1
        self.sequences[key] = entry
        return entry

    def state(self) -> dict:
        """The cycle and the positions of the sequences evaluated in it, as JSON values (checkpoint.py).

        A position not evaluated in the last cycle restarts from the first step, so it is left out.
        """
        live = {name: list(entry) for name, entry in self.restored_sequences.items() if entry[1] == self.cycle}
        for key, entry in self.sequences.items():
            if entry[1] == self.cycle:
                live[self.sequence_names[key]] = list(entry)
        return {"cycle": self.cycle, "sequences": live}

    def restore(self, state: dict) -> None:
        """Continue from :meth:`state`: positions are matched by name as their sequences come round."""
        self.cycle = int(state["cycle"])
        self.sequences.clear()
        self.sequence_names.clear()
        self.restored_sequences = {str(name): (int(p), int(c)) for name, (p, c) in state["sequences"].items()}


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


class Outcome(Enum):
    """Which of the three values a statement, a plan or a cycle came to (docs/language.md, "Three values").

    At run time the values themselves are Python's True and False and :class:`Action` objects: a
    comparison makes a bool at no cost, and choosers and learners read the action. Outcome names the
    three where code reasons about them: the load-time analysis of what each plan can return
    (outcomes.py), and :meth:`of` for any value.
    """

    TRUE = "True"
    FALSE = "False"
    ACTION = "Action"

    @classmethod
    def of(cls, value) -> Outcome:
        if value is True:
            return cls.TRUE
        if value is False:
            return cls.FALSE
        if isinstance(value, Action):
            return cls.ACTION
        raise TypeError(f"{value!r} is not an outcome: True, False or an Action")


class Decision(NamedTuple):
    """What one cycle produced: the top plan's value, and the action if it is one."""

    value: object  # True, False or an Action
    cycle: int

    @property
    def outcome(self) -> Outcome:
        return Outcome.of(self.value)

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
