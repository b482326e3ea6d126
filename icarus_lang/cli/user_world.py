"""``icarus run`` and ``icarus train`` in a user's world (``--world module:factory``) instead of the freeway;
its training (:func:`train_in`) is a Gymnasium env's too (``gym.py``).

The agent loop is the library's (``icarus_lang/agent.py``); models, progress, the
coefficients table and the training diagnostics are the freeway's. What
differs: the behaviour table is the world-independent :class:`~icarus_lang.agent.Tally`
(each action's share, each reward feature's mean, reward per cycle and per
episode) instead of the freeway's metrics, and the run is checkpointed for
exact resume only if the world keeps its state (``state()`` and
``restore()``: ``agent_checkpoint.py``); otherwise ``--resume`` continues a
model's values in a new run of the world.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from pathlib import Path

import click
from rich.markup import escape

from icarus_lang import display

from .against import checked, compare
from .app import abort, console, print_diagnostics_report, print_warnings, tell, warn, warn_exploration
from .carried import fit_resumed, warn_if_empty, warn_rebinned
from .progress import progress
from .training_loop import continuing_diagnostics, diagnostics_picture, print_saved, train_with_progress

FREEWAY = "freeway"
WORLD_HELP = ("The world: the built-in freeway, SUMO traffic (sumo, sumo:high, sumo:CARS per mile per lane; "
              "pip install 'icarus-lang[sumo]'), or yours: a Python callable returning an icarus_lang.World, as "
              "module:factory (importable, the current folder first) or path/to/file.py:factory (given seed= if it "
              "takes one).")
world_option = click.option("--world", default=FREEWAY, show_default=True, metavar="freeway|sumo|MODULE:FACTORY",
                            help=WORLD_HELP)


def is_freeway(world: str) -> bool:
    return world == FREEWAY


def shipped_world(world: str) -> str:
    """``--world sumo`` with ``--density``: SUMO's ring at that density (``sumo:low``, ``sumo:high``, ``sumo:CARS``);
    ``sumo:CARS`` by one name for one ring (``sumo:8.0`` is ``sumo:low``), as the model records it."""
    from icarus_lang.errors import ConfigError
    from icarus_lang.world_loader import ring_density, shipped, sumo_density

    ctx = click.get_current_context()
    try:
        if world.startswith("sumo:") and shipped(world):
            return f"sumo:{ring_density(world)}"
        if world != "sumo" or ctx.get_parameter_source("density") is click.core.ParameterSource.DEFAULT:
            return world
        return f"sumo:{sumo_density(ctx.params['density'], '--density')}"
    except ConfigError as error:
        abort(str(error), 2 if world == "sumo" else 1)


def _names_ring(world: str, density: str | None) -> bool:
    """Whether ``density`` is the density of the SUMO ring ``world`` (``sumo:high`` and 25 are one ring)."""
    from icarus_lang.errors import ConfigError
    from icarus_lang.world_loader import sumo_density

    try:
        return density is not None and world == f"sumo:{sumo_density(density)}"
    except ConfigError:
        return False


def refuse_freeway_options(world: str, names: tuple[str, ...]) -> None:
    """A freeway option given for a user world is a mistake worth saying, not ignoring."""
    ctx = click.get_current_context()
    for name in names:
        if name == "density" and world.startswith("sumo:") and _names_ring(world, ctx.params.get("density")):
            continue  # the density the SUMO world is built at (shipped_world)
        if ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT:
            option = "--" + name.replace("_", "-")
            if name == "density" and world.startswith("sumo:"):
                abort(f"--density: --world {world} sets the ring's density already; give --world sumo --density "
                      f"{ctx.params.get('density')}, or --world sumo:{ctx.params.get('density')}", 2)
            carried = ctx.params.get("model_file") and "world" in ctx.params and all(  # the model's world, not the command's
                ctx.get_parameter_source(given) is click.core.ParameterSource.DEFAULT
                for given in ("world", "env_id", "binding_file") if given in ctx.params)
            hint = (f" (the world --model {ctx.params['model_file']} was trained in; add --world freeway to drive it "
                    "on the built-in freeway)") if carried else ""
            made = ("a Gymnasium env is set up by gymnasium.make and its binding" if world.startswith("--env")
                    else f"the world {world} is set up by its factory")
            abort(f"{option} sets up the freeway; {made}{hint}", 2)


def model_path(out_file: str | None, resume_file: str | None, reward_file: str, seed: int) -> Path:
    """Where ``icarus train`` saves the model, checked writable before training starts."""
    out = Path(out_file or resume_file or f"models/{Path(reward_file).stem}-seed{seed}.json")
    try:  # find out now, not after the training, that the model cannot be written there
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        abort(f"--out {out}: cannot create {out.parent}: {error.strerror or error}")
    if out.is_dir():
        abort(f"--out {out}: is a folder; give a file name such as {out / 'model.json'}")
    return out


def seed_or_resumed(seed: int | None, resumed) -> int:
    """``--seed``; without it the resumed model's (``resumed``, or None), so that ``--resume`` continues the run it
    came from where the world keeps its state (elsewhere the values train on in a new run of that seed); else 0."""
    if seed is not None:
        return seed
    return resumed.seed if resumed is not None else 0


def warn_replacing(out: Path, resume_file: str | None) -> None:
    """Once training is sure to start: a model at ``out`` that is not the one resumed is about to be lost."""
    if out.exists() and not (resume_file and out.resolve() == Path(resume_file).resolve()):
        warn(f"{out} exists and will be replaced by this run's model, with its checkpoint and diagnostics; "
             "give --out another file to keep it")


def new_tally(world):
    """The world's own tally if it has one (the SUMO world's adds the freeway's metrics), else every world's."""
    from icarus_lang.agent import Tally

    return world.tally() if hasattr(world, "tally") else Tally(world.reward_features)


def behaviour(tally, title: str):
    return display.metrics_table(tally.summary(), tally.definitions(), title)


def run(file: Path, world_spec: str, cycles: int, seed: int, window: int | None, trace: bool,
        model_file: str | None, reward_file: str | None) -> None:
    from icarus_lang.world_loader import load_world

    drive_world(file, load_world(world_spec, seed), world_spec, cycles, seed, window, trace, model_file, reward_file)


def drive_world(file: Path, world, label: str, cycles: int, seed: int, window: int | None, trace: bool,
                model_file: str | None, reward, window_starts=None) -> None:
    """``icarus run`` in a world already built: its behaviour (a Tally) over the window, or a trace.
    ``window_starts(cycle)`` is called before the window's first cycle."""
    from icarus_lang.agent import Agent

    if model_file:
        agent = Agent.load(model_file, world, program=file)
        warn_if_empty(agent.learner.functions, model_file)
        agent = agent.greedy()
    else:  # a fresh agent's greedy copy: the first applicable option, its reward measured
        agent = Agent(file, world, reward=reward).greedy()
    print_warnings(agent.program)
    tally, record_from = new_tally(world), cycles - window if window else 0
    try:
        if trace:
            console.print(display.TRACE_LEGEND, style="dim", highlight=False)
        with progress() as shown:
            task = shown.add_task("running", total=cycles, rate="") if not trace else None
            for cycle in range(cycles):
                if cycle == record_from and window_starts is not None:
                    window_starts(cycle)
                step = agent.step()
                if cycle >= record_from:
                    tally.record(step)
                if trace:
                    values = agent.learner.shown_values if agent.learner else None
                    console.print(display.stack_line(step.decision, values), soft_wrap=True, highlight=False)
                elif cycle % 500 == 499:
                    shown.update(task, completed=cycle + 1)
    except KeyboardInterrupt:
        tell(f"[yellow]interrupted after {agent.cycle:,} cycles[/]")
        console.print(behaviour(tally, f"behaviour over {tally.cycles:,} cycles"))
        sys.exit(130)
    console.print(behaviour(tally, f"{file.name} in {label}, seed {seed}: behaviour over {tally.cycles:,} cycles"))


