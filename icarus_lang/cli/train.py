"""``icarus train``: SHARSHA trains a driver from a reward table; the model, its checkpoint and diagnostics saved.

The library runs the training (``icarus_lang/freeway/train.py``) and writes
the files; this command adds the progress, the checkpoints every N cycles,
Ctrl-C at the end of a cycle, and what is printed.
"""

from __future__ import annotations

from pathlib import Path

import click
from rich.markup import escape

import icarus_lang
from icarus_lang import display

from . import user_world
from .against import against_option, checked, compare
from .app import (
    abort,
    console,
    main,
    min_met,
    plan_file,
    print_diagnostics_report,
    print_warnings,
    tell,
    warn,
    warn_exploration,
)
from .carried import fit_model, freeway_for, warn_rebinned
from .gym import gym_options, one_world, train_gym
from .training_loop import continuing_diagnostics, diagnostics_picture, print_saved, train_with_progress
from .user_world import is_freeway, model_path, refuse_freeway_options, shipped_world, warn_replacing, world_option


@main.command(short_help="Train a driver (or a skill in your world) from a reward table.")
@plan_file
@click.option("--reward", "reward_file", type=click.Path(exists=True, dir_okay=False),
              help="The agent: a reward weight table (rewards/*.toml); with --env, default the binding's.")
@click.option("--iterations", "--cycles", "iterations", default=32_000, show_default=True, type=click.IntRange(1),
              help="Training cycles in all (with --resume, the model's included); --cycles says the same, as run and experiment spell it.")
@click.option("--density", metavar="low|high|N",
              help="Traffic density. Default: the --config file's [freeway] density, else low; with --resume "
                   "and no --config, the density of the freeway the model was trained in, whose other settings "
                   "it keeps either way.")
@click.option("--seed", type=click.IntRange(0),
              help="Fixes traffic, start and exploration. Default: 0; with --resume, the resumed model's.")
@click.option("--window", default=20_000, show_default=True, type=click.IntRange(1),
              help="Report behaviour over the last N cycles (the paper: 20,000 of 32,000).")
@click.option("--out", "out_file", type=click.Path(dir_okay=False), metavar="MODEL",
              help="Where to save the model (default: the --resume model, else models/<reward>-seed<seed>.json); "
                   "its checkpoint goes beside it as MODEL.state.json.")
@click.option("--resume", "resume_file", type=click.Path(dir_okay=False), metavar="MODEL",
              help="Continue training a saved model (of this plan file, or an earlier version of it: what carries over "
                   "is printed) to --iterations cycles in all: exactly as "
                   "one uninterrupted run, from its checkpoint, if the settings are the same; otherwise its "
                   "values in a new run of the world.")
@click.option("--config", type=click.Path(exists=True, dir_okay=False),
              help="TOML file with [freeway] and [learner] settings (with --world or --env: [learner] only).")
@click.option("--checkpoint", default=4_000, show_default=True, type=click.IntRange(0),
              help="Save the model and its checkpoint every N cycles (0: only at the end).")
