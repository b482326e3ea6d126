"""Progress of long commands on stderr, and Ctrl-C held to the end of a cycle."""

from __future__ import annotations

import contextlib
import os
import signal
import time

from .app import errors, tell


@contextlib.contextmanager
def interrupts_between_cycles():
    """Ctrl-C takes effect at the end of the cycle under way, so what is saved is a whole cycle's state."""
    interrupted: list[bool] = []
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.append(True))
    try:
        yield interrupted
    finally:
        signal.signal(signal.SIGINT, previous)


class Stopwatch:
    """Wall time and CPU time since it started; the CPU time counts this process and its children that have
    ended (a local pool's workers, once the pool is shut down), not a Ray cluster's. CPU time drifts less
    than wall time on a shared machine."""

    def __init__(self):
        self.started, self._cpu = time.perf_counter(), self._cpu_now()

    @staticmethod
    def _cpu_now() -> float:
        t = os.times()
        return t.user + t.system + t.children_user + t.children_system

    def text(self) -> str:
        """``225.0 s (CPU 448 s)``."""
        return f"{time.perf_counter() - self.started:,.1f} s (CPU {self._cpu_now() - self._cpu:,.0f} s)"


def run_count(count: int) -> str:
    """``1 run``, ``12 runs``."""
    return f"{count:,} run{'' if count == 1 else 's'}"


def counting_runs(shown, task, started: float):
    """An experiment's ``on_done(job, result, failure)``: a failure printed, the bar advanced, the cycles/s shown."""
    from rich.markup import escape

    cycles = [0]

    def on_done(job, result, failure):
        if failure:
            tell(f"[red]run {escape(job.name)} failed:[/] {escape(failure.error)}")
        else:
            cycles[0] += job.cycles
        rate = cycles[0] / max(time.perf_counter() - started, 1e-9)
        shown.update(task, advance=1, rate=f"{rate:,.0f} cycles/s")
    return on_done


def progress(named: bool = False):
    """Progress on stderr, tasks carrying a ``rate`` text field (and a ``unit``, "cycle" by default).

    On a terminal, a bar that disappears when done; elsewhere (a CI log, a
    file) plain lines, since a bar would print nothing there until the end.
    ``named``: the task's name is shown at any width (short names of several tasks, one after another).
    """
    if not errors.is_terminal:
        return PlainProgress()
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TaskProgressColumn,
        TextColumn,
        TimeRemainingColumn,
    )

    # A narrow terminal drops the bar, then the counts and the time left, then the task's name (the command
    # line says it), before rich would cut the rate and the mean reward short: at 80 columns
    # "training safe driver  23% 7,253 cycles/s  mean reward -0.107", at 40 "23% 7,253 cycles/s  mean reward -0.107".
    width = errors.width
    columns = [TextColumn("{task.description}", markup=False)] if width >= 64 or named else []  # as written
    if width >= 110:
        columns.append(BarColumn(bar_width=30))
    columns += [MofNCompleteColumn() if width >= 90 else TaskProgressColumn(), TextColumn("{task.fields[rate]}")]
    if width >= 90:
        columns.append(TimeRemainingColumn())
    return Progress(*columns, console=errors, transient=True)


class PlainProgress:
    """Progress as plain lines: one per tenth of the work, and one at least every ``SECONDS`` of wall time."""

    SECONDS = 30.0

    def __enter__(self):
        self.tasks = []
        return self

    def __exit__(self, *exc) -> None:
        pass

    def add_task(self, description: str, total: int, rate: str = "", unit: str = "cycle", completed: int = 0) -> int:
        self.tasks.append({"description": description, "total": total, "unit": unit, "completed": completed,
                           "shown": completed, "at": time.monotonic()})
        return len(self.tasks) - 1

    def update(self, task: int, completed: int | None = None, advance: int = 0, rate: str = "", **_) -> None:
        t = self.tasks[task]
        t["completed"] = completed if completed is not None else t["completed"] + advance
        due = t["completed"] - t["shown"] >= t["total"] / 10 or time.monotonic() - t["at"] >= self.SECONDS
        if t["completed"] > t["shown"] and (due or t["completed"] >= t["total"]):
            t["shown"], t["at"] = t["completed"], time.monotonic()
            percent = 100 * t["completed"] / max(t["total"], 1)
            errors.print(f"{t['description']}: {t['unit']} {t['completed']:,}/{t['total']:,} ({percent:.0f}%)"
                         f"{'  ' + rate if rate else ''}", markup=False, highlight=False, soft_wrap=True)
