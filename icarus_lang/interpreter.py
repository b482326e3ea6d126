"""The reactive interpreter: one cycle evaluates the top plan afresh into an action and its calling stack.

The checked program is compiled once (``compiler.py``) into closures over
:class:`Frame` objects; each cycle :meth:`Interpreter.decide` clears the
sensor cache and evaluates the top plan. Nothing survives from one cycle to
the next except the positions of ``sequence`` statements.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .choice import Chooser, FirstChooser
from .compiler import compile_program
from .errors import IcarusRuntimeError
from .runtime import UNBOUND, Action, Decision, Frame, _make, literal, runtime_error
from .stack import make_room, restore

if TYPE_CHECKING:
    from .check import CheckedProgram
    from .world import World

__all__ = ["UNBOUND", "Action", "Decision", "Frame", "Interpreter", "literal"]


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
        self.chooser = chooser or FirstChooser()
        self.max_depth = max_depth
        self.cycle = 0
        self.depth = 0  # nesting of recursive plan calls in the current cycle
        self.sensor_cache: dict = {}
        self.sequences: dict = {}  # key -> (position, last cycle evaluated)
        self.sequence_names: dict = {}  # key (object ids) -> a name that holds across processes
        self._restored_sequences: dict = {}  # name -> (position, cycle) from a checkpoint, until seen
        self.pending_sequences: list = []  # (key, position) written this cycle, in order
        self.plans = compile_program(program, world, self)
        self._top = self.plans[program.top]
        self.choice_points = {name: plan.point for name, plan in self.plans.items() if plan.point}
        # Calls that are not on a cycle of the call graph do not count depth, but each plan can
        # stand at most once on a path between the counted ones.
        self._frames = (max_depth + len(program.plans) + 1) * program.frames_per_plan()

    def decide(self) -> Decision:
        """Evaluate the top plan once against the world's current state."""
        self.cycle += 1
        self.sensor_cache.clear()
        self.depth = 0
        self.pending_sequences.clear()
        top = Frame(self._top, None, (), None)
        previous = make_room(self._frames)
        try:
            value = self._top.run(top)
        except RecursionError:
            # Only past stack._CEILING frames: a max_depth of thousands, or a chain of thousands of plans.
            raise self.error("plans nested too deeply for Python's stack; lower max_depth", top, None) from None
        finally:
            restore(previous)
        if self.pending_sequences:
            self._commit_sequences()
        return _make(Decision, (value, self.cycle))

    def step(self) -> Decision:
        """Decide, then have the world carry out the action (if any)."""
        decision = self.decide()
        if decision.action is not None:
            self.world.execute(decision.action)
        return decision

    def _commit_sequences(self) -> None:
        # Options rejected at a choice point have already removed their entries
        # (compiler._investigate): investigating an option must not advance it.
        for key, position in self.pending_sequences:
            self.sequences[key] = (position, self.cycle)
        self.pending_sequences.clear()

    def new_sequence(self, key: tuple, statement, frame: Frame) -> tuple[int, int]:
        """A sequence's first evaluation at this calling path: name its key, which is made of object
        ids, so that a checkpoint can hold its position; (position, last cycle evaluated)."""
        labels = [f"sequence@{statement.span.line}:{statement.span.column}"]
        while frame is not None:
            site = frame.site
            labels.append(frame.plan.name if site is None else f"{site.callee or 'statement'}@{site.span.line}:{site.span.column}")
            frame = frame.parent
        name = "<".join(labels)
        self.sequence_names[key] = name
        entry = self._restored_sequences.pop(name, None)
        if entry is None:
            return 0, -1
        self.sequences[key] = entry
        return entry

    def state(self) -> dict:
        """The cycle and the positions of the sequences evaluated in it, as JSON values (checkpoint.py).

        A position not evaluated in the last cycle restarts from the first step, so it is left out.
        """
        live = {name: list(entry) for name, entry in self._restored_sequences.items() if entry[1] == self.cycle}
        for key, entry in self.sequences.items():
            if entry[1] == self.cycle:
                live[self.sequence_names[key]] = list(entry)
        return {"cycle": self.cycle, "sequences": live}

    def restore(self, state: dict) -> None:
        """Continue from :meth:`state`: positions are matched by name as their sequences come round."""
        self.cycle = int(state["cycle"])
        self.sequences.clear()
        self.sequence_names.clear()
        self._restored_sequences = {str(name): (int(p), int(c)) for name, (p, c) in state["sequences"].items()}

    def error(self, message: str, frame: Frame, span) -> IcarusRuntimeError:
        """The runtime error for ``frame``, with the Icarus calling stack above it."""
        return runtime_error(message, frame, span)
