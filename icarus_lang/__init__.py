"""icarus-lang: the Icarus plan language and the SHARSHA learner, for programming agents by reward.

The pipeline, one module each::

    text --parser--> nodes --check--> CheckedProgram --compiler/interpreter--> Decision per cycle

Typical embedding::

    world = World()            # register sensors, facts and actions
    program = load("thermostat.icarus", world.vocabulary)
    interpreter = Interpreter(program, world)
    decision = interpreter.step()   # decision.action, decision.stack

Learning in it (the world also declares reward features)::

    agent = Agent("thermostat.icarus", world, reward={"comfort": 1.0})
    agent.train(5_000)
    agent.greedy().run(1_000)       # evaluation: learned choices, nothing learned
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from .agent import Agent, Step, Summary
from .check import CheckedProgram, check
from .choice import Candidate, ChoicePoint, Chooser, FirstChooser, OptionSite
from .errors import (
    ConfigError,
    Diagnostic,
    IcarusCheckError,
    IcarusError,
    IcarusRuntimeError,
    IcarusSyntaxError,
    WorldError,
)
from .interpreter import UNBOUND, Action, Decision, Frame, Interpreter
from .learning import SharshaSettings
from .parser import parse, parse_file
from .rewards import RewardTable
from .world import Vocabulary, World

try:
    __version__ = version("icarus-lang")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"


def loads(source: str, vocabulary: Vocabulary | None = None, file: str = "<string>",
          top: str | None = None) -> CheckedProgram:
    """Parse and check Icarus source text; raises IcarusSyntaxError or IcarusCheckError."""
    return check(parse(source, file), vocabulary, top)


def load(path: str | Path, vocabulary: Vocabulary | None = None, top: str | None = None) -> CheckedProgram:
    """Parse and check a ``.icarus`` file against a world's vocabulary."""
    return check(parse_file(path), vocabulary, top)


__all__ = [
    "Action", "Agent", "Candidate", "CheckedProgram", "ChoicePoint", "Chooser", "ConfigError", "Decision", "Diagnostic",
    "FirstChooser", "Frame", "IcarusCheckError", "IcarusError", "IcarusRuntimeError", "IcarusSyntaxError",
    "Interpreter", "OptionSite", "RewardTable", "SharshaSettings", "Step", "Summary", "UNBOUND", "Vocabulary",
    "World", "WorldError", "check", "load", "loads", "parse", "parse_file",
]
