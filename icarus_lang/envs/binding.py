"""Binding files: the Icarus names of a Gymnasium environment's observation, actions and rewards.

A binding is TOML (``bindings/cartpole.toml`` is an example)::

    env = "CartPole-v1"                    # the env it was written for (optional)
    default-action = "push-left"           # taken on a cycle whose plan returns no action (optional)

    [sensors]                              # a sensor per name: an expression over the observation
    pole-angle = "obs[2]"
    lean = { value = "obs[2] + 0.5 * obs[3]", doc = "the angle in about half a second (rad)" }

    [actions]                              # a primitive action per name: the env's discrete action
    push-left = 0
    push-right = 1

    [features]                             # reward features beside "reward", the env's own (optional)
    failure = "terminated"

    [reward]                               # the reward to train by, without --reward (optional;
    failure = -1.0                         # default: reward = 1, the env's own)

Expressions are those of ``expressions.py``; a reward feature may also use
``reward``, ``terminated`` and ``truncated`` (1 or 0) of the step. Every
problem is a ConfigError naming the file and the key.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..config import is_finite_number, read_toml, shown
from ..errors import ConfigError
from .expressions import Expression

SENSOR_NAMES = ("obs",)
FEATURE_NAMES = ("obs", "reward", "terminated", "truncated")
ICARUS_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(-[A-Za-z_][A-Za-z0-9_]*)*")  # grammar/icarus.lark's NAME
ENV_REWARD = "reward"  # the feature that is the env's own reward
_KEYS = ("env", "default-action", "sensors", "actions", "features", "reward")


@dataclass(frozen=True)
class Quantity:
    """A sensor or a reward feature of a binding."""

    name: str  #: its Icarus name
    expression: Expression  #: computes it from the step's scope
    doc: str  #: what it is, for listings


@dataclass(frozen=True)
class Binding:
    """A binding file, read and checked on its own (``check_spaces`` checks it against an env)."""

    file: str  #: where it was read from
    env: str | None  #: the Gymnasium id it was written for, if it says
    sensors: tuple[Quantity, ...]  #: sensors, in the file's order
    actions: dict[str, int]  #: action name -> the env's discrete action
    features: tuple[Quantity, ...] = ()  #: reward features besides ``reward``
    default_action: str | None = None  #: the action of a cycle without one
    reward: dict[str, float] | None = None  #: the weights to train by when none are given; None: the env's reward

    @property
    def feature_docs(self) -> dict[str, str]:
        """The reward features, ``reward`` first, with what each is."""
        return {ENV_REWARD: "the env's reward for the step"} | {q.name: q.doc for q in self.features}

    @property
    def default_reward(self) -> dict[str, float]:
        """The weights to train by without a reward table: the [reward] table, or the env's own reward."""
        return dict(self.reward) if self.reward is not None else {ENV_REWARD: 1.0}

    def check_spaces(self, observation_space, action_space) -> None:
        """Raise a ConfigError if the env cannot carry this binding: actions outside its Discrete
        action space, or components its observation does not have."""
        from gymnasium import spaces

        if not isinstance(action_space, spaces.Discrete):
            raise ConfigError(self.file, "actions", f"the env's actions are {action_space}, not Discrete: "
                                                    "a binding names discrete actions only")
        for name, value in self.actions.items():
            if not action_space.contains(value):
                first = int(action_space.start)
                raise ConfigError(self.file, f"actions.{name}", f"{value} is not an action of the env: its actions "
                                                                f"are {first}-{first + int(action_space.n) - 1}")
        if isinstance(observation_space, spaces.Box):
            size = int(observation_space.low.size)
        elif isinstance(observation_space, spaces.Discrete):
            size = 0  # obs is the number itself
        else:
            raise ConfigError(self.file, "sensors", f"the env's observations are {observation_space}: a binding "
                                                    "reads a Box (obs[i]) or a Discrete observation (obs)")
        for quantity in (*self.sensors, *self.features):
            for i in quantity.expression.indices:
                if i >= size:
                    where = "sensors" if quantity in self.sensors else "features"
                    has = f"components 0-{size - 1}" if size else "one number, obs, not obs[i]"
                    raise ConfigError(self.file, f"{where}.{quantity.name}", f"obs[{i}]: the env's observation has {has}")


