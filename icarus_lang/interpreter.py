"""The reactive interpreter: one cycle evaluates the top plan afresh into an action and its calling stack.

The checked program is compiled once (``compiler.py``) into closures over
:class:`Frame` objects and one :class:`CycleState`; each cycle
:meth:`Interpreter.decide` starts the state afresh and evaluates the top plan. Nothing survives from one cycle to
the next except the positions of ``sequence`` statements.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .choice import Chooser, FirstChooser
from .compiler import compile_program
from .errors import IcarusRuntimeError
from .runtime import UNBOUND, Action, CycleState, Decision, Frame, _make, literal, runtime_error
from .stack import make_room, restore

if TYPE_CHECKING:
    from .check import CheckedProgram
    from .world import World

__all__ = ["UNBOUND", "Action", "Decision", "Frame", "Interpreter", "literal"]

# Raised whenever the interpreter or compiler changes what a program decides in a given world state
# (its semantics, pinned by tests/test_semantics.py), so that an experiment does not reuse runs saved
# before (experiments/runner.py).
BEHAVIOUR = 1


class Interpreter:
    """Evaluates a checked program in a world, one cycle per :meth:`decide`.

    ``chooser`` picks at choice points (default: the first applicable
    option); ``max_depth`` bounds plan recursion. Each cycle first makes
    room on Python's stack for that many plans (plus one call of every plan
    that is not recursive), so the bound holds whatever the caller's depth.
    """

    def __init__(self, program: CheckedProgram, world: World, chooser: Chooser | None = None,
                 max_depth: int = 100):
        self.program = program
        self.world = world
        self.max_depth = max_depth
        self.cycle_state = CycleState(chooser or FirstChooser(), max_depth)
        self.plans = compile_program(program, world, self.cycle_state)
        self._top = self.plans[program.top]
        self.choice_points = {name: plan.point for name, plan in self.plans.items() if plan.point}
        # Calls that are not on a cycle of the call graph do not count depth, but each plan can
        # stand at most once on a path between the counted ones.
        self._frames = (max_depth + len(program.plans) + 1) * program.frames_per_plan()

    @property
    def chooser(self) -> Chooser:
        return self.cycle_state.chooser

    @chooser.setter
    def chooser(self, chooser: Chooser) -> None:
        self.cycle_state.chooser = chooser

    @property
    def cycle(self) -> int:
        return self.cycle_state.cycle

    def decide(self) -> Decision:
        """Evaluate the top plan once against the world's current state."""
        state = self.cycle_state
        state.start()
        top = Frame(self._top, None, (), None)
        previous = make_room(self._frames)
        try:
            value = self._top.run(top)
        except RecursionError:
            # Only past stack._CEILING frames: a max_depth of thousands, or a chain of thousands of plans.
            raise self.error("plans nested too deeply for Python's stack; lower max_depth", top, None) from None
        finally:
            restore(previous)
        if state.pending_sequences:
            state.commit_sequences()
        return _make(Decision, (value, state.cycle))

    def step(self) -> Decision:
        """Decide, then have the world carry out the action (if any)."""
        decision = self.decide()
        if decision.action is not None:
            self.world.execute(decision.action)
        return decision

    def state(self) -> dict:
        """The cycle and the sequence positions, as JSON values (checkpoint.py): :meth:`CycleState.state`."""
        return self.cycle_state.state()

    def restore(self, state: dict) -> None:
        """Continue from :meth:`state`: positions are matched by name as their sequences come round."""
        self.cycle_state.restore(state)

    def error(self, message: str, frame: Frame, span) -> IcarusRuntimeError:
        """The runtime error for ``frame``, with the Icarus calling stack above it."""
        return runtime_error(message, frame, span)
