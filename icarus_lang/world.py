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

    @world.feature()
    def comfort():  # its docstring, if any, describes it to reward tables
        return -abs(room.temperature - 20)

A sensor's or action's arity (how many arguments a plan passes) is taken
from its function's parameters unless declared. Reward features are what
reward tables weight (``rewards.py``). A generic training loop
(``agent.py``) drives the lifecycle each cycle: :meth:`World.execute` the
action, :meth:`World.advance` one cycle, then :meth:`World.episode_over`
and, if over, :meth:`World.reset`.
"""

from __future__ import annotations

import inspect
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
    source: str = field(default="", compare=False)  #: where the arity came from, for the checker's hint


@dataclass(frozen=True, slots=True)
class ActionSpec:
    """A primitive action: calling it in a plan yields an Action for the world."""

    name: str
    arities: tuple[int, ...]
    doc: str = ""
    source: str = field(default="", compare=False)  #: where the arity came from, for the checker's hint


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


def signature_arities(function: Callable, what: str) -> tuple[tuple[int, ...], str]:
    """The argument counts ``function`` accepts, from its signature, and where that was read (for hints).

    Required positional parameters give the least count, those with defaults the
    range above it. ``*args``, a required keyword-only parameter or a function
    without a signature (some built-ins) cannot say: ``arity=`` must.
    """
    described = describe_function(function)
    try:
        parameters = inspect.signature(function).parameters.values()
    except (TypeError, ValueError):
        raise TypeError(f"{what}: the signature of {described} cannot be read; declare arity= "
                        "(how many arguments a plan passes it)") from None
    required = optional = 0
    for parameter in parameters:
        if parameter.kind is parameter.VAR_POSITIONAL:
            raise TypeError(f"{what}: {described} takes *{parameter.name}, so its arity is not fixed; "
                            "declare arity= (a number, or the numbers of arguments a plan may pass)")
        if parameter.kind is parameter.KEYWORD_ONLY and parameter.default is parameter.empty:
            raise TypeError(f"{what}: {described} has a required keyword-only parameter {parameter.name}, "
                            "which a plan cannot pass; give it a default")
        if parameter.kind in (parameter.POSITIONAL_ONLY, parameter.POSITIONAL_OR_KEYWORD):
            if parameter.default is parameter.empty:
                required += 1
            else:
                optional += 1
    return tuple(range(required, required + optional + 1)), f"the Python function {described}"


def describe_function(function: Callable) -> str:
    """``temperature()`` at thermostat.py:12, or as near as the function lets us say."""
    name = getattr(function, "__qualname__", None) or getattr(function, "__name__", None) or repr(function)
    code = getattr(inspect.unwrap(function), "__code__", None)
    where = f" at {Path(code.co_filename).name}:{code.co_firstlineno}" if code is not None else ""
    return f"{name}(){where}"


def _declared(function: Callable | None, arity, what: str) -> tuple[tuple[int, ...], str]:
    if arity is not None:
        return _arities(arity), "declared with arity= when the world registered it"
    if function is None:
        return (0,), ""
    return signature_arities(function, what)


class World:
    """Sensors, facts, actions and reward features backed by Python functions.

    Sensor functions take the call's argument values and return a value or
    None (missing: ``bind`` of None is False). Fact functions return an
    iterable of tuples, one per fact. Action functions are called by
    :meth:`execute` with the Action's argument values. Feature functions
    take nothing and return a number: the reward tables' terms.

    The lifecycle methods (:meth:`advance`, :meth:`episode_over`,
    :meth:`reset`, :meth:`feature_values`) may be overridden by a subclass
    or assigned on an instance (``world.episode_over = lambda: ...``).
    """

    def __init__(self) -> None:
        self.vocabulary = Vocabulary()
        self.sensor_functions: dict[str, Callable] = {}
        self.fact_functions: dict[str, Callable[[], Iterable[tuple]]] = {}
        self.action_functions: dict[str, Callable] = {}
        self.feature_functions: dict[str, Callable[[], float]] = {}
        self.reward_features: dict[str, str] = {}  # name -> doc: what reward tables are checked against
        self.conditions: set[str] = set()  # features of the state the agent is in, not events of its last action

    def add_sensor(self, name: str, function: Callable, arity: int | Iterable[int] | None = None,
                   returns: Returns = "number", doc: str = "") -> None:
        """``arity`` (a count or the counts allowed) defaults to what the function's signature accepts."""
        if returns not in RETURNS:
            raise ValueError(f"sensor {name!r}: returns must be one of {', '.join(RETURNS)}")
        arities, source = _declared(function, arity, f"sensor {name!r}")
        self.vocabulary.add(SensorSpec(name, arities, returns, doc, source))
        self.sensor_functions[name] = function

    def add_action(self, name: str, function: Callable | None = None,
                   arity: int | Iterable[int] | None = None, doc: str = "") -> None:
        """An action without a function does nothing when executed; its arity defaults to 0."""
        arities, source = _declared(function, arity, f"action {name!r}")
        self.vocabulary.add(ActionSpec(name, arities, doc, source))
        self.action_functions[name] = function or (lambda *args: None)

    def add_facts(self, name: str, function: Callable[[], Iterable[tuple]], arity: int, doc: str = "") -> None:
        self.vocabulary.add(FactSpec(name, arity, doc))
        self.fact_functions[name] = function

    def add_feature(self, name: str, function: Callable[[], float], doc: str = "", condition: bool = False) -> None:
        """A reward feature: ``function()`` is its value in the current state (after :meth:`advance`).

        ``condition``: it describes the state the agent is in, which lasts from cycle to cycle, rather
        than an event of its last action; with the learner's ``state_features`` value functions see it.
        """
        if name in self.reward_features:
            raise ValueError(f"reward feature {name!r} is declared twice")
        self.feature_functions[name] = function
        self.reward_features[name] = doc
        if condition:
            self.conditions.add(name)

    def sensor(self, name: str | None = None, *, arity: int | Iterable[int] | None = None,
               returns: Returns = "number"):
        """Decorator: register a sensor; the name defaults to the function's, ``_`` as ``-``."""
        def register(function):
            self.add_sensor(name or _icarus_name(function), function, arity, returns, function.__doc__ or "")
            return function
        return register

    def action(self, name: str | None = None, *, arity: int | Iterable[int] | None = None):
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

    def feature(self, name: str | None = None, *, condition: bool = False):
        """Decorator: register a reward feature; its docstring is its description."""
        def register(function):
            self.add_feature(name or _icarus_name(function), function, (function.__doc__ or "").strip(), condition)
            return function
        return register

    # -- the lifecycle a training loop drives ------------------------------------------

    def execute(self, action) -> None:
        """Carry out a primitive action chosen by the interpreter; None (no action this cycle) does nothing."""
        if action is not None:
            self.action_functions[action.name](*action.args)

    def advance(self) -> None:
        """Move the world on one cycle, after the action is executed. By default nothing: time moves
        inside the action functions."""

    def feature_values(self) -> dict[str, float]:
        """Every reward feature's value in the current state."""
        return {name: float(function()) for name, function in self.feature_functions.items()}

    def episode_over(self) -> bool:
        """Whether the cycle just advanced ended an episode. By default never: one endless episode."""
        return False

    def time_ran_out(self) -> bool:
        """Whether the episode just over was cut short by a time limit, its last state one that would have
        gone on (Gymnasium's ``truncated``), rather than ended (``terminated``). By default no."""
        return False

    def reset(self) -> None:
        """Start a new episode (after :meth:`episode_over`). By default nothing."""


def keeps_state(holder) -> bool:
    """Whether ``holder`` (a world, or its tally) defines ``state()`` and ``restore(state)``, so that a training run
    in the world can be continued exactly from a checkpoint (docs/worlds.md, "Checkpoints")."""
    return callable(getattr(holder, "state", None)) and callable(getattr(holder, "restore", None))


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