def resume(file: Path, resume_file: str | None, settings, iterations: int, window: int | None):
    """The model resumed (or None) and what training starts from: (values, cycles trained, learner settings).

    ``window``: the window the exploration warning is about (None: the caller warns, once it knows the window).
    """
    from icarus_lang.models import load_model

    functions, start, learner, resumed = None, 0, settings.learner, None
    if resume_file:
        resumed = load_model(resume_file, file)
        functions, start, learner = resumed.functions, resumed.cycles, settings.learner_over(resumed.learner)
        warn_rebinned(functions, learner, resume_file)  # empty: said by fit_resumed, once the world is built
    if start >= iterations:
        abort(f"--iterations {iterations:,}: {resume_file} has trained {start:,} cycles already; "
              "--iterations is the number of cycles to train to, theirs included")
    if window is not None:
        warn_exploration(learner, iterations, window)
    return resumed, (functions, start, learner)


def start_training(agent, settings, where: str, iterations: int, start: int, window: int, out: Path,
                   resume_file: str | None, trained: int | None = None,
                   joined: str | None = "resume") -> tuple[int, int, Callable]:
    """What ``icarus train`` does in any world once its agent is built: say what the settings and the program
    need said, and record the diagnostics over the window, continuing a resumed model's. Returns (the run's
    cycles, window, what each save does to the report: ``training_loop.continuing_diagnostics``).

    ``start``: the model's cycles the run began from; ``trained``: the cycles trained by now, when an exact
    resume continues the run (the agent's own cycles from ``start``), else ``start``; ``joined``: the model whose
    diagnostics these join (by default the one resumed; None: none, the checkpoint's go on instead)."""
    from icarus_lang.learning.diagnostics import DiagnosticsSettings

    if "reward_centering" in settings.learner_keys and settings.learner.reward_centering and not agent.learner.continuing:
        warn(f"{settings.file}: reward_centering is not applied: {where} ends episodes, and there rewards are "
             "learned as they are (docs/worlds.md)")
    print_warnings(agent.program)
    trained = start if trained is None else trained
    cycles = iterations - start
    window = min(window, cycles)
    agent.record_diagnostics(DiagnosticsSettings(), cycles - window - agent.cycle)  # counted from now
    warn_replacing(out, resume_file)
    joined = resume_file if joined == "resume" else joined
    return cycles, window, continuing_diagnostics(joined, trained, iterations - window + 1, agent.report())


