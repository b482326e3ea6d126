"""``icarus check`` and ``icarus show``: a plan file checked, and drawn as a tree (with a model's values)."""

from __future__ import annotations

import contextlib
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
    say,
    warn,
)
from .carried import in_trained_world, trained_in, trained_on
from .gym import env_vocabulary, gym_options

WORLD_HELP = ("Check names against this world's sensors and actions ('none': plans and built-ins only; sumo, "
              "sumo:high, sumo:CARS: SUMO's ring; MODULE:FACTORY or path/to/file.py:FACTORY: a Python callable "
              "returning a World of yours).")
world_option = click.option("--world", default="freeway", show_default=True,
                            metavar="freeway|none|sumo|MODULE:FACTORY",
                            help=WORLD_HELP)
vocabulary_option = click.option("--vocabulary", "vocabulary_file", type=click.Path(exists=True, dir_okay=False),
                                 help="Check against sensors and actions declared in a TOML file instead.")
top_option = click.option("--top", metavar="PLAN",
                          help="The plan evaluated each cycle (default: the first in the file).")


def vocabulary(world: str, vocabulary_file: str | None):
    """The names a plan may use: a TOML vocabulary's, the freeway's, or none but the built-ins."""
    if vocabulary_file:
        from icarus_lang.world import load_vocabulary

        return load_vocabulary(vocabulary_file)
    from icarus_lang.world_loader import load_world, ring_density, shipped

    if world == "freeway" or shipped(world):
        from icarus_lang.freeway.vocabulary import freeway_vocabulary

        if world != "freeway" and ":" in world:
            ring_density(world)  # a density SUMO's ring cannot have is refused as running there would be
        return freeway_vocabulary()  # SUMO's ring has the freeway's names: checking needs no SUMO
    if world == "none":
        return None
    return load_world(world).vocabulary


def one_vocabulary(world: str | None, vocabulary_file: str | None) -> None:
    """A usage error for --world (given) and --vocabulary together: each names the sensors and actions."""
    if world is not None and vocabulary_file:
        raise click.UsageError(f"--world {world} and --vocabulary {vocabulary_file} each name the sensors and "
                               "actions to check against: give one of them")


@main.command(short_help="Check a plan file; exit 1 with diagnostics.")
@plan_file
@world_option
@vocabulary_option
@top_option
@gym_options
def check(file: Path, world: str, vocabulary_file: str | None, top: str | None, env_id: str | None,
          binding_file: str | None) -> None:
    """Check a plan file: syntax, names, arity, binding, reachability.

    Exits 0 when the file is clean, 1 with diagnostics (printed on stderr).
    """
    given = click.get_current_context().get_parameter_source("world") is not click.core.ParameterSource.DEFAULT
    one_vocabulary(world if given else None, vocabulary_file)
    if env_id or binding_file:  # the names a binding gives a Gymnasium env (docs/gymnasium.md)
        names = env_vocabulary(env_id, binding_file, world, vocabulary_file)
    else:
        names = vocabulary(world, vocabulary_file)
    program = icarus_lang.load(file, names, top)
    if program.warnings:
        print_diagnostics(program.warnings)
        sys.exit(1)
    points = sum(1 for p in program.plans.values() if p.means and len(p.means.options) > 1)
    plans = len(program.plans)
    say(f"[green]ok[/] {escape(str(file))}: {plans} plan{'s' * (plans != 1)}, {points} choice point{'s' * (points != 1)}, "
        f"top plan {program.top}")


@main.command(short_help="Draw the plan tree (and learned values).")
@click.argument("file", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--world", metavar="freeway|none|sumo|MODULE:FACTORY",
              help=f"{WORLD_HELP} Default: freeway, or with --model the world the model was trained in.")
@vocabulary_option
@top_option
@gym_options
@click.option("--model", "model_file", type=click.Path(exists=True, dir_okay=False),
              help="Show a trained model's value function at each option, and its training diagnostics; "
                   "without FILE, on the plan file it was trained on.")
@min_met
def show(file: Path | None, world: str | None, vocabulary_file: str | None, top: str | None, env_id: str | None,
         binding_file: str | None, model_file: str | None, min_met: int) -> None:
    """Print the plan hierarchy of FILE as a tree, choice points and their options marked.

    With --model: in the world the model was trained in (unless --world, --vocabulary,
    --env or --binding says another); without FILE, on the plan file it was trained on.
    """
    if file is None and model_file is None:
        raise click.UsageError("give a plan FILE, or --model MODEL for the plan it was trained on")
    one_vocabulary(world, vocabulary_file)
    noted = contextlib.nullcontext()
    if model_file is not None and world is None and not (vocabulary_file or env_id or binding_file):
        if file is None:  # the plan file and the world it was trained on
            file, (world, env_id, binding_file) = trained_on(model_file)
        else:
            world, env_id, binding_file = trained = trained_in(model_file)
            noted = in_trained_world(model_file, trained)  # the plan given may be another world's
    world = world or "freeway"
    if env_id or binding_file:  # the names a binding gives a Gymnasium env (docs/gymnasium.md)
        names = env_vocabulary(env_id, binding_file, world, vocabulary_file)
    else:
        names = vocabulary(world, vocabulary_file)
    with noted:
        program = icarus_lang.load(file, names, top)
    print_warnings(program)
    functions = model = None
    if model_file:
        from icarus_lang.models import load_model

        from .carried import fit_model

        model = load_model(model_file, file)
        fit_model(model, program, file, model_file)
        functions = model.functions
    console.print(display.plan_tree(program, functions))
    if functions:
        console.print(display.coefficients_table(program, functions))
    if model is not None:
        from icarus_lang.models import diagnostics_paths, load_diagnostics

        report = load_diagnostics(model_file)
        if report is None:
            say(f"[dim]no training diagnostics beside {escape(model_file)} "
                f"(no {escape(diagnostics_paths(model_file)['choices'].name)})[/]")
        elif report.cycles != model.cycles:
            warn(f"the diagnostics beside {model_file} end at cycle {report.cycles:,}, the model at "
                 f"{model.cycles:,}: they belong to another training, not shown", "bold yellow")
        else:
            print_diagnostics_report(report, min_met)
