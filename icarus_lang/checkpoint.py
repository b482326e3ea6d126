"""Training checkpoints: the whole state of a training run, so that a resumed run is the run never stopped.

A checkpoint is a JSON file beside its model (``NAME.state.json`` for
``NAME.json``), written at every checkpoint and at the end of a run. It
holds what the run's future depends on: the world (every car, the road's
order, its random stream), the interpreter (its cycle, the positions of
``sequence`` statements), the learner (its random stream, traces,
normalisation statistics and their unmerged observations, the stack it
will update next, the cycle that drives its schedules) and the drive (the
reward pending, and the records of the last ``--window`` cycles, from
which a run trained on measures its later window).

Floats are written by ``repr`` and read back exactly; random states are
``random.Random.getstate()`` as lists and numpy's ``bit_generator.state``.
Nothing is pickled. A model loads without its checkpoint (``run``,
``show``); ``train --resume`` without one trains the model's values on in
a new run of the world.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import ConfigError
from .models import plan_hash, write_atomically

if TYPE_CHECKING:
    from .freeway.params import Freeway
    from .freeway.train import Training
    from .learning.settings import Sharsha
    from .rewards import RewardTable

FORMAT, VERSION = "icarus-training-state", 1


def state_path(model_path: str | Path) -> Path:
    """Where the checkpoint of the model at ``model_path`` is kept: ``NAME.state.json`` beside ``NAME.json``."""
    path = Path(model_path)
    stem = path.name[:-len(".json")] if path.name.endswith(".json") else path.name
    return path.with_name(f"{stem}.state.json")


def identity(plan_file: str | Path, reward: RewardTable, freeway: Freeway, learner: Sharsha, seed: int) -> dict:
    """What makes two training runs the same run: a checkpoint continues only the run it came from."""
    settings = {"plan_sha256": plan_hash(plan_file), "reward": dict(reward.weights), "seed": seed,
                "freeway": dataclasses.asdict(freeway), "learner": dataclasses.asdict(learner)}
    return json.loads(json.dumps(settings))  # as read back from a file: tuples become lists


def _flatten(value, prefix: str = "") -> dict:
    if isinstance(value, dict):
        flat = {}
        for key, item in value.items():
            flat.update(_flatten(item, f"{prefix}{key}."))
        return flat
    return {prefix.rstrip("."): value}


def differences(state: dict, current: dict) -> list[str]:
    """The settings in which this run differs from the checkpoint's, as ``name: this (checkpoint: that)``."""
    saved, now = _flatten(state["identity"]), _flatten(current)
    return [f"{name}: {now.get(name)!r} (checkpoint: {saved.get(name)!r})"
            for name in sorted(set(saved) | set(now)) if saved.get(name) != now.get(name)]


def capture(training: Training, current: dict) -> dict:
    """The whole state of ``training`` between two cycles; ``current`` is its :func:`identity`."""
    return {"format": FORMAT, "version": VERSION, "identity": current, "cycles": training.cycle,
            "planned": training.cycles, "window": training.requested_window, "world": training.world.state(),
            "interpreter": training.drive.interpreter.state(), "learner": training.learner.state(),
            "drive": training.drive.state()}


def save_state(training: Training, current: dict, path: str | Path) -> None:
    """Write the checkpoint atomically: a kill mid-write leaves the previous one."""
    write_atomically(path, json.dumps(capture(training, current), allow_nan=False, separators=(",", ":")))


def load_state(path: str | Path) -> dict | None:
    """Read a checkpoint; None if there is none at ``path``."""
    file, path = str(path), Path(path)
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ConfigError(file, "", f"not a training checkpoint (invalid JSON: {error})") from None
    except OSError as error:
        raise ConfigError(file, "", f"cannot be read: {error.strerror or error}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ConfigError(file, "format", f"expected \"{FORMAT}\": not an icarus training checkpoint")
    if data.get("version") != VERSION:
        raise ConfigError(file, "version", f"expected {VERSION}, found {data.get('version')!r}")
    for key, kind in (("identity", dict), ("cycles", int), ("world", dict), ("interpreter", dict),
                      ("learner", dict), ("drive", dict)):
        if not isinstance(data.get(key), kind):
            raise ConfigError(file, key, f"expected {'a table' if kind is dict else 'an integer'}")
    if data.get("window") is not None and not isinstance(data["window"], int):
        raise ConfigError(file, "window", "expected an integer or null")
    data["file"] = file
    return data


def learner_settings(state: dict) -> Sharsha:
    """The learner settings of the run that wrote the checkpoint."""
    from .config import build
    from .learning.settings import Sharsha

    return build(Sharsha, state["identity"].get("learner", {}), state["file"], "identity.learner.")


def first_recorded(state: dict) -> int:
    """The first cycle whose behaviour the checkpoint kept (its own cycle if none): a window resumed
    may not start earlier, unless it starts after the checkpoint."""
    try:
        return state["cycles"] - len(state["drive"]["history"]["actions"])
    except (KeyError, TypeError) as error:
        raise ConfigError(state.get("file", "checkpoint"), "drive.history", f"malformed: {error!r}") from None


def restore(training: Training, state: dict) -> None:
    """Put a freshly built ``training`` (same identity) into the state of the checkpoint."""
    file = state.get("file", "checkpoint")
    for part, holder in (("world", training.world), ("interpreter", training.drive.interpreter),
                         ("learner", training.learner), ("drive", training.drive)):
        try:
            holder.restore(state[part])
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as error:
            raise ConfigError(file, part, f"malformed training checkpoint: {error}") from None
