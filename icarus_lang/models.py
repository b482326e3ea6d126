"""Trained agents on disk: JSON, human-readable, written atomically, never pickled.

A model holds the value functions (coefficients and normalisation
statistics), the learner's settings, the reward table, the world settings,
the seed, the cycles trained, and the SHA-256 of the plan file it was
trained on (provenance: a model loads with an edited version of that file,
and ``learning/paths.py`` says which of its value functions still fit).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from .config import as_json, build_checked
from .errors import ConfigError
from .learning.saved_state import MALFORMED
from .learning.settings import SharshaSettings
from .learning.values import ValueFunction

FORMAT, VERSION = "icarus-model", 2
# Version 1 named each value function by the line and column of every call on its path, which hold only in
# the exact file it was trained on; version 2 by the plans' structure (learning/paths.py). A version 1 model
# loads with that file, its keys converted.


def file_sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes (hex): of a plan file for its models and checkpoints; experiments also
    take it of the reward and config files a run reads."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass
class Model:
    plan_file: str
    plan_sha256: str
    learner: SharshaSettings
    functions: dict[str, ValueFunction]
    reward: dict = field(default_factory=dict)
    world: dict = field(default_factory=dict)
    seed: int = 0
    cycles: int = 0
    metrics: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "format": FORMAT, "version": VERSION,
            "plan": {"file": self.plan_file, "sha256": self.plan_sha256},
            "reward": self.reward, "seed": self.seed, "cycles": self.cycles,
            "learner": as_json(self.learner), "world": self.world,  # as the file reads back
            "metrics": self.metrics,
            "value_functions": {key: vf.to_json() for key, vf in sorted(self.functions.items())},
        }


def save_model(model: Model, path: str | Path) -> None:
    """Write atomically: a crash or Ctrl-C mid-write leaves the old file, never a corrupt one."""
    write_atomically(path, json.dumps(model.to_json(), indent=1, allow_nan=False))


def write_atomically(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8) to a temporary file beside ``path``, flush it to disk, then rename it
    over ``path``: a crash mid-write leaves the old file."""
    path = Path(path)
    if isinstance(data, str):
        data = data.encode("utf-8")
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as error:  # named by the file asked for, not by the temporary one beside it
        raise OSError(error.errno, f"cannot be written ({error.strerror})", str(path)) from None
    try:
        mask = os.umask(0)
        os.umask(mask)
        os.fchmod(handle, 0o666 & ~mask)  # the mode an ordinary write gives, not mkstemp's private 0600
        with os.fdopen(handle, "wb") as out:
            out.write(data)
            out.flush()
            os.fsync(out.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def beside(model_path: str | Path, suffix: str) -> Path:
    """A file kept beside a model: models/x.json -> models/x{suffix}; a name without .json keeps it whole
    (x.txt -> x.txt{suffix}), so that every file of one model shares one stem."""
    path = Path(model_path)
    stem = path.name[:-len(".json")] if path.name.endswith(".json") else path.name
    return path.with_name(stem + suffix)


def diagnostics_paths(model_path: str | Path) -> dict[str, Path]:
    """The files beside a model that hold its training diagnostics: models/x.json -> models/x.choices.csv,
    x.curve.csv, x.flips.csv, and the picture x.diagnostics.png."""
    from .learning.diagnostics_report import TABLES

    paths = {name: beside(model_path, f".{name}.csv") for name in TABLES}
    paths["picture"] = beside(model_path, ".diagnostics.png")
    return paths


def save_diagnostics(report, model_path: str | Path, picture: bytes | None = None) -> list[Path]:
    """Write a training's diagnostics (a ``learning.diagnostics.Report``) beside its model, each file atomically."""
    paths = diagnostics_paths(model_path)
    written = []
    # The choices last: their last cycle is what a resumed run checks (Report.cycles), so choices that match
    # it say the curve and the flips beside them were written by the same save.
    for name, text in sorted(report.to_csv().items(), key=lambda item: item[0] == "choices"):
        write_atomically(paths[name], text.encode("utf-8"))
        written.append(paths[name])
    if picture is not None:
        write_atomically(paths["picture"], picture)
        written.append(paths["picture"])
    return written


def load_diagnostics(model_path: str | Path):
    """The diagnostics saved beside a model, or None if it has none (models trained before them)."""
    from .learning.diagnostics_report import TABLES, Report

    paths = diagnostics_paths(model_path)
    if not all(paths[name].exists() for name in TABLES):
        return None
    texts = {}
    for name in TABLES:
        try:
            texts[name] = paths[name].read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as error:
            raise ConfigError(str(paths[name]), "", f"cannot be read: {getattr(error, 'strerror', None) or error}") from None
    try:
        return Report.from_csv(texts)
    except ValueError as error:
        table, _, message = str(error).partition(": ")
        raise ConfigError(str(paths[table]), "", f"malformed diagnostics: {message}") from None


def read_versioned_json(path: str | Path, what: str, format: str, version: int | tuple[int, ...]) -> dict:
    """A JSON file of ours: its ``format`` and ``version`` (one of them, given several) checked; any other
    content is a ConfigError."""
    file = str(path)
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (ValueError, RecursionError) as error:  # ValueError: bad JSON or UTF-8, or a number of 4,300+ digits
        detail = ("nested too deeply" if isinstance(error, RecursionError) else
                  "a number of more digits than Python reads (4,300 by default)" if "integer string conversion" in str(error) else
                  f"invalid JSON: {error}")
        raise ConfigError(file, "", f"not an icarus {what} ({detail})") from None
    except OSError as error:
        raise ConfigError(file, "", f"cannot be read: {error.strerror or error}") from None
    if not isinstance(data, dict) or data.get("format") != format:
        raise ConfigError(file, "format", f"expected \"{format}\": not an icarus {what}")
    versions = version if isinstance(version, tuple) else (version,)
    if data.get("version") not in versions:
        raise ConfigError(file, "version", f"expected {' or '.join(map(str, versions))}, found {data.get('version')!r}")
    return data


def load_model(path: str | Path, plan_file: str | Path | None = None) -> Model:
    """Read a model to use with ``plan_file`` (an old-format model's keys are converted with it); which of
    its value functions fit that file is ``learning.paths.carry_over``'s to say."""
    file = str(path)
    data = read_versioned_json(path, "model", FORMAT, (1, VERSION))
    plan = data.get("plan")
    if not isinstance(plan, dict) or not all(isinstance(plan.get(key), str) for key in ("file", "sha256")):
        raise ConfigError(file, "plan", "expected the plan file's path and sha256, as strings")
    for key, what in (("world", "describing the world it was trained in"), ("reward", "of the reward's weights"),
                      ("metrics", "of what training measured"), ("value_functions", "of value functions by path")):
        if not isinstance(data.get(key, {}), dict):
            raise ConfigError(file, key, f"expected a table {what}")
    for key, least in (("seed", None), ("cycles", 0)):
        value = data.get(key, 0)
        if isinstance(value, bool) or not isinstance(value, int) or (least is not None and value < least):
            raise ConfigError(file, key, f"expected a whole number{'' if least is None else f' of at least {least}'}, "
                                         f"found {json.dumps(value)}"[:200])
    try:
        # Models saved before state features and centring were defaults were trained without them.
        # Checked too: a model's settings are a user's file (bins without normalising, say).
        learner = build_checked(SharshaSettings, {"state_features": False, "reward_centering": 0.0,
                                                  **data["learner"]}, file, "learner.")
        functions = {key: ValueFunction.from_json(key, vf) for key, vf in data["value_functions"].items()}
        model = Model(plan["file"], plan["sha256"], learner, functions, data.get("reward", {}),
                      data.get("world", {}), data.get("seed", 0), data.get("cycles", 0),
                      data.get("metrics", {}))
    except MALFORMED as error:
        raise ConfigError(file, "", f"malformed model: {error}") from None
    if data["version"] == 1 and plan_file is not None:
        model.functions = _structural_keys(model, plan_file, file)
    return model


def plan_path(model: Model, model_path: str | Path) -> Path:
    """Where the plan file a model was trained on is (:func:`located`); a ConfigError if it is in neither place."""
    plan = located(model.plan_file, model_path)
    if not plan.is_file():
        raise ConfigError(str(model_path), "plan.file", f"the plan file it was trained on, {model.plan_file}, is "
                                                        "neither there (a relative path is from where icarus train "
                                                        "ran) nor beside the model: give the plan file")
    return plan


def located(recorded: str, model_path: str | Path) -> Path:
    """Where a file a model names is: the path it records (relative to where training ran), or, if nothing
    is there, the file of that name beside the model (moved together with it)."""
    path = Path(recorded)
    moved = Path(model_path).parent / path.name
    return moved if not path.is_file() and moved.is_file() else path


def _structural_keys(model: Model, plan_file: str | Path, file: str) -> dict[str, ValueFunction]:
    from .learning.paths import from_positions
    from .parser import parse_file

    actual = file_sha256(plan_file)
    if actual != model.plan_sha256:
        raise ConfigError(file, "version", f"an icarus-model of version 1, whose value functions are named by the "
                                           f"line and column of each call, is read only with the plan file it was "
                                           f"trained on ({model.plan_file}, sha256 {model.plan_sha256[:12]}...), "
                                           f"and {plan_file} differs (sha256 {actual[:12]}...): resume it once with "
                                           "that file (icarus train --resume), which saves it as version 2")
    program = parse_file(plan_file)
    functions = {}
    for key, vf in model.functions.items():
        converted = from_positions(key, program)
        if converted is None:
            raise ConfigError(file, f"value_functions.{key}", f"no such calling path in {plan_file}")
        vf.key = converted
        functions[converted] = vf
    return functions
