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

import glob
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .config import as_json, build_checked
from .errors import ConfigError
from .models import Model, beside, file_sha256, load_model, read_versioned_json, write_atomically

if TYPE_CHECKING:
    from .freeway.params import FreewaySettings
    from .learning.settings import SharshaSettings
    from .rewards import RewardTable

FORMAT, VERSION = "icarus-training-state", 2
# Version 1 holds the learner's value functions under the keys of icarus-model version 1 (by line and
# column): a run cannot continue from one exactly, and resuming trains the model's values on instead.
OLD_VERSIONS = (1,)


def state_path(model_path: str | Path) -> Path:
    """Where the checkpoint of the model at ``model_path`` is kept: ``NAME.state.json`` beside ``NAME.json``."""
    return beside(model_path, ".state.json")


def remove_leftovers(model_path: str | Path) -> None:
    """Delete the temporary files a run killed mid-write left beside its model, checkpoint and diagnostics.

    Only one run trains into a model at a time, so any there are belong to a writer that is gone.
    """
    from .models import diagnostics_paths

    path = Path(model_path)
    for target in (path, state_path(path), *diagnostics_paths(path).values()):
        for leftover in path.parent.glob(f".{glob.escape(target.name)}.*.tmp"):
            leftover.unlink(missing_ok=True)


def identity(plan_file: str | Path, reward: RewardTable, freeway: FreewaySettings, learner: SharshaSettings,
             seed: int) -> dict:
    """What makes two training runs the same run: a checkpoint continues only the run it came from."""
    return {"plan_sha256": file_sha256(plan_file), "reward": dict(reward.weights), "seed": seed,
            "freeway": as_json(freeway), "learner": as_json(learner)}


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


def capture(training, current: dict) -> dict:
    """The checkpoint of a ``freeway.train.Training`` between two cycles; ``current`` is its :func:`identity`."""
    return {"format": FORMAT, "version": VERSION, "identity": current, **training.state()}


def save_state(training, current: dict, path: str | Path) -> None:
    """Write the checkpoint atomically: a kill mid-write leaves the previous one."""
    write_atomically(path, json.dumps(capture(training, current), allow_nan=False, separators=(",", ":")))


def load_state(path: str | Path) -> dict | None:
    """Read a checkpoint; None if there is none at ``path``, ``{"file": path, "old": True}`` if it is of an
    older version (OLD_VERSIONS), which no run continues."""
    file, path = str(path), Path(path)
    if not path.exists():
        return None
    data = read_versioned_json(path, "training checkpoint", FORMAT, (*OLD_VERSIONS, VERSION))
    if data["version"] in OLD_VERSIONS:
        return {"file": file, "old": True}
    for key, kind in (("identity", dict), ("cycles", int), ("world", dict), ("interpreter", dict),
                      ("learner", dict), ("drive", dict)):
        if not isinstance(data.get(key), kind):
            raise ConfigError(file, key, f"expected {'a table' if kind is dict else 'an integer'}")
    if data.get("window") is not None and not isinstance(data["window"], int):
        raise ConfigError(file, "window", "expected an integer or null")
    data["file"] = file
    return data


@dataclass
class Resume:
    """What ``icarus train --resume MODEL`` continues."""

    model: Model | None  #: the model; None if only its checkpoint was written before the run was killed
    state: dict | None  #: the checkpoint the run continues exactly; None: the model's values train on in a new world
    warning: str | None = None  #: why the run is not continued exactly, for the user


def read_resume(model_file: str | Path, plan_file: str | Path) -> Resume:
    """The model at ``model_file`` (trained on ``plan_file``) and the checkpoint beside it; one may be missing."""
    path = state_path(model_file)
    model = load_model(model_file, plan_file) if Path(model_file).exists() else None
    state = load_state(path)
    if model is None and state is None:
        raise ConfigError(str(model_file), "", f"no such model, nor a checkpoint {path} beside it")
    if state is None:
        return Resume(model, None, f"no checkpoint {path} beside the model: its values train on in a new run "
                                   "of the world, not as one uninterrupted run")
    if state.get("old"):
        if model is None:
            raise ConfigError(str(path), "version", "a checkpoint of an older icarus, and no model beside it")
        return Resume(model, None, f"the checkpoint {path} is of an older icarus (version 1): the model's values "
                                   "train on in a new run of the world, not as one uninterrupted run")
    return Resume(model, state)


def resumed_learner(resume: Resume) -> SharshaSettings:
    """The learner settings to resume with (before a --config file's)."""
    if resume.model is not None:
        return resume.model.learner
    from .learning.settings import SharshaSettings

    return build_checked(SharshaSettings, resume.state["identity"].get("learner", {}), resume.state["file"],
                         "identity.learner.")


def resumed_freeway(resume: Resume, model_file: str | Path) -> FreewaySettings | None:
    """The freeway settings the resumed run was trained in: its model's, else its checkpoint's; None if neither
    records them."""
    from .settings import recorded_freeway

    if resume.model is not None:
        return recorded_freeway(resume.model.world.get("freeway"), str(model_file), "world.freeway.")
    return recorded_freeway(resume.state["identity"].get("freeway"), resume.state["file"], "identity.freeway.")


def resumed_seed(resume: Resume) -> int:
    """The seed of the resumed run: its model's, else its checkpoint's."""
    if resume.model is not None:
        return resume.model.seed
    seed = resume.state["identity"].get("seed", 0)
    if type(seed) is not int:
        raise ConfigError(resume.state["file"], "identity.seed", f"expected an integer, found {seed!r}"[:200])
    return seed


def match(resume: Resume, current: dict) -> Resume:
    """``resume`` with its checkpoint if this run, of identity ``current``, is the one it came from;
    otherwise without it (and a warning), or an error if there is no model to fall back on."""
    if resume.state is None:
        return resume
    changed = differences(resume.state, current)
    if not changed:
        return resume
    listed = "; ".join(changed[:4]) + ("; ..." if len(changed) > 4 else "")
    if resume.model is None:
        raise ConfigError(resume.state["file"], "identity", f"the model beside it is missing, and this checkpoint "
                                                            f"is of a run with other settings ({listed})")
    return Resume(resume.model, None, f"this run's settings differ from the checkpoint's ({listed}): "
                                      "the model's values train on in a new run of the world")


def resumed_window(state: dict, cycles: int, window: int | None) -> int:
    """The metrics window of a run resumed to ``cycles``: ``window``, or if None the checkpoint's.

    It may not start before the first cycle whose behaviour the checkpoint kept (its window's start,
    or its own cycle if that is later): those cycles' records are all it has.
    """
    if window is None:
        window = state["window"] or cycles  # None: the whole run
    try:
        first = state["cycles"] - len(state["drive"]["history"]["actions"])
    except (KeyError, TypeError) as error:
        raise ConfigError(state["file"], "drive.history", f"malformed: {error!r}") from None
    if cycles - min(window, cycles) < first:
        raise ConfigError(state["file"], "drive.history",
                          f"the behaviour of the cycles from {first:,} on is all it kept, so a window ending at "
                          f"cycle {cycles:,} can hold at most {cycles - first:,} cycles, not --window {window:,}")
    return window
