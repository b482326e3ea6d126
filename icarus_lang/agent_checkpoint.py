"""Checkpoints of a training run in a world of one's own (``icarus train --world``), for exact resume.

A world that defines ``state()`` and ``restore(state)`` (docs/worlds.md,
"Checkpoints") lets ``icarus train`` keep the whole run beside its model,
as ``NAME.state.json`` (the freeway's are ``checkpoint.py``'s, another
format): the agent (``Agent.state``: interpreter, learner, diagnostics and
the world's own state) and the behaviour recorded over the window. A run
resumed from it, with the same plan, reward, learner settings, seed and
world, goes on as the run never stopped. Nothing is pickled: the world's
state is JSON, written by ``repr`` of its floats and read back exactly.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from .checkpoint import differences, state_path
from .config import as_json
from .errors import ConfigError
from .learning.diagnostics import continues_run
from .learning.saved_state import MALFORMED
from .models import file_sha256, read_versioned_json, write_atomically
from .world_loader import user_failure, world_key

FORMAT, VERSION = "icarus-agent-checkpoint", 1


def identity(plan_file: str | Path, weights: dict[str, float], learner, seed: int, world: str) -> dict:
    """What makes two training runs in a world the same run: a checkpoint continues only the run it came from.
    A ``--world`` is named by ``world_loader.world_key``, so that the same world given another way is the same."""
    return {"plan_sha256": file_sha256(plan_file), "reward": dict(weights), "seed": seed, "world": world_key(world),
            "learner": as_json(learner)}


@dataclass(frozen=True)
class Where:
    """Where a run stands in its cycles: what a checkpoint records beside the agent's state."""

    start: int  #: the model's cycles the run began from (0: a run from scratch)
    cycles: int  #: the run's own cycles so far, ``start`` not counted
    window: int  #: the window asked for (``--window``): a resume without one takes it
    window_from: int  #: the run's own cycle after which the window it records begins


def capture(agent, tally, current: dict, where: Where, option: str = "--world") -> dict:
    """The checkpoint of ``agent`` (its world keeps its state) between two cycles, with ``tally``, the behaviour
    recorded over the window; ``current``: the run's :func:`identity`; ``option``: what the errors name."""
    try:
        state = agent.state()
    except Exception as error:  # the world's state() is the user's code
        raise ConfigError(option, "state", f"the world's state() failed: {user_failure(error)}") from None
    try:
        recorded = tally.state()
    except Exception as error:  # a world's own tally() is the user's code too
        raise ConfigError(option, "tally", f"the tally's state() failed: {user_failure(error)}") from None
    return {"format": FORMAT, "version": VERSION, "identity": current, "start": where.start, "cycles": where.cycles,
            "window": where.window, "window_from": where.window_from, "agent": state, "tally": recorded}


def check_state(agent, tally, option: str = "--world") -> None:
    """What ``icarus train`` asks before the first cycle: that the world's state() and the tally's work and come
    back from JSON as they were (a tuple comes back a list, a number key a string: restore() would be given
    something else). ``option``: what the errors name, the option that gave the world."""
    for name, holder, key in (("world", agent.world, "state"), ("tally", tally, "tally")):
        try:
            state = holder.state()
            again = json.loads(json.dumps(state, allow_nan=False))
        except (TypeError, ValueError) as error:
            raise ConfigError(option, key, f"the {name}'s state() returned what JSON cannot hold: {error}") from None
        except Exception as error:  # the user's code
            raise ConfigError(option, key, f"the {name}'s state() failed: {user_failure(error)}") from None
        if again != state or type(again) is not type(state):
            raise ConfigError(option, key, f"the {name}'s state() {LOSSY}")


# Said where a state() differs from what JSON gives back, which restore() would get (Python's == tells a list from a
# tuple, and 1 from "1" as a key).
LOSSY = ("returned values that JSON gives back otherwise (tuples come back as lists, number keys as strings); "
         "return lists, string keys and plain numbers")


def save(agent, tally, current: dict, where: Where, model_path: str | Path, option: str = "--world") -> None:
    """Write the checkpoint beside the model at ``model_path``, atomically: a kill mid-write leaves the previous one.
    A ConfigError, naming the world (``option``) or its tally, if its state() fails or returns what JSON cannot
    hold."""
    data = capture(agent, tally, current, where, option)
    try:
        text = json.dumps(data, allow_nan=False, separators=(",", ":"))
    except (TypeError, ValueError) as error:
        name, key = _culprit(data)
        raise ConfigError(option, key, f"the {name}'s state() returned what JSON cannot hold: {error}") from None
    if json.loads(text) != data:  # checked before the first cycle too, but a state() may change what it returns
        name, key = _culprit(data)
        raise ConfigError(option, key, f"the {name}'s state() {LOSSY}")
    write_atomically(state_path(model_path), text)


