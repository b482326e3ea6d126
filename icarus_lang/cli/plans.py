"""``icarus check`` and ``icarus show``: a plan file checked, and drawn as a tree (with a model's values)."""

from __future__ import annotations

import sys
from pathlib import Path

import click
from rich.markup import escape

import icarus_lang
from icarus_lang import display

from .app import (
    console,
    main,
    min_met,
    plan_file,
    print_diagnostics,
    print_diagnostics_report,
    print_warnings,
    warn,
)

world_option = click.option("--world", default="freeway", show_default=True, metavar="freeway|none|MODULE:FACTORY",
                            help="Check names against this world's sensors and actions ('none': plans and built-ins "
                                 "only; MODULE:FACTORY or path/to/file.py:FACTORY: a Python callable returning a "
                                 "World of yours).")
vocabulary_option = click.option("--vocabulary", "vocabulary_file", type=click.Path(exists=True, dir_okay=False),
                                 help="Check against sensors and actions declared in a TOML file instead.")
top_option = click.option("--top", metavar="PLAN",
                          help="The plan evaluated each cycle (default: the first in the file).")


def vocabulary(world: str, vocabulary_file: str | None):
    """The names a plan may use: a TOML vocabulary's, the freeway's, or none but the built-ins."""
    if vocabulary_file:
        from icarus_lang.world import load_vocabulary

        return load_vocabulary(vocabulary_file)
    if world == "freeway":
        from icarus_lang.freeway.vocabulary import freeway_vocabulary

        return freeway_vocabulary()
    if world == "none":
        return None
    from icarus_lang.world_loader import load_world

    return load_world(world).vocabulary


@main.command(short_help="Check a plan file; exit 1 with diagnostics.")
@plan_file
@world_option
@vocabulary_option
@top_option
def check(file: Path, world: str, vocabulary_file: str | None, top: str | None) -> None:
    """Check a plan file: syntax, names, arity, binding, reachability.

    Exits 0 when the file is clean, 1 with diagnostics (printed on stderr).
    """
    program = icarus_lang.load(file, vocabulary(world, vocabulary_file), top)
    if program.warnings:
        print_diagnostics(program.warnings)
        sys.exit(1)
    points = sum(1 for p in program.plans.values() if p.means and len(p.means.options) > 1)
    plans = len(program.plans)
    console.print(f"[green]ok[/] {file}: {plans} plan{'s' * (plans != 1)}, {points} choice point{'s' * (points != 1)}, "
                  f"top plan {program.top}", highlight=False)


@main.command(short_help="Draw the plan tree (and learned values).")
@plan_file
@world_option
@vocabulary_option
@top_option
@click.option("--model", "model_file", type=click.Path(exists=True, dir_okay=False),
              help="Show a trained model's value function at each option, and its training diagnostics.")
@min_met
def show(file: Path, world: str, vocabulary_file: str | None, top: str | None, model_file: str | None,
         min_met: int) -> None:
    """Print the plan hierarchy as a tree, choice points and their options marked."""
    program = icarus_lang.load(file, vocabulary(world, vocabulary_file), top)
    print_warnings(program)
    functions = model = None
    if model_file:
        from icarus_lang.models import load_model

        model = load_model(model_file, file)
        functions = model.functions
    console.print(display.plan_tree(program, functions))
    if functions:
        console.print(display.coefficients_table(program, functions))
    if model is not None:
        from icarus_lang.models import diagnostics_paths, load_diagnostics

        report = load_diagnostics(model_file)
        if report is None:
            console.print(f"[dim]no training diagnostics beside {escape(model_file)} "
                          f"(no {escape(diagnostics_paths(model_file)['choices'].name)})[/]", highlight=False)
        elif report.cycles != model.cycles:
            warn(f"the diagnostics beside {model_file} end at cycle {report.cycles:,}, the model at "
                 f"{model.cycles:,}: they belong to another training, not shown", "bold yellow")
        else:
            print_diagnostics_report(report, min_met)
