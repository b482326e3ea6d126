"""The world interface: the sensors, facts and primitive actions a program may call.

A :class:`Vocabulary` declares names and arities, which is all the checker
needs; a :class:`World` also holds the Python functions behind them, which is
what the interpreter needs. A program registers its own with decorators::

    world = World()

    @world.sensor()
    def temperature():
        return room.temperature

    @world.action()
    def heat():
        room.heater = True
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from .config import read_toml
from .errors import ConfigError

Returns = Literal["number", "boolean", "object", "string", "any"]
RETURNS: tuple[str, ...] = ("number", "boolean", "object", "string", "any")


@dataclass(frozen=True, slots=True)
class SensorSpec:
    """A sensor: a function of the world's state, computed at most once per cycle."""

    name: str
    arities: tuple[int, ...]
    returns: Returns = "number"
    doc: str = ""


@dataclass(frozen=True, slots=True)
class ActionSpec:
    """A primitive action: calling it in a plan yields an Action for the world."""

    name: str
    arities: tuple[int, ...]
    doc: str = ""


@dataclass(frozen=True, slots=True)
class FactSpec:
    """A fact relation: tuples the world supplies each cycle, matched by unification."""

    name: str
    arity: int
    doc: str = ""


@dataclass
class Vocabulary:
    """The names a world provides, for checking a program against it."""

    sensors: dict[str, SensorSpec] = field(default_factory=dict)
    actions: dict[str, ActionSpec] = field(default_factory=dict)
    facts: dict[str, FactSpec] = field(default_factory=dict)

    def names(self) -> set[str]:
        return set(self.sensors) | set(self.actions) | set(self.facts)

    def add(self, spec: SensorSpec | ActionSpec | FactSpec) -> None:
        if spec.name in self.names():
            raise ValueError(f"{spec.name!r} is declared twice in this vocabulary")
        table = {SensorSpec: self.sensors, ActionSpec: self.actions, FactSpec: self.facts}[type(spec)]
        table[spec.name] = spec


def _arities(arity: int | Iterable[int]) -> tuple[int, ...]:
    return (arity,) if isinstance(arity, int) else tuple(sorted(set(arity)))


class World:
    """Sensors, facts and actions backed by Python functions.

    Sensor functions take the call's argument values and return a value or
    None (missing: ``bind`` of None is False). Fact functions return an
    iterable of tuples, one per fact. Action functions are called by
    :meth:`execute` with the Action's argument values.
    """

    def __init__(self) -> None:
        self.vocabulary = Vocabulary()
        self.sensor_functions: dict[str, Callable] = {}
        self.fact_functions: dict[str, Callable[[], Iterable[tuple]]] = {}
        self.action_functions: dict[str, Callable] = {}

    def add_sensor(self, name: str, function: Callable, arity: int | Iterable[int] = 0,
                   returns: Returns = "number", doc: str = "") -> None:
        if returns not in RETURNS:
            raise ValueError(f"sensor {name!r}: returns must be one of {', '.join(RETURNS)}")
        self.vocabulary.add(SensorSpec(name, _arities(arity), returns, doc))
        self.sensor_functions[name] = function

    def add_action(self, name: str, function: Callable | None = None,
                   arity: int | Iterable[int] = 0, doc: str = "") -> None:
        self.vocabulary.add(ActionSpec(name, _arities(arity), doc))
        self.action_functions[name] = function or (lambda *args: None)

    def add_facts(self, name: str, function: Callable[[], Iterable[tuple]], arity: int, doc: str = "") -> None:
        self.vocabulary.add(FactSpec(name, arity, doc))
        self.fact_functions[name] = function

    def sensor(self, name: str | None = None, *, arity: int | Iterable[int] = 0,
               returns: Returns = "number"):
        """Decorator: register a sensor; the name defaults to the function's, ``_`` as ``-``."""
        def register(function):
            self.add_sensor(name or _icarus_name(function), function, arity, returns, function.__doc__ or "")
            return function
        return register

    def action(self, name: str | None = None, *, arity: int | Iterable[int] = 0):
        """Decorator: register a primitive action."""
        def register(function):
            self.add_action(name or _icarus_name(function), function, arity, function.__doc__ or "")
            return function
        return register

    def facts(self, name: str | None = None, *, arity: int):
        """Decorator: register a fact relation whose function returns the current tuples."""
        def register(function):
            self.add_facts(name or _icarus_name(function), function, arity, function.__doc__ or "")
            return function
        return register

    def execute(self, action) -> None:
        """Carry out a primitive action chosen by the interpreter."""
        self.action_functions[action.name](*action.args)


def _icarus_name(function: Callable) -> str:
    return function.__name__.replace("_", "-")


def load_vocabulary(path: str | Path) -> Vocabulary:
    """A vocabulary declared in TOML, for checking plans before the world exists::

        [sensors]
        temperature = { arity = 0, returns = "number" }
        [actions]
        heat = {}
        [facts]
        adjacent = { arity = 2 }
    """
    path = Path(path)
    data = read_toml(path)  # bad TOML, too deep, a 4,301-digit integer, unreadable: a ConfigError naming the file
    vocabulary = Vocabulary()
    for section in data:
        if section not in ("sensors", "actions", "facts"):
            raise ConfigError(str(path), section, "unknown table; expected [sensors], [actions] or [facts]")
    for section, entries in data.items():
        if not isinstance(entries, dict):
            raise ConfigError(str(path), section, "expected a table of names")
        for name, spec in entries.items():
            key = f"{section}.{name}"
            if not isinstance(spec, dict):
                raise ConfigError(str(path), key, "expected a table such as { arity = 0 }")
            allowed = {"sensors": {"arity", "returns", "doc"}, "actions": {"arity", "doc"},
                       "facts": {"arity", "doc"}}[section]
            for field_name in spec:
                if field_name not in allowed:
                    raise ConfigError(str(path), f"{key}.{field_name}", f"unknown field; expected {', '.join(sorted(allowed))}")
            arity = spec.get("arity", 0)
            arities = arity if isinstance(arity, list) else [arity]
            if not arities or not all(isinstance(a, int) and not isinstance(a, bool) and a >= 0 for a in arities):
                raise ConfigError(str(path), f"{key}.arity", "expected a non-negative integer or a list of them")
            returns = spec.get("returns", "number")
            if returns not in RETURNS:
                raise ConfigError(str(path), f"{key}.returns", f"expected one of {', '.join(RETURNS)}")
            doc = str(spec.get("doc", ""))
            try:
                if section == "sensors":
                    vocabulary.add(SensorSpec(name, _arities(arities), returns, doc))
                elif section == "actions":
                    vocabulary.add(ActionSpec(name, _arities(arities), doc))
                else:
                    if len(arities) != 1:
                        raise ConfigError(str(path), f"{key}.arity", "a fact relation has exactly one arity")
                    vocabulary.add(FactSpec(name, arities[0], doc))
            except ValueError as error:
                raise ConfigError(str(path), key, str(error)) from None
    return vocabulary
