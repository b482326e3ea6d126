"""``icarus train --tries K``: K runs at consecutive seeds, and the one whose trained policy earns the most of its
own reward over the window kept (as k-means keeps the best of its ``n_init`` starts).

Each try is the run ``icarus train --seed S`` would make, trained into files beside the model's. The best so far
is kept there and each try that earns no more is removed once it ends, so that at most two tries' files, and one
training's state in memory, are kept while the next trains; the best is moved to the model's path at the end. A try
that fails is said and skipped, what it saved kept; Ctrl-C keeps the best try so far and the one under way.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from rich.markup import escape

from icarus_lang import display
from icarus_lang.errors import IcarusError

from .app import abort, console, print_error, said_once, say, tell
from .progress import interrupts_between_cycles
from .training_loop import Trained, TrainingInterrupted, TrainingStopped
from .user_world import model_path, warn_replacing


def try_path(out: Path, seed: int) -> Path:
    """Where the try at ``seed`` trains: models/x.json -> models/x.try-seed7.json."""
    from icarus_lang.models import beside

    return beside(out, f".try-seed{seed}.json")


def model_files(model: Path) -> list[Path]:
    """A model's files in the order a move replaces them: the checkpoint last, so that a move cut short leaves a
    model without a checkpoint (its values train on) rather than a checkpoint of another run beside it."""
    from icarus_lang.checkpoint import state_path
    from icarus_lang.models import diagnostics_paths

    return [model, *diagnostics_paths(model).values(), state_path(model)]


def move_model(source: Path, target: Path, since: float) -> None:
    """A model and the files beside it to ``target``'s name, each file renamed atomically. A file the source lacks,
    or has from before ``since`` (left by an earlier run: a world without checkpoints writes none), is removed at
    the target instead, since it would belong to another run."""
    from icarus_lang.checkpoint import state_path

    state_path(target).unlink(missing_ok=True)
    for old, new in zip(model_files(source), model_files(target), strict=True):
        if written_since(old, since):
            os.replace(old, new)
        else:
            new.unlink(missing_ok=True)


def written_since(path: Path, since: float) -> bool:
    try:
        return path.stat().st_mtime >= since
    except FileNotFoundError:
        return False


def remove_model(model: Path) -> None:
    for path in model_files(model):
        path.unlink(missing_ok=True)


def keep_best(one: Callable[[int, str], Trained], tries: int, seed: int, out_file: str | None,
              reward_file: str) -> None:
    """Train ``one(seed, out)`` at seeds ``seed`` to ``seed + tries - 1``, keep the best at ``out_file`` (default
    models/<reward>-seeds<first>-<last>.json) and print its report, then every try's reward."""
    started = time.time() - 1.0  # a file written by this command is no older (a coarse file clock rounds down)
    last = seed + tries - 1
    out = model_path(out_file or f"models/{Path(reward_file).stem}-seeds{seed}-{last}.json", None, reward_file, seed)
    warn_replacing(out, None)
    best: Trained | None = None
    rewards: dict[int, float] = {}
    failed: list[int] = []
    with said_once():
        for number, at in enumerate(range(seed, last + 1), 1):
            say(f"[bold]try {number} of {tries}[/]: seed {at}")
            try:
                trained = one(at, str(try_path(out, at)))
            except TrainingStopped:  # said by the training loop
                failed.append(at)
                continue
            except IcarusError as error:  # before its training began: the world of this seed, say
                print_error(f"try {number} (seed {at}): {error}")
                failed.append(at)
                continue
            except (TrainingInterrupted, KeyboardInterrupt):
                _interrupted(best)
            rewards[at] = trained.reward
            if best is None or trained.reward > best.reward:  # a tie keeps the lower seed
                best, worse = trained, best
            else:
                worse = trained
            if worse is not None:
                remove_model(worse.out)
    if best is None:
        abort(f"every one of the {tries} tries failed (seeds {seed}-{last}): no model kept")
    with interrupts_between_cycles():  # Ctrl-C waits for the files to be moved
        move_model(best.out, out, started)
    try:
        best.show(out)
    except KeyboardInterrupt:
        tell(f"[yellow]interrupted: the model kept is saved in {escape(str(out))}[/]")
        sys.exit(130)
    console.print(display.tries_table([(at, rewards.get(at)) for at in range(seed, last + 1)], best.seed, best.name,
                                      best.window))
    say(escape(kept_line(best, sorted(rewards.values()))))
    if failed:
        _say_failed(failed, out, tries, started)


def kept_line(best: Trained, rewards: list[float]) -> str:
    again = "any try retrains exactly with --seed S in place of --tries (and another --out)"
    if len(rewards) == 1:
        return f"kept the try at seed {best.seed}, the only one that finished: {best.reward:+.4f} a cycle; {again}"
    return (f"kept the try at seed {best.seed}: {best.reward:+.4f} a cycle, against {rewards[0]:+.4f} / "
            f"{statistics.median(rewards):+.4f} / {rewards[-1]:+.4f} (min / median / max) over the {len(rewards)} "
            f"tries that finished; {again}")


def _interrupted(best: Trained | None) -> NoReturn:
    """Ctrl-C between or during tries: the best finished so far is kept where it trained, and said."""
    if best is not None:
        tell(f"[yellow]interrupted: the best try that finished (seed {best.seed}) is kept in "
             f"{escape(str(best.out))}[/]")
    else:
        tell("[yellow]interrupted before any try finished[/]")
    sys.exit(130)


def _say_failed(failed: list[int], out: Path, tries: int, started: float) -> None:
    saved = [try_path(out, at) for at in failed if written_since(try_path(out, at), started)]
    what = f"what they saved is kept ({', '.join(map(str, saved))})" if saved else "none of them saved a model"
    if len(failed) == 1:
        what = f"what it saved is kept ({saved[0]})" if saved else "it saved no model"
    seeds = ", ".join(map(str, failed))
    tell(f"[yellow]{escape(f'{len(failed)} of the {tries} tries failed (seed {seeds}): {what}')}[/]")