def _resumed_window(saved: dict, cycles: int, window: int) -> tuple[int, bool]:
    """The window of a run continued from its checkpoint to ``cycles`` of its own (``window``: asked for), and
    whether the behaviour the checkpoint recorded is in it. A window that starts neither where the checkpoint's
    did nor after its cycle is cut to start there: the checkpoint kept only its window's sums."""
    window = min(window, cycles)
    window_from, kept = cycles - window, saved["cycles"]
    if window_from == saved["window_from"]:
        return window, True
    if window_from < kept:
        warn(f"a window of {window:,} cycles would start at cycle {window_from + 1:,} of the run, but {saved['file']} "
             f"kept the behaviour of its window only as sums: the behaviour reported covers the {cycles - kept:,} "
             "cycles trained from now on")
        window = cycles - kept
    return window, False


@dataclasses.dataclass(frozen=True)
class Place:
    """Where ``icarus train`` trains beside the freeway: a ``--world`` of the user's, or a Gymnasium env."""

    name: str  #: said in messages: the --world as given, or the env's id
    key: str  #: the world of a checkpoint's identity (``agent_checkpoint.identity``)
    given: tuple[str | None, str | None]  #: (--world, --env), as ``carried.fit_resumed`` reads them
    build: Callable  #: the world of a seed
    described: dict  #: the model's ``world`` table, but its seed
    reward: Callable  #: the reward table the world of a seed trains by
    named_by: str  #: the file a model is named after without --out: the reward table (or an env's binding)
    label: str | None = None  #: the progress bar's (None: the reward table's name)
    reported: Callable | None = None  #: what to print after the behaviour, given the world and the window's tally
    option: str = "--world"  #: the option that gave the world, which errors of its state() name
    #: a world whose state() cannot be kept trains without checkpoints, with a warning (else: an error)
    checkpoints_optional: bool = False
    #: why a checkpoint of the run cannot go on exactly in the world of a seed (None: it can), asked before resuming
    cannot_resume: Callable | None = None


