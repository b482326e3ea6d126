"""``icarus train --tries K``: K runs at consecutive seeds, and the one whose trained policy earns the most of its
own reward over the window kept (as k-means keeps the best of its ``n_init`` starts).

Each try is the run ``icarus train --seed S`` would make, trained into files beside the model's; the one kept is
moved to the model's path at the end, the other finished ones are removed. A try that fails is said and skipped,
its files kept; Ctrl-C keeps every try's files.
"""

from __future__ import annotations

import os
import statistics
from collections.abc import Callable
from pathlib import Path

from rich.markup import escape

from icarus_lang import display

from .app import abort, console, said_once, say, tell
from .training_loop import Trained, TrainingStopped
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


def move_model(source: Path, target: Path) -> None:
    """A model and the files beside it to ``target``'s name, each file renamed atomically; a file the source
    lacks (a world without a checkpoint) is removed at the target, since it would belong to another run."""
    from icarus_lang.checkpoint import state_path

    state_path(target).unlink(missing_ok=True)
    for old, new in zip(model_files(source), model_files(target), strict=True):
        if old.exists():
            os.replace(old, new)
        else:
            new.unlink(missing_ok=True)


def remove_model(model: Path) -> None:
    for path in model_files(model):
        path.unlink(missing_ok=True)


def keep_best(one: Callable[[int, str], Trained], tries: int, seed: int, out_file: str | None,
              reward_file: str) -> None:
    """Train ``one(seed, out)`` at seeds ``seed`` to ``seed + tries - 1``, keep the best at ``out_file`` (default
    models/<reward>-seeds<first>-<last>.json) and print its report, then every try's reward."""
    last = seed + tries - 1
    out = model_path(out_file or f"models/{Path(reward_file).stem}-seeds{seed}-{last}.json", None, reward_file, seed)
    warn_replacing(out, None)
    done: list[Trained] = []
    failed: list[int] = []
    with said_once():
        for number, at in enumerate(range(seed, last + 1), 1):
            say(f"[bold]try {number} of {tries}[/]: seed {at}")
            try:
                done.append(one(at, str(try_path(out, at))))
            except TrainingStopped:
                failed.append(at)
            except SystemExit as stop:  # Ctrl-C: the tries finished so far are kept where they trained
                if stop.code == 130 and done:
                    kept = ", ".join(escape(str(trained.out)) for trained in done)
                    which = "the try finished before it is" if len(done) == 1 else \
                        f"the {len(done)} tries finished before it are"
                    tell(f"[yellow]{which} kept: {kept}[/]")
                raise
    if not done:
        abort(f"every one of the {tries} tries failed (seeds {seed}-{last}): no model kept")
    best = max(done, key=lambda trained: trained.reward)  # a tie keeps the lower seed
    move_model(best.out, out)
    for trained in done:
        if trained is not best:
            remove_model(trained.out)
    best.show(out)
    rewards = {trained.seed: trained.reward for trained in done}
    console.print(display.tries_table([(at, rewards.get(at)) for at in range(seed, last + 1)], best.seed, best.name,
                                      best.window))
    spread = sorted(rewards.values())
    say(escape(f"kept the try at seed {best.seed}: {best.reward:+.4f} a cycle, against "
               f"{spread[0]:+.4f} / {statistics.median(spread):+.4f} / {spread[-1]:+.4f} (min / median / max) over "
               f"the {len(done)} tries that finished; any try retrains exactly with --seed S and the same options"))
    if failed:
        kept = ", ".join(escape(str(try_path(out, at))) for at in failed)
        tell(f"[yellow]{len(failed)} of the {tries} tries failed: what they saved is kept ({kept})[/]")