def load_binding(path: str | Path) -> Binding:
    """Read and check a binding file (its expressions compiled, its names valid Icarus names)."""
    file = str(path)
    data = read_toml(path)
    for key in data:
        if key not in _KEYS:
            raise ConfigError(file, key, f"unknown key; expected {', '.join(_KEYS)}")
    env = data.get("env")
    if env is not None and not isinstance(env, str):
        raise ConfigError(file, "env", f"expected a Gymnasium id such as \"CartPole-v1\", not {shown(env)}")
    sensors = _quantities(file, data, "sensors", SENSOR_NAMES, required=True)
    features = _quantities(file, data, "features", FEATURE_NAMES, required=False)
    if any(q.name == ENV_REWARD for q in features):
        raise ConfigError(file, f"features.{ENV_REWARD}", "is the env's own reward already; name yours otherwise")
    actions = data.get("actions")
    if not isinstance(actions, dict) or not actions:
        raise ConfigError(file, "actions", "missing or empty: add an [actions] table of name = the env's action")
    for name, value in actions.items():
        _check_name(file, f"actions.{name}", name)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(file, f"actions.{name}", f"expected the env's action, a whole number, not {shown(value)}")
    taken = {q.name for q in sensors}
    for name in actions:
        if name in taken:
            raise ConfigError(file, f"actions.{name}", "is a sensor's name too: a name means one thing")
    default = data.get("default-action")
    if default is not None and default not in actions:
        raise ConfigError(file, "default-action", f"expected one of the actions {', '.join(actions)}, not {shown(default)}")
    reward = data.get("reward")
    if reward is not None:
        reward = _weights(file, reward, {ENV_REWARD, *(q.name for q in features)})
    return Binding(file, env, sensors, dict(actions), features, default, reward)


def _weights(file: str, table, names: set[str]) -> dict[str, float]:
    if not isinstance(table, dict) or not table:
        raise ConfigError(file, "reward", "expected a table of feature = weight, such as reward = 1.0")
    for name, weight in table.items():
        if name not in names:
            raise ConfigError(file, f"reward.{name}", f"unknown reward feature; the features are {', '.join(sorted(names))}")
        if not is_finite_number(weight):
            raise ConfigError(file, f"reward.{name}", f"expected a finite number, not {shown(weight)}")
    return {name: float(weight) for name, weight in table.items()}


def _quantities(file: str, data: dict, table: str, names: tuple[str, ...], required: bool) -> tuple[Quantity, ...]:
    entries = data.get(table)
    if entries is None and not required:
        return ()
    if not isinstance(entries, dict) or (required and not entries):
        raise ConfigError(file, table, f"missing or empty: add a [{table}] table of name = \"expression over obs\"")
    quantities = []
    for name, spec in entries.items():
        key = f"{table}.{name}"
        _check_name(file, key, name)
        doc = ""
        if isinstance(spec, dict):
            for part in spec:
                if part not in ("value", "doc"):
                    raise ConfigError(file, f"{key}.{part}", "unknown field; expected value and doc")
            doc, spec = spec.get("doc", ""), spec.get("value")
            if not isinstance(doc, str):
                raise ConfigError(file, f"{key}.doc", f"expected a string, not {shown(doc)}")
        if not isinstance(spec, str):
            raise ConfigError(file, key, f"expected an expression in quotes, such as \"obs[0]\", not {shown(spec)}")
        try:
            expression = Expression(spec, names)
        except ValueError as error:
            raise ConfigError(file, key, str(error)) from None
        quantities.append(Quantity(name, expression, doc or spec))
    return tuple(quantities)


def _check_name(file: str, key: str, name: str) -> None:
    """A name a plan can call: grammar/icarus.lark's NAME."""
    if not ICARUS_NAME.fullmatch(name) or name in ("true", "false"):
        raise ConfigError(file, key, "not a name a plan can call: letters, digits and _, in parts joined by "
                                     "single hyphens, each starting with a letter, as pole-angle")
