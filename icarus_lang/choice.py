"""Choice points and the chooser interface: where the learner plugs into the interpreter.

A ``:means`` field is a :class:`ChoicePoint`; each option is an
:class:`OptionSite`. Each cycle the interpreter hands the chooser the frame
that is choosing and the options as :class:`Candidate` records (the argument
values, and in investigate mode the action each returned), and the chooser
returns the pick. The interpreter never sees a learner; a learner never sees
syntax.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple, Protocol

from .nodes import Span

if TYPE_CHECKING:
    from .runtime import Frame


@dataclass(frozen=True, slots=True, eq=False)
class OptionSite:
    """One option of a choice point, fixed at load time."""

    point: ChoicePoint
    index: int
    callee: str | None  # the plan or action called, None for any other statement
    kind: str  # "plan", "action" or "statement"
    params: tuple[str, ...]  # the callee's parameter names (a plan's), or "arg1", ... for an action
    span: Span
    target: object = field(default=None, repr=False)  # the compiled callee plan, for plan options

    @property
    def key(self) -> str:
        """A stable name, ``Plan/index:callee``, for tables of values and saved models."""
        return f"{self.point.plan}/{self.index}:{self.callee or 'statement'}"


@dataclass(frozen=True, slots=True, eq=False)
class ChoicePoint:
    """A plan's ``:means`` field."""

    plan: str
    commit: bool
    span: Span
    options: tuple[OptionSite, ...] = ()


class Candidate(NamedTuple):
    """An option at one cycle: its arguments, and once investigated its result.

    A tuple, because the interpreter makes several every cycle.
    """

    site: OptionSite
    args: tuple
    value: object = None  # True or an Action once investigated; None before
    frame: object = None  # the callee's Frame (a plan) or the Action itself


class Chooser(Protocol):
    """Picks among options; the default takes the first, SHARSHA takes the best valued."""

    def choose(self, point: ChoicePoint, frame: Frame, candidates: Sequence[Candidate]) -> Candidate:
        """Investigate mode: pick one of the options that returned an action (two or more)."""

    def rank(self, point: ChoicePoint, frame: Frame, candidates: Sequence[Candidate]) -> Sequence[Candidate]:
        """Commit mode: order all options, before investigating any; the first that applies wins."""


class FirstChooser:
    """The default chooser: the first applicable option in source order."""

    def choose(self, point, frame, candidates):
        return candidates[0]

    def rank(self, point, frame, candidates):
        return candidates
