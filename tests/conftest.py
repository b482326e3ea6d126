"""Shared helpers: a world built from plain values, a one-call runner, a benchmark script as a module, and a
choice point without a program, for testing choosers."""

from __future__ import annotations

import importlib
import signal
import sys
from pathlib import Path

import pytest

import icarus_lang

# A test run started in the background of a non-interactive shell (nohup, `&`) inherits SIGINT ignored, and so
# would every icarus it starts: a test pressing Ctrl-C on one would wait for ever. Handled here, the children
# start with the default again (an ignored signal survives exec, a handler does not).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def make_world(sensors: dict | None = None, actions=(), facts: dict | None = None) -> icarus_lang.World:
    """A world whose sensors return fixed values (callables are called each time)."""
    world = icarus_lang.World()
    for name, value in (sensors or {}).items():
        function = value if callable(value) else (lambda value=value: value)
        returns = "boolean" if isinstance(value, bool) else "number" if isinstance(value, (int, float)) else "any"
        world.add_sensor(name, function, arity=(0, 1, 2), returns=returns)
    for name in actions:
        world.add_action(name, arity=(0, 1, 2, 3))
    for name, rows in (facts or {}).items():
        world.add_facts(name, lambda rows=rows: rows, arity=len(rows[0]) if rows else 0)
    return world


def run_cycles(source: str, world: icarus_lang.World, cycles: int = 1, chooser=None) -> list:
    program = icarus_lang.loads(source, world.vocabulary, file="test.icarus")
    interpreter = icarus_lang.Interpreter(program, world, chooser)
    return [interpreter.decide().value for _ in range(cycles)]


def check_errors(source: str, vocabulary, top: str | None = None) -> list[tuple[int, int, str]]:
    """The (line, column, message) of each error the checker reports for ``source`` (it must report some)."""
    with pytest.raises(icarus_lang.IcarusCheckError) as raised:
        icarus_lang.loads(source, vocabulary, file="c.icarus", top=top)
    return [(d.span.line, d.span.column, d.message) for d in raised.value.diagnostics if d.severity == "error"]


@pytest.fixture
def world_of():
    return make_world


def benchmark(name: str):
    """``benchmarks/NAME.py``, imported as the module its fellow benchmarks import it as (the folder is not a
    package, and each benchmark puts it on ``sys.path``): one module, held in ``sys.modules``, as dataclasses and
    pickling in worker processes need."""
    folder = str(Path(__file__).resolve().parent.parent / "benchmarks")
    if folder not in sys.path:
        sys.path.insert(0, folder)
    return importlib.import_module(name)


class FakePoint:
    """A choice point as the choosers see it: its plan's name and one site per option."""

    def __init__(self, plan: str, options: int):
        self.plan, self.options = plan, tuple(FakeSite(self, i) for i in range(options))


class FakeSite:
    def __init__(self, point: FakePoint, index: int):
        self.point, self.index = point, index


def offered(point: FakePoint, indices) -> list:
    """The candidates of ``point``'s options at ``indices``, in that order, without frames."""
    from icarus_lang.choice import Candidate

    return [Candidate(point.options[i], ()) for i in indices]
