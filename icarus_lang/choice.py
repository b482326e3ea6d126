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

from . import nodes as n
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


def choice_point(plan: n.Plan, kind_of, plans: dict) -> ChoicePoint:
    """A plan's ``:means`` as a choice point with one site per option; ``plans``: the compiled plans by name."""
    point = ChoicePoint(plan.name, plan.means.commit, plan.means.span)
    sites = []
    for index, option in enumerate(plan.means.options):
        kind = kind_of(option.name) if isinstance(option, n.Call) else None
        kind = kind if kind in ("plan", "action") else "statement"
        if kind == "plan":
            params = plans[option.name].params
        else:
            params = tuple(f"arg{i + 1}" for i in range(len(option.args))) if kind == "action" else ()
        sites.append(OptionSite(point, index, option.name if kind != "statement" else None, kind, params,
                                option.span, plans[option.name] if kind == "plan" else None))
    object.__setattr__(point, "options", tuple(sites))  # the sites name their point: made after it
    return point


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