def train(file: Path, world_spec: str, reward_file: str, iterations: int, seed: int | None, window: int,
          out_file: str | None, resume_file: str | None, config: str | None, checkpoint: int, min_met: int,
          against: str | None = None) -> None:
    from icarus_lang.rewards import load_reward
    from icarus_lang.world_loader import load_world

    place = Place(world_spec, world_spec, (world_spec, None), lambda seed: load_world(world_spec, seed),
                  {"factory": world_spec}, lambda world: load_reward(reward_file, world.reward_features), reward_file)
    train_in(place, file, reward_file, iterations, seed, window, out_file, resume_file, config, checkpoint, min_met,
             against)


def train_in(place: Place, file: Path, reward_file: str | None, iterations: int, seed: int | None, window: int,
             out_file: str | None, resume_file: str | None, config: str | None, checkpoint: int, min_met: int,
             against: str | None = None) -> None:
    """``icarus train`` in ``place``: checkpointed for exact resume where the world and its tally keep their state."""
    from icarus_lang import agent_checkpoint
    from icarus_lang.agent import Agent, applied_settings
    from icarus_lang.checkpoint import remove_leftovers, state_path
    from icarus_lang.errors import ConfigError
    from icarus_lang.models import save_diagnostics, save_model
    from icarus_lang.settings import load_settings
    from icarus_lang.world import keeps_state

    settings = load_settings(config, ("learner",))
    resumed, (functions, start, learner) = resume(file, resume_file, settings, iterations, None)
    seed = seed_or_resumed(seed, resumed)
    world = place.build(seed)
    if resumed is not None:  # refused if none of its values fits: a model of another skill is not overwritten
        functions = fit_resumed(resumed, resume_file, file, world, place.given)
    reward = place.reward(world)
    out = model_path(out_file, resume_file, place.named_by, seed)
    remove_leftovers(out)
    tally = new_tally(world)
    world_keeps, tally_keeps = keeps_state(world), keeps_state(tally)
    keeps = world_keeps and tally_keeps
    if world_keeps and not tally_keeps:
        warn(f"{place.name} keeps its state, but its tally() gives a {type(tally).__name__} without state() and "
             "restore(): the run is not checkpointed for exact resume (docs/worlds.md, \"Checkpoints\")")
    identity = agent_checkpoint.identity(file, reward.weights, applied_settings(learner, world), seed,
                                         place.key) if keeps else None
    saved, why_not = agent_checkpoint.load(resume_file, identity, resumed.cycles) if keeps and resume_file \
        else (None, None)
    if saved is not None and place.cannot_resume is not None:
        why_not = place.cannot_resume(seed, saved)
        saved = None if why_not else saved
    if resume_file and saved is None:
        why = f"{why_not}: " if why_not else ""
        keeps_none = "" if keeps else f" ({place.name if not world_keeps else 'its tally'} keeps no state: " \
                                      "docs/worlds.md, \"Checkpoints\")"
        warn(f"{why}{resume_file}'s values train on in a new run of {place.name}, not as one uninterrupted "
             f"run{keeps_none}")
    if resumed is not None and resumed.reward.get("weights") != reward.weights:
        warn(f"{resume_file} was trained on other reward weights than {reward_file or place.named_by}'s")
    given = click.get_current_context().get_parameter_source("window") is not click.core.ParameterSource.DEFAULT
    asked = window if saved is None or given else saved["window"]  # without --window, the checkpoint's
    if saved is not None:  # the run goes on from its checkpoint: from where it began, with what it recorded
        if saved["start"] + saved["cycles"] >= iterations:
            abort(f"--iterations {iterations:,}: {saved['file']} has trained {saved['start'] + saved['cycles']:,} "
                  "cycles already; --iterations is the number of cycles to train to, theirs included")
        start, functions = saved["start"], None
        window, recorded = _resumed_window(saved, iterations - start, asked)
    agent = Agent(file, world, reward=reward, learner=learner, seed=seed, functions=functions, cycle=start)
    policies = checked(against, [agent.program])
    warn_exploration(learner, iterations - start, window, start)  # of the window this run reports
    if saved is not None:
        agent_checkpoint.restore(agent, tally, saved, diagnostics=False)
        tell(f"[dim]resuming exactly from {escape(str(saved['file']))} at cycle "  # said once it is so
             f"{saved['start'] + saved['cycles']:,}: the run goes on as one uninterrupted run would[/]")
        if not recorded:
            tally = new_tally(world)  # its window starts after the checkpoint: nothing recorded yet is in it
    trained = start + agent.cycle
    # The checkpoint's diagnostics go on as the run's, or those resumed are joined to those beside the model.
    restorable = saved is not None and agent_checkpoint.diagnostics_continue(
        saved, iterations - start - min(window, iterations - start))
    cycles, window, continuing = start_training(agent, settings, place.name, iterations, start, window, out,
                                                resume_file, trained, None if restorable else "resume")
    if restorable:
        agent_checkpoint.restore_diagnostics(agent, saved)
    described = {**place.described, "seed": seed}
    where = agent_checkpoint.Where(start, 0, asked, cycles - window)
    resumed_here = resume_file is not None and out.resolve() == Path(resume_file).resolve()  # a model already at out

    def title() -> str:
        return f"{reward.name} in {place.name}, seed {seed}: {agent.learner.cycle:,} cycles"

    checkpointed = [keeps]

    def save(picture: bool = False):
        model = agent.model(described, tally.summary())
        if not checkpointed[0]:  # a checkpoint there is another run's, older than this model: not to be resumed
            state_path(out).unlink(missing_ok=True)
        else:  # the checkpoint first: if killed between the two, it is the newer, and resuming uses it
            try:
                agent_checkpoint.save(agent, tally, identity, dataclasses.replace(where, cycles=agent.cycle), out,
                                      place.option)
            except ConfigError as error:  # the world's state() failed late: go on without checkpoints
                checkpointed[0] = False
                state_path(out).unlink(missing_ok=True)  # an older one would not match the model
                warn(f"{error} at cycle {start + agent.cycle:,}: the run goes on without checkpoints, and --resume "
                     "will train its values on in a new run")
        save_model(model, out)
        report = continuing(agent.report())
        save_diagnostics(report, out, diagnostics_picture(report, title()) if picture else None)
        return model, report, title()

    if keeps:  # a world whose state cannot be saved is said before the first cycle, not at the first checkpoint
        try:
            agent_checkpoint.check_state(agent, tally, place.option)
        except ConfigError as error:
            if not place.checkpoints_optional:
                raise
            keeps = checkpointed[0] = False
            warn(f"{error}: the run is not checkpointed, and --resume will train its values on in a new run")

    def step() -> float | None:
        done = agent.step()
        if done.cycle > cycles - window:
            tally.record(done)
        return done.reward

    model, report, _ = train_with_progress(step, lambda: start + agent.cycle, start=trained, iterations=iterations,
                                           label=place.label or reward.name, save=save, checkpoint=checkpoint, out=out,
                                           resumed_here=resumed.cycles if resumed_here else None,
                                           resume_says="continue the run" if keeps else "train its values on")
    console.print(display.coefficients_table(agent.program, model.functions, top=6))
    console.print(behaviour(tally, f"{reward.name}, behaviour over the last {window:,} cycles"))
    print_diagnostics_report(report, min_met)
    if place.reported is not None:
        place.reported(world, tally)
    compare(policies, plan=file, new_world=lambda: place.build(seed), seed=seed, reward=reward,
            cycles=cycles, window=window, trained=tally.reward_sum / tally.cycles, out=out,
            trained_return=tally.summary().get("return"))
    print_saved(out, model)
