"""What the checker hands the compiler: a program that passed, and where each plan's variables live."""

from __future__ import annotations

from dataclasses import dataclass, field

from . import nodes as n
from .builtins import BUILTINS
from .errors import Diagnostic
from .stack import FRAMES_PER_LEVEL, FRAMES_PER_PLAN
from .world import Vocabulary


@dataclass
class Layout:
    """Where a plan's variables live at run time."""

    slot_names: list[str] = field(default_factory=list)
    var_slots: dict[int, int] = field(default_factory=dict)  # id(Var node) -> slot
    frame_slots: list[int] = field(default_factory=list)  # slots shown as the frame's bindings
    slot_kinds: dict[int, str] = field(default_factory=dict)  # slot -> kind of the value bound to it
    checked_slots: set[int] = field(default_factory=set)  # slots an output parameter may leave unbound
    out_args: dict[int, tuple[int, ...]] = field(default_factory=dict)  # id(plan Call) -> positions passed unbound
    # id(plan Call) -> positions passing on one of this plan's own parameters that may have arrived
    # unbound (an output parameter handed down to a plan that binds it): copied back if still unbound.
    relay_args: dict[int, tuple[int, ...]] = field(default_factory=dict)
    output_params: tuple[int, ...] = ()  # parameters a caller may pass unbound
    fact_binds: dict[int, tuple[bool, ...]] = field(default_factory=dict)  # id(fact Call) -> binds?


@dataclass
class CheckedProgram:
    """A program that passed the checks, with what the compiler needs."""

    program: n.Program
    vocabulary: Vocabulary
    top: str
    plans: dict[str, n.Plan]
    layouts: dict[str, Layout]
    warnings: tuple[Diagnostic, ...]
    nesting: int = 0  # deepest nesting of statements and expressions, in levels

    def frames_per_plan(self) -> int:
        """Python frames one plan call can take in a recursive pass: its own and its deepest statement's."""
        return FRAMES_PER_PLAN + FRAMES_PER_LEVEL * self.nesting

    def kind_of(self, name: str) -> str:
        """``plan``, ``action``, ``sensor``, ``fact`` or ``builtin``."""
        return kind_of_name(name, self.plans, self.vocabulary)


def kind_of_name(name: str, plans: dict, vocabulary: Vocabulary) -> str | None:
    if name in plans:
        return "plan"
    if name in vocabulary.actions:
        return "action"
    if name in vocabulary.sensors:
        return "sensor"
    if name in vocabulary.facts:
        return "fact"
    if name in BUILTINS:
        return "builtin"
    return None
