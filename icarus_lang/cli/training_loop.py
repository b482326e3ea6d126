"""The loop of ``icarus train``, for the freeway and for a user's world: progress, saves along the way,
Ctrl-C at the end of a cycle, and what a failure keeps."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

from rich.markup import escape

from icarus_lang.errors import IcarusError, IcarusRuntimeError
from icarus_lang.heap import settled

from .app import abort, print_runtime_error, say, tell, warn
from .progress import interrupts_between_cycles, progress


def train_with_progress(step: Callable[[], float | None], cycle: Callable[[], int], *, start: int, iterations: int,
                        label: str, save: Callable, checkpoint: int, out: Path, resumed_here: int | None = None,
                        resume_says: str = "continue the run"):
    """``step()`` (one cycle; its reward) until ``cycle()`` reaches ``iterations``; ``save(picture)`` returns
    (model, report, title), every ``checkpoint`` cycles and at the end. Returns the last of them.

    ``resumed_here``: the cycles of a model already at ``out`` before this run, kept if it fails early.
    """
    from icarus_lang.learning import Divergence
    from icarus_lang.models import save_diagnostics

    saved = None  # (cycle, diagnostics, title) of the last checkpoint written
    try:
        with progress() as shown, interrupts_between_cycles() as interrupted, settled():
            task = shown.add_task(f"training {label}", total=iterations, completed=start, rate="")
            started, recent = time.perf_counter(), []
            while cycle() < iterations:
                recent.append(step())
                now = cycle()
                if now % 500 == 0:
                    rate = (now - start) / (time.perf_counter() - started)
                    rewards = [r for r in recent if r is not None]
                    mean = f"  mean reward {sum(rewards) / len(rewards):+.3f}" if rewards else ""
                    recent.clear()
                    shown.update(task, completed=now, rate=f"{rate:,.0f} cycles/s{mean}")
                if checkpoint and now % checkpoint == 0 and now < iterations:
                    saved = (now, *save()[1:])
                if interrupted:
                    raise KeyboardInterrupt
            return save(picture=True)
    except KeyboardInterrupt:
        save(picture=True)
        tell(f"[yellow]interrupted after {cycle():,} cycles: model saved to {escape(str(out))}; "
             f"rerun with --resume {escape(str(out))} to {resume_says}[/]")
        sys.exit(130)
    except IcarusError as error:  # divergence, an illegal action or a runtime error of the plan
        at = saved[0] if saved else resumed_here
        kept = f"the model saved at cycle {at:,} is kept in {out}" if at else "no model was saved"
        if saved:  # the checkpoint's diagnostics are beside it already: draw them too
            save_diagnostics(saved[1], out, diagnostics_picture(saved[1], saved[2]))
        what = "training diverged" if isinstance(error, Divergence) else f"training stopped at cycle {cycle():,}"
        if isinstance(error, IcarusRuntimeError) and print_runtime_error(error):  # the plan's line, quoted
            abort(f"{what}: {kept}")
        abort(f"{what}: {error}; {kept}")


def continuing_diagnostics(resume_file: str | None, start: int, window_first: int, fresh) -> Callable:
    """What each save does to the run's report: join it to the diagnostics beside a resumed model
    (``diagnostics_report.continued``) if they end where the resumed run begins; read now, before training
    writes its own over them. ``fresh``: the resumed run's report before its first cycle (its choice
    points); ``window_first``: where its final window starts. Says what the joined diagnostics will not cover."""
    from icarus_lang.learning.diagnostics_report import continued

    earlier = _earlier_diagnostics(resume_file, start, window_first, fresh)
    return lambda report: continued(earlier, report, window_first)


def _earlier_diagnostics(resume_file: str | None, start: int, window_first: int, fresh):
    from icarus_lang.learning.diagnostics_report import option_keys, window_start
    from icarus_lang.models import load_diagnostics

    if not resume_file:
        return None
    try:
        report = load_diagnostics(resume_file)
    except IcarusError as error:
        warn(f"{error}: the diagnostics will cover only the cycles trained from {start + 1:,} on")
        return None
    if report is None:
        return None
    if report.cycles != start:
        warn(f"the diagnostics beside {resume_file} end at cycle {report.cycles:,}, not {start:,}: the new ones "
             f"cover only the cycles trained from {start + 1:,} on")
        return None
    if option_keys(report) != option_keys(fresh):
        warn(f"the diagnostics beside {resume_file} count another skill's choices: the choice counts and flips start "
             f"again at cycle {start + 1:,} (the learning curve goes on)")
    elif window_first <= start and window_start(report) != window_first:
        warn(f"the final window starts at cycle {window_first:,}, but the run resumed counted no window from there: "
             f"the diagnostics' window covers cycles {start + 1:,} on")
    return report


def print_saved(out: Path, model) -> None:
    from icarus_lang.models import beside

    say(f"model saved to [bold]{escape(str(out))}[/] ({model.cycles:,} cycles trained), "
        f"diagnostics beside it ({escape(beside(out, '.*.csv').name)}, {escape(beside(out, '.diagnostics.png').name)})")


def diagnostics_picture(report, title: str) -> bytes:
    from icarus_lang.learning.diagnostics_report import picture

    return picture(report, title)
