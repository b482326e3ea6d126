"""``icarus run``: a plan (or a trained model) drives the freeway; its behaviour, a trace, or a live view."""

from __future__ import annotations

import contextlib
import sys
import time
from pathlib import Path

import click
from click.core import ParameterSource

import icarus_lang
from icarus_lang import display

from . import user_world
from .app import abort, console, main, print_warnings, tell
from .carried import fit_model, freeway_for, in_trained_world, trained_freeway, trained_in, trained_on
from .gym import gym_options, one_world, run_gym
from .progress import progress
from .user_world import is_freeway, refuse_freeway_options, shipped_world, world_option


@main.command(short_help="Drive the freeway (or your world) with a plan (or a trained model).")
@click.argument("file", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--density", metavar="low|high|N",
              help="Traffic density: a named scenario or cars per mile per lane. Default: the --config file's "
                   "[freeway] density, else low; with --model and no --config, the density of the freeway the "
                   "model was trained in, whose other settings it keeps either way.")
@click.option("--cycles", default=32_000, show_default=True, type=click.IntRange(1), help="Cycles to run (0.2 s each).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(0),
              help="Fixes traffic and the agent's start: same seed, same run.")
@click.option("--window", type=click.IntRange(1), metavar="N",
              help="Report metrics over the last N cycles (default: all).")
@click.option("--config", type=click.Path(exists=True, dir_okay=False), help="TOML file with [freeway] settings.")
@click.option("--trace", is_flag=True, help="Print each cycle's action and calling stack.")
@click.option("--watch", is_flag=True, help="Draw the road and the calling stack live.")
@click.option("--speed", default=1.0, show_default=True, type=click.FloatRange(0.01, 1000),
              help="With --watch: simulated seconds per second.")
@click.option("--model", "model_file", type=click.Path(exists=True, dir_okay=False),
              help="Drive with a trained model: greedy choices by learned value, learning off; without FILE, "
                   "on the plan file and in the world it was trained on.")
@world_option
@gym_options
@click.option("--reward", "reward_file", type=click.Path(exists=True, dir_okay=False),
              help="With --world MODULE:FACTORY: also report this reward table's reward per cycle and per episode "
                   "(with --env: instead of the binding's).")
def run(file: Path | None, density: str | None, cycles: int, seed: int, window: int | None, config: str | None,
        trace: bool, watch: bool, speed: float, model_file: str | None, world: str, env_id: str | None,
        binding_file: str | None, reward_file: str | None) -> None:
    """Drive the freeway (or a world of yours, --world) with a plan file and report behaviour.

    Without --model the first applicable option is taken at every choice
    point; with one, the option of highest learned value. A world of yours
    reports each action's share of the cycles and each reward feature's mean.
    With --model: in the world the model was trained in (unless --world, --env or
    --binding says another); without FILE, on the plan file it was trained on.
    """
    if file is None and model_file is None:
        raise click.UsageError("give a plan FILE, or --model MODEL for the plan it was trained on")
    given = click.get_current_context().get_parameter_source("world") is not ParameterSource.DEFAULT
    noted = contextlib.nullcontext()
    if model_file is not None and not (given or env_id or binding_file):  # in the world it was trained in
        if file is None:
            file, trained = trained_on(model_file)
        else:
            trained = trained_in(model_file)
            noted = in_trained_world(model_file, trained)  # the plan given may be another world's
        world, env_id, binding_file = trained[0] or world, trained[1], trained[2]
        if world.startswith("sumo:") and density is not None:  # the ring at --density, as --world sumo takes it
            world = "sumo"
    with noted:
        if env_id or binding_file:  # a Gymnasium env (docs/gymnasium.md)
            one_world(world)
            refuse_freeway_options(f"--env {env_id or ''}".strip(), ("density", "config", "watch", "speed"))
            return run_gym(file, env_id, binding_file, reward_file, cycles, seed, window, trace, model_file)
        world = shipped_world(world)
        if not is_freeway(world):
            refuse_freeway_options(world, ("density", "config", "watch", "speed"))
            return user_world.run(file, world, cycles, seed, window, trace, model_file, reward_file)
        if reward_file:
            abort("--reward: the freeway reports its behaviour metrics; a reward table is for --world MODULE:FACTORY "
                  "(or icarus train)", 2)
        from icarus_lang.freeway.features import METRICS
        from icarus_lang.freeway.run import Drive
        from icarus_lang.freeway.world import FreewayWorld
        from icarus_lang.settings import load_settings

        if watch and not console.is_terminal:  # a live view redrawn in place would only pile up frames in a file
            abort("--watch draws a live view and needs a terminal, but the output is not one; "
                  "use --trace for a plain log of every cycle, or leave --watch out for the metrics", 2)
        model = trained = None
        if model_file:
            from icarus_lang.models import load_model

            model = load_model(model_file, file)
            trained = trained_freeway(model, model_file) if config is None else None
        settings = freeway_for(load_settings(config, ("freeway",)), trained, density)
        world = FreewayWorld(settings, seed)
        program = icarus_lang.load(file, world.vocabulary)
        print_warnings(program)
        learner = None
        if model is not None:
            from icarus_lang.freeway.train import evaluation_learner

            fit_model(model, program, file, model_file)
            learner = evaluation_learner(model, world, seed)
        drive = Drive(program, world, record_from=cycles - window if window else 0, learner=learner)
        try:
            if watch:
                _watch(drive, cycles, speed)
            elif trace:
                console.print(display.TRACE_LEGEND, style="dim", highlight=False)
                for _ in range(cycles):
                    step = drive.step()
                    values = learner.shown_values if learner else None
                    console.print(display.stack_line(step.decision, values), soft_wrap=True, highlight=False)
            else:
                with progress() as shown:
                    task = shown.add_task("driving", total=cycles, rate="")
                    started = time.perf_counter()
                    for cycle in range(cycles):
                        drive.step()
                        if cycle % 500 == 499:
                            rate = (cycle + 1) / (time.perf_counter() - started)
                            shown.update(task, completed=cycle + 1, rate=f"{rate:,.0f} cycles/s")
        except KeyboardInterrupt:
            tell(f"[yellow]interrupted after {drive.cycle:,} cycles[/]")
            console.print(display.metrics_table(drive.metrics.summary(), METRICS,
                                                f"behaviour over {drive.metrics.cycles:,} cycles"))
            sys.exit(130)
        title = (f"{file.name}, density {settings.density:g} cars/mile/lane ({settings.traffic_cars} cars), seed {seed}: "
                 f"behaviour over {drive.metrics.cycles:,} cycles")
        console.print(display.metrics_table(drive.metrics.summary(), METRICS, title))


def _watch(drive, cycles: int, speed: float) -> None:
    from rich.live import Live

    from icarus_lang.freeway.view import dashboard

    width = max(40, min(console.width - 12, 120))
    delay = drive.world.settings.dt / speed

    def values():
        return drive.learner.shown_values if drive.learner else None

    step = drive.step()
    with Live(dashboard(drive.world, step, drive.metrics, width, values()), console=console,
              refresh_per_second=20, screen=False) as live:
        for _ in range(cycles - 1):
            started = time.perf_counter()
            step = drive.step()
            live.update(dashboard(drive.world, step, drive.metrics, width, values()))
            time.sleep(max(0.0, delay - (time.perf_counter() - started)))
