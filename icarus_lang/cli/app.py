"""The ``icarus`` command group: one console for output, one for errors, one way out for a user error.

User errors (a bad plan file, a bad option) print a clean message on stderr
and exit non-zero; only a genuine crash shows a Python traceback. The
commands (``plans``, ``drive``, ``train``, ``experiments``) add themselves
to :data:`main`, parse options, call the library and render with rich.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click
from rich.console import Console
from rich.markup import escape

import icarus_lang
from icarus_lang import display
from icarus_lang.errors import IcarusError, IcarusRuntimeError

console = Console(emoji=False)  # a :word: in a path, a world or a plan is text, not an emoji code
errors = Console(stderr=True, emoji=False)

PIPED_WIDTH = 1000  # columns of output to a file or pipe: tables at their natural width (COLUMNS still wins)


def abort(message: str, code: int = 1) -> None:
    errors.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    sys.exit(code)


def say(markup: str) -> None:
    """One status line, never broken at the console's width: a pipe or a narrow COLUMNS keeps it greppable."""
    console.print(markup, highlight=False, soft_wrap=True)


def tell(markup: str) -> None:
    """One status line on stderr, never broken at the console's width (see :func:`say`)."""
    errors.print(markup, highlight=False, soft_wrap=True)


def warn(message: str, colour: str = "yellow") -> None:
    errors.print(f"[{colour}]warning:[/] {escape(message)}", highlight=False, soft_wrap=True)


class _Group(click.Group):
    """Turns the project's own errors into clean diagnostics at the command boundary."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except (icarus_lang.IcarusSyntaxError, icarus_lang.IcarusCheckError) as error:
            print_diagnostics(error.diagnostics)
            if getattr(error, "note", ""):
                tell(f"[dim]note: {escape(error.note)}[/]")
            sys.exit(1)
        except IcarusRuntimeError as error:
            if not print_runtime_error(error):
                abort(str(error))
            sys.exit(1)
        except IcarusError as error:
            abort(str(error))
        except OSError as error:
            abort(f"{getattr(error, 'filename', None) or ''}: {error.strerror or error}".lstrip(": "))
        except KeyboardInterrupt:  # outside a loop that handles it (training's says what it saved itself)
            tell(interrupted_message(ctx.invoked_subcommand))
            sys.exit(130)


RESUMED_BY_RERUN = ("experiment", "search")  # they save each run as it ends and reuse what is saved


def interrupted_message(command: str | None) -> str:
    """What Ctrl-C outside a command's own handling leaves, in the command's terms."""
    if command in RESUMED_BY_RERUN:
        return "[yellow]interrupted[/]; what was saved is kept, and rerunning the command resumes"
    if command == "train":  # before training, nothing is saved; after it, while the report prints, the model is
        return "[yellow]interrupted[/]; a model saved before it is kept, and --resume MODEL trains it on"
    return "[yellow]interrupted[/]"


def print_runtime_error(error: IcarusRuntimeError) -> bool:
    """A plan's runtime error on stderr as a diagnostic quoting its line, then its calling stack; False (nothing
    printed) if its plan file cannot be read."""
    quoted = _runtime_diagnostic(error)
    if quoted is None:
        return False
    errors.print(display.diagnostic(quoted), soft_wrap=True)
    errors.print(escape(error.trail), style="dim", highlight=False, soft_wrap=True)
    return True


def _runtime_diagnostic(error):
    """A runtime error as a diagnostic quoting its plan file's line, or None if that file cannot be read."""
    if error.span is None:
        return None
    try:
        return error.diagnostic(Path(error.span.file).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError):
        return None


def print_diagnostics(items) -> None:
    """Diagnostics on stderr (the first few of many), then how many errors and warnings there were."""
    from icarus_lang.errors import render_all

    shown, more = render_all(items)
    for d in shown:
        errors.print(display.diagnostic(d), soft_wrap=True)
    if more:
        tell(escape(more))
    count = {s: sum(d.severity == s for d in items) for s in ("error", "warning")}
    summary = ", ".join(f"{k:,} {s}{'s' * (k != 1)}" for s, k in count.items() if k)
    tell(f"[bold]{summary}[/]")


def print_warnings(program) -> None:
    """A loaded program's warnings, on stderr; the command goes on."""
    for d in program.warnings:
        errors.print(display.diagnostic(d), soft_wrap=True)


def warn_exploration(learner, cycles: int, window: int, start: int = 0) -> None:
    from icarus_lang.experiments.runner import exploration_warning

    warning = exploration_warning(learner, cycles, window, start)
    if warning:
        warn(warning)


def print_diagnostics_report(report, min_met: int) -> None:
    """The training diagnostics table and learning curve on stdout; the warnings on stderr."""
    from icarus_lang.learning.diagnostics_report import warnings

    console.print(display.choices_table(report))
    console.print(display.learning_curve(report), highlight=False)
    for warning in warnings(report, min_met):
        warn(warning, "bold yellow")


plan_file = click.argument("file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
min_met = click.option("--min-met", default=100, show_default=True, type=click.IntRange(0), metavar="N",
                       help="Warn about a choice point met fewer than N times in training.")


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(icarus_lang.__version__, prog_name="icarus")
def main() -> None:
    """Icarus: write skills as reactive plans, define agents by reward, train them with SHARSHA."""
    columns = os.environ.get("COLUMNS", "")
    if columns.isdigit() and int(columns) > 0:  # read again: a caller in this process may set it after import
        console.width = int(columns)
    elif not console.is_terminal and "COLUMNS" not in os.environ:
        console.width = PIPED_WIDTH  # rich would cut tables at 80 columns in a file or pipe
