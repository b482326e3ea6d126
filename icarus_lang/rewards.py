"""Reward weight tables: an agent defined by weights over a world's named reward features.

A table is a TOML file::

    name = "safe driver"
    description = "wants to avoid collisions"
    [weights]
    tti-ahead = 1.0
    tti-behind = 1.0

The reward of a cycle is the sum of weight times feature value; features
not in the table weigh 0. Every name is checked against the world's
feature registry when the file is loaded.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path

from .config import is_finite_number, read_toml, shown
from .errors import ConfigError
from .sequential import total


@dataclass(frozen=True)
class RewardTable:
    """A named weighting of reward features."""

    name: str
    description: str
    weights: dict[str, float]
    file: str = ""

    def reward(self, features: dict[str, float]) -> float:
        return total(w * features[name] for name, w in self.weights.items())

    def to_json(self) -> dict:
        return {"name": self.name, "description": self.description, "weights": dict(self.weights)}


def load_reward(path: str | Path, features: dict[str, str]) -> RewardTable:
    """Read and check a reward table against ``features`` (name -> description)."""
    path = Path(path)
    file = str(path)
    data = read_toml(path)
    valid = ", ".join(sorted(features))
    for key in data:
        if key not in ("name", "description", "weights"):
            raise ConfigError(file, key, "unknown key; expected name, description and a [weights] table")
    if "weights" not in data:
        raise ConfigError(file, "weights", f"missing: add a [weights] table over the features {valid}")
    checked = check_weights(data["weights"], features, file)
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            raise ConfigError(file, key, "expected a string")
    return RewardTable(str(data.get("name", path.stem)), str(data.get("description", "")), checked, file)


def check_weights(weights, features: dict[str, str], file: str = "reward", key: str = "weights") -> dict[str, float]:
    """``weights`` (feature name -> number) checked against a world's ``features`` (name -> description)."""
    valid = ", ".join(sorted(features)) or "(none: the world declares no reward features)"
    if not isinstance(weights, dict):
        raise ConfigError(file, key, "expected a table of feature = weight")
    checked = {}
    for name, weight in weights.items():
        bad_value = "" if is_finite_number(weight) else f"expected a finite number, not {shown(weight)}"
        if name not in features:
            close = _close_feature(name, features)
            hint = f"; did you mean {close}?" if close else ""
            also = f" (and its value: {bad_value})" if bad_value else ""
            raise ConfigError(file, f"{key}.{name}", f"unknown reward feature; the features are {valid}{hint}{also}")
        if bad_value:
            raise ConfigError(file, f"{key}.{name}", bad_value)
        checked[name] = float(weight)
    if not checked:
        raise ConfigError(file, key, f"the table is empty; weight some of the features {valid}")
    return checked


def reward_table(weights, features: dict[str, str], name: str = "reward", description: str = "",
                 file: str = "reward", key: str = "weights") -> RewardTable:
    """A reward table from a dict of weights (``{"comfort": 1.0}``), checked against a world's features;
    a RewardTable is checked and returned as it is. ``file`` names the weights' origin in errors, ``key``
    where in it they are."""
    if isinstance(weights, RewardTable):
        check_weights(weights.weights, features, weights.file or weights.name)
        return weights
    return RewardTable(name, description, check_weights(dict(weights), features, file, key),
                       file if file != "reward" else "")


def _close_feature(name: str, features) -> str | None:
    """The feature a misspelt key probably meant: ``nearby_cars`` is ``nearby-cars``."""
    spelt = name.replace("_", "-").lower()
    if spelt in features:
        return spelt
    close = difflib.get_close_matches(spelt, sorted(features), n=1)
    return close[0] if close else None