@min_met
@against_option
@world_option
@gym_options
def train(file: Path, reward_file: str | None, iterations: int, density: str | None, seed: int | None, window: int,
          out_file: str | None, resume_file: str | None, config: str | None, checkpoint: int, min_met: int,
          against: str | None, world: str, env_id: str | None, binding_file: str | None) -> None:
    """Train a driver (or a skill in your world, --world) with SHARSHA from a reward table, save the model,
    report what it learned.

    Beside the model go its training diagnostics (docs/learning.md, "Diagnostics"):
    MODEL.choices.csv, .curve.csv, .flips.csv and the picture MODEL.diagnostics.png.
    """
    checked(against)  # the policies' names first; whether the skill has their options, once it is loaded
    if env_id or binding_file:  # a Gymnasium env (docs/gymnasium.md)
        one_world(world)
        refuse_freeway_options(f"--env {env_id or ''}".strip(), ("density",))
        return train_gym(file, env_id, binding_file, reward_file, iterations, seed, window, out_file, resume_file,
                         config, checkpoint, min_met, against)
    if reward_file is None:
        abort("missing option --reward: the reward weight table to train by (rewards/*.toml)", 2)
    world = shipped_world(world)
    if not is_freeway(world):
        refuse_freeway_options(world, ("density",))
        return user_world.train(file, world, reward_file, iterations, seed, window, out_file, resume_file,
                                config, checkpoint, min_met, against)
    from icarus_lang import checkpoint as checkpoints
    from icarus_lang.freeway.features import FEATURES, METRICS
    from icarus_lang.freeway.train import Training
    from icarus_lang.freeway.world import FreewayWorld
    from icarus_lang.models import save_diagnostics, save_model
    from icarus_lang.rewards import load_reward
    from icarus_lang.settings import load_settings

    reward = load_reward(reward_file, FEATURES)
    settings = load_settings(config, ("freeway", "learner"))
    resume = checkpoints.read_resume(resume_file, file) if resume_file else None
    if seed is None:  # the resumed run's, so that it continues; else 0
        seed = checkpoints.resumed_seed(resume) if resume else 0
    trained = checkpoints.resumed_freeway(resume, resume_file) if resume and config is None else None
    freeway = freeway_for(settings, trained, density)
    if resume and resume.model:
        from icarus_lang.freeway.vocabulary import freeway_vocabulary

        fit_model(resume.model, icarus_lang.load(file, freeway_vocabulary()), file, resume_file)
    learner = settings.learner_over(checkpoints.resumed_learner(resume)) if resume else settings.learner
    if resume and resume.model:
        warn_rebinned(resume.model.functions, learner, resume_file)
    out = model_path(out_file, resume_file, reward_file, seed)
    checkpoints.remove_leftovers(out)
    identity = checkpoints.identity(file, reward, freeway, learner, seed)
    base, state = None, None  # the model resumed, and the checkpoint it continues exactly
    if resume:
        resume = checkpoints.match(resume, identity)
        if resume.warning:
            warn(resume.warning)
        base, state = resume.model, resume.state
    start = state["cycles"] if state else base.cycles if base else 0
    if start >= iterations:
        abort(f"--iterations {iterations:,}: {resume_file} has trained {start:,} cycles already; "
              "--iterations is the number of cycles to train to, theirs included")
    if state is not None:
        given = click.get_current_context().get_parameter_source("window") is not click.core.ParameterSource.DEFAULT
        window = checkpoints.resumed_window(state, iterations, window if given else None)
    begun = 0 if state is not None else start  # where this run's cycles, and its window, count from
    training = Training(file, reward=reward, freeway=freeway, learner=learner, seed=seed, cycles=iterations,
                        window=window, resume=base, state=state)
    if state is not None:  # said once the checkpoint is restored: a damaged one is an error, not an exact resume
        tell(f"[dim]resuming exactly from {escape(str(checkpoints.state_path(resume_file)))} at cycle "
             f"{start:,}: the run goes on as one uninterrupted run would[/]")
    policies = checked(against, [training.drive.interpreter.program])
    warn_exploration(learner, iterations - begun, window, begun)  # once the plan and the policies are sound
    # The last cycles of this process's that the fixed policies are compared over.
    compared = min(training.window, iterations - start)
    earned = [0.0]
    warn_replacing(out, resume_file)
    # Diagnostics restored from the checkpoint are the whole run's already; others join those beside the model.
    continuing = continuing_diagnostics(None if training.diagnostics_restored else resume_file, start,
                                        iterations - training.window + 1, training.report())
    print_warnings(training.drive.interpreter.program)
    resumed_here = start if resume_file and out.resolve() == Path(resume_file).resolve() else None  # one at out

    def title() -> str:
        return f"{reward.name}, seed {seed}, {freeway.density:g} cars/mile/lane: {training.learner.cycle:,} cycles"

    def save(picture: bool = False):
        """The checkpoint first (if killed between the two, it is the newer, and resuming uses it), the model,
        its diagnostics; the picture (a second or so to draw) last, and not at checkpoints."""
        model = training.model()
        checkpoints.save_state(training, identity, checkpoints.state_path(out))
        save_model(model, out)
        report = continuing(training.report())
        save_diagnostics(report, out)
        if picture:
            save_diagnostics(report, out, diagnostics_picture(report, title()))
        return model, report, title()

    def step() -> float:
        done = training.step()
        if training.cycle > iterations - compared:
            earned[0] += done.reward
        return done.reward

    model, report, _ = train_with_progress(step, lambda: training.cycle, start=start, iterations=iterations,
                                           label=reward.name, save=save, checkpoint=checkpoint, out=out,
                                           resumed_here=resumed_here)
    program = training.drive.interpreter.program
    console.print(display.coefficients_table(program, model.functions, top=6))
    console.print(display.metrics_table(training.drive.metrics.summary(), METRICS,
                                        f"{reward.name}, behaviour over the last {min(window, iterations):,} cycles"))
    print_diagnostics_report(report, min_met)
    # They drive as many cycles as the run's world did: an exact resume's began where its run did, at cycle 0 or,
    # for a run begun from a model, at that model's cycles.
    driven = training.world.cycle - training.world.warmup_cycles
    compare(policies, plan=file, new_world=lambda: FreewayWorld(freeway, seed), seed=seed, reward=reward,
            cycles=driven, window=compared, trained=earned[0] / compared, out=out)
    print_saved(out, model)