def _culprit(data: dict) -> tuple[str, str]:
    """(which part, its key) of a checkpoint that JSON cannot hold or gives back otherwise: the tally's, or else
    the agent's, whose only part of the user's code is its world's state()."""
    try:
        if json.loads(json.dumps(data["tally"], allow_nan=False)) != data["tally"]:
            return "tally", "tally"
    except (TypeError, ValueError):
        return "tally", "tally"
    return "world", "state"


def load(model_path: str | Path, current: dict, model_cycles: int = 0) -> tuple[dict | None, str | None]:
    """The checkpoint beside the model at ``model_path`` if it is of this run (identity ``current``) and not older
    than the model (of ``model_cycles``), else None, with why not. A ConfigError if it is not a checkpoint of this
    kind."""
    path = state_path(model_path)
    if not path.exists():
        return None, f"no checkpoint {path} beside the model"
    data = read_versioned_json(path, "training checkpoint", FORMAT, (VERSION,))
    file = str(path)
    for key, kind in (("identity", dict), ("agent", dict), ("tally", dict), ("start", int), ("cycles", int),
                      ("window", int), ("window_from", int)):
        if not isinstance(data.get(key), kind) or isinstance(data.get(key), bool):
            raise ConfigError(file, key, f"expected {'a table' if kind is dict else 'a whole number'}")
    for key, least in (("start", 0), ("cycles", 0), ("window", 1), ("window_from", 0)):
        if data[key] < least:
            raise ConfigError(file, key, f"expected a whole number of at least {least}, not {data[key]}")
    if data["window_from"] > data["window"] + data["cycles"] + 10**12:  # beyond any run
        raise ConfigError(file, "window_from", f"a window from cycle {data['window_from']:,} of a run of this size")
    # The counts of one run between two cycles agree: the agent's, the learner's (the model's cycles on) and the
    # window's (no more cycles recorded than run since the window began).
    agent, cycles = data["agent"], data["cycles"]
    learner = agent.get("learner")
    tally = data["tally"].get("cycles")
    if (agent.get("cycle") != cycles or not isinstance(learner, dict) or learner.get("cycle") != data["start"] + cycles
            or type(tally) is not int or not 0 <= tally <= max(0, cycles - data["window_from"])):
        raise ConfigError(file, "cycles", f"malformed training checkpoint: the agent's, the learner's and the window's "
                                          f"cycles do not agree with the run's {cycles}")
    data["file"] = file
    changed = differences(data, current)
    if changed:
        listed = "; ".join(changed[:4]) + ("; ..." if len(changed) > 4 else "")
        return None, f"this run's settings differ from the checkpoint's ({listed})"
    if data["start"] + data["cycles"] < model_cycles:  # left by a run before the one that saved the model
        return None, (f"the checkpoint {path} is of cycle {data['start'] + data['cycles']:,}, older than the model's "
                      f"{model_cycles:,}")
    return data, None


def restore(agent, tally, data: dict, diagnostics: bool) -> None:
    """Put a freshly built ``agent`` and ``tally`` into the checkpoint ``data``'s state; ``diagnostics``: the
    diagnostics' too. A ConfigError naming the checkpoint if it does not fit them."""
    file = data["file"]
    try:
        agent.restore(data["agent"], diagnostics)
        tally.restore(data["tally"])
    except ConfigError:
        raise
    except MALFORMED as error:
        raise ConfigError(file, "agent", f"malformed training checkpoint: {error}") from None
    except Exception as error:  # the world's restore() is the user's code
        raise ConfigError(file, "agent.world", f"the world's restore() failed: {user_failure(error)}") from None


def diagnostics_continue(data: dict, window_from: int) -> bool:
    """Whether the checkpoint's diagnostics go on as the resumed run's (``diagnostics.continues_run``: a run from
    scratch, its window from ``window_from``); otherwise the run's join those beside the model. A ConfigError if
    they are malformed."""
    try:
        return continues_run(data["agent"].get("diagnostics"), window_from)
    except MALFORMED as error:
        raise ConfigError(data["file"], "agent.diagnostics", f"malformed training checkpoint: {error}") from None


def restore_diagnostics(agent, data: dict) -> None:
    """Go on with the checkpoint's diagnostics in those ``agent`` records now (of the same settings and window:
    :func:`diagnostics_continue`); a ConfigError if they do not fit."""
    try:
        agent.diagnostics.restore(data["agent"]["diagnostics"], data["cycles"])
    except MALFORMED as error:
        raise ConfigError(data["file"], "agent.diagnostics", f"malformed training checkpoint: {error}") from None
