"""The ``icarus`` command: parses options, calls the library, renders with rich.

User errors (a bad plan file, a bad option) print a clean message on stderr
and exit non-zero; only a genuine crash shows a Python traceback.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time
from pathlib import Path

import click
from rich.console import Console
from rich.markup import escape

import icarus_lang
from icarus_lang import display
from icarus_lang.errors import IcarusError

console = Console()
errors = Console(stderr=True)

WORLDS = ("freeway", "none")
PIPED_WIDTH = 1000  # columns of output to a file or pipe: tables at their natural width (COLUMNS still wins)


def abort(message: str, code: int = 1) -> None:
    errors.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    sys.exit(code)


class _Group(click.Group):
    """Turns the project's own errors into clean diagnostics at the command boundary."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except icarus_lang.IcarusSyntaxError as error:
            errors.print(display.diagnostic(error.diagnostic), soft_wrap=True)
            sys.exit(1)
        except icarus_lang.IcarusCheckError as error:
            _print_diagnostics(error.diagnostics)
            sys.exit(1)
        except IcarusError as error:
            abort(str(error))
        except OSError as error:
            abort(f"{getattr(error, 'filename', None) or ''}: {error.strerror or error}".lstrip(": "))
        except KeyboardInterrupt:  # commands that save as they go (experiment, search) keep what they saved
            errors.print("[yellow]interrupted[/]; what was saved is kept, and rerunning the command resumes")
            sys.exit(130)


def _print_diagnostics(items) -> None:
    from icarus_lang.errors import render_all

    shown, more = render_all(items)
    for d in shown:
        errors.print(display.diagnostic(d), soft_wrap=True)
    if more:
        errors.print(more, highlight=False)
    count = {s: sum(d.severity == s for d in items) for s in ("error", "warning")}
    summary = ", ".join(f"{k:,} {s}{'s' * (k != 1)}" for s, k in count.items() if k)
    errors.print(f"[bold]{summary}[/]")


def _vocabulary(world: str, vocabulary_file: str | None):
    if vocabulary_file:
        from icarus_lang.world import load_vocabulary

        return load_vocabulary(vocabulary_file)
    if world == "freeway":
        from icarus_lang.freeway.vocabulary import freeway_vocabulary

        return freeway_vocabulary()
    return None


_plan_file = click.argument("file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
_world = click.option("--world", type=click.Choice(WORLDS), default="freeway", show_default=True,
                      help="Check names against this world's sensors and actions ('none': plans and built-ins only).")
_vocabulary_file = click.option("--vocabulary", "vocabulary_file", type=click.Path(exists=True, dir_okay=False),
                                help="Check against sensors and actions declared in a TOML file instead.")
_top = click.option("--top", metavar="PLAN", help="The plan evaluated each cycle (default: the first in the file).")
_min_met = click.option("--min-met", default=100, show_default=True, type=click.IntRange(0), metavar="N",
                        help="Warn about a choice point met fewer than N times in training.")


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(icarus_lang.__version__, prog_name="icarus")
def main() -> None:
    """Icarus: write skills as reactive plans, define agents by reward, train them with SHARSHA."""
    if not console.is_terminal and "COLUMNS" not in os.environ:
        console.width = PIPED_WIDTH  # rich would cut tables at 80 columns in a file or pipe


@main.command(short_help="Check a plan file; exit 1 with diagnostics.")
@_plan_file
@_world
@_vocabulary_file
@_top
def check(file: Path, world: str, vocabulary_file: str | None, top: str | None) -> None:
    """Check a plan file: syntax, names, arity, binding, reachability.

    Exits 0 when the file is clean, 1 with diagnostics (printed on stderr).
    """
    program = icarus_lang.load(file, _vocabulary(world, vocabulary_file), top)
    if program.warnings:
        _print_diagnostics(program.warnings)
        sys.exit(1)
    points = sum(1 for p in program.plans.values() if p.means and len(p.means.options) > 1)
    plans = len(program.plans)
    console.print(f"[green]ok[/] {file}: {plans} plan{'s' * (plans != 1)}, {points} choice point{'s' * (points != 1)}, "
                  f"top plan {program.top}", highlight=False)


@main.command(short_help="Draw the plan tree (and learned values).")
@_plan_file
@_world
@_vocabulary_file
@_top
@click.option("--model", "model_file", type=click.Path(exists=True, dir_okay=False),
              help="Show a trained model's value function at each option, and its training diagnostics.")
@_min_met
def show(file: Path, world: str, vocabulary_file: str | None, top: str | None, model_file: str | None,
         min_met: int) -> None:
    """Print the plan hierarchy as a tree, choice points and their options marked."""
    program = icarus_lang.load(file, _vocabulary(world, vocabulary_file), top)
    for d in program.warnings:
        errors.print(display.diagnostic(d), soft_wrap=True)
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
            errors.print(f"[bold yellow]warning:[/] the diagnostics beside {escape(model_file)} end at cycle "
                         f"{report.cycles:,}, the model at {model.cycles:,}: they belong to another training, "
                         "not shown", highlight=False, soft_wrap=True)
        else:
            _print_diagnostics_report(report, min_met)


@main.command(short_help="Drive the freeway with a plan (or a trained model).")
@_plan_file
@click.option("--density", default="low", show_default=True, metavar="low|high|N",
              help="Traffic density: a named scenario or cars per mile per lane.")
@click.option("--cycles", default=32_000, show_default=True, type=click.IntRange(1), help="Cycles to run (0.2 s each).")
@click.option("--seed", default=0, show_default=True, type=int, help="Fixes traffic and the agent's start: same seed, same run.")
@click.option("--window", type=click.IntRange(1), metavar="N",
              help="Report metrics over the last N cycles (default: all).")
@click.option("--config", type=click.Path(exists=True, dir_okay=False), help="TOML file with [freeway] settings.")
@click.option("--trace", is_flag=True, help="Print each cycle's action and calling stack.")
@click.option("--watch", is_flag=True, help="Draw the road and the calling stack live.")
@click.option("--speed", default=1.0, show_default=True, type=click.FloatRange(0.01, 1000),
              help="With --watch: simulated seconds per second.")
@click.option("--model", "model_file", type=click.Path(exists=True, dir_okay=False),
              help="Drive with a trained model: greedy choices by learned value, learning off.")
def run(file: Path, density: str, cycles: int, seed: int, window: int | None, config: str | None,
        trace: bool, watch: bool, speed: float, model_file: str | None) -> None:
    """Drive the freeway with a plan file and report behaviour.

    Without --model the first applicable option is taken at every choice
    point; with one, the option of highest learned value.
    """
    from icarus_lang.freeway import run as freeway_run
    from icarus_lang.freeway.features import METRICS
    from icarus_lang.freeway.world import FreewayWorld

    if watch and not console.is_terminal:  # a live view redrawn in place would only pile up frames in a file
        abort("--watch draws a live view and needs a terminal, but the output is not one; "
              "use --trace for a plain log of every cycle, or leave --watch out for the metrics", 2)
    settings = freeway_run.freeway_settings(config, freeway_run.parse_density(density))
    world = FreewayWorld(settings, seed)
    program = icarus_lang.load(file, world.vocabulary)
    for d in program.warnings:
        errors.print(display.diagnostic(d), soft_wrap=True)
    learner = None
    if model_file:
        from icarus_lang.freeway.train import evaluation_learner
        from icarus_lang.models import load_model

        learner = evaluation_learner(load_model(model_file, file), world, seed)
    drive = freeway_run.Drive(program, world, record_from=cycles - window if window else 0, learner=learner)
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
            with _progress() as progress:
                task = progress.add_task("driving", total=cycles, rate="")
                started = time.perf_counter()
                for cycle in range(cycles):
                    drive.step()
                    if cycle % 500 == 499:
                        rate = (cycle + 1) / (time.perf_counter() - started)
                        progress.update(task, completed=cycle + 1, rate=f"{rate:,.0f} cycles/s")
    except KeyboardInterrupt:
        errors.print(f"[yellow]interrupted after {drive.cycle} cycles[/]")
        console.print(display.metrics_table(drive.metrics.summary(), METRICS, f"behaviour over {drive.metrics.cycles:,} cycles"))
        sys.exit(130)
    title = (f"{file.name}, density {settings.density:g} cars/mile/lane ({settings.traffic_cars} cars), seed {seed}: "
             f"behaviour over {drive.metrics.cycles:,} cycles")
    console.print(display.metrics_table(drive.metrics.summary(), METRICS, title))


@main.command(short_help="Train a driver from a reward table.")
@_plan_file
@click.option("--reward", "reward_file", required=True, type=click.Path(exists=True, dir_okay=False),
              help="The agent: a reward weight table (rewards/*.toml).")
@click.option("--iterations", default=32_000, show_default=True, type=click.IntRange(1),
              help="Training cycles in all (with --resume, the model's included).")
@click.option("--density", default="low", show_default=True, metavar="low|high|N", help="Traffic density.")
@click.option("--seed", default=0, show_default=True, type=int, help="Fixes traffic, start and exploration.")
@click.option("--window", default=20_000, show_default=True, type=click.IntRange(1),
              help="Report behaviour over the last N cycles (the paper: 20,000 of 32,000).")
@click.option("--out", "out_file", type=click.Path(dir_okay=False), metavar="MODEL",
              help="Where to save the model (default: the --resume model, else models/<reward>-seed<seed>.json); "
                   "its checkpoint goes beside it as MODEL.state.json.")
@click.option("--resume", "resume_file", type=click.Path(dir_okay=False), metavar="MODEL",
              help="Continue training a saved model (same plan file) to --iterations cycles in all: exactly as "
                   "one uninterrupted run, from its checkpoint, if the settings are the same; otherwise its "
                   "values in a new run of the world.")
@click.option("--config", type=click.Path(exists=True, dir_okay=False),
              help="TOML file with [freeway] and [learner] settings.")
@click.option("--checkpoint", default=4_000, show_default=True, type=click.IntRange(0),
              help="Save the model and its checkpoint every N cycles (0: only at the end).")
@_min_met
def train(file: Path, reward_file: str, iterations: int, density: str, seed: int, window: int,
          out_file: str | None, resume_file: str | None, config: str | None, checkpoint: int, min_met: int) -> None:
    """Train a driver with SHARSHA from a reward table, save the model, report what it learned.

    Beside the model go its training diagnostics (docs/learning.md, "Diagnostics"):
    MODEL.choices.csv, .curve.csv, .flips.csv and the picture MODEL.diagnostics.png.
    """
    from icarus_lang import checkpoint as checkpoints
    from icarus_lang.freeway import run as freeway_run
    from icarus_lang.freeway.features import FEATURES, METRICS
    from icarus_lang.freeway.train import Training
    from icarus_lang.learning import Divergence
    from icarus_lang.learning.settings import load_learner
    from icarus_lang.models import save_diagnostics, save_model
    from icarus_lang.rewards import load_reward

    reward = load_reward(reward_file, FEATURES)
    settings = freeway_run.freeway_settings(config, freeway_run.parse_density(density), ("freeway", "learner"))
    resume = checkpoints.read_resume(resume_file, file) if resume_file else None
    learner = load_learner(config, checkpoints.resumed_learner(resume) if resume else None)
    _warn_exploration(learner, iterations, window)  # --iterations counts the cycles already trained
    out = Path(out_file or resume_file or f"models/{Path(reward_file).stem}-seed{seed}.json")
    try:  # find out now, not after the training, that the model cannot be written there
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        abort(f"--out {out}: cannot create {out.parent}: {error.strerror or error}")
    if out.is_dir():
        abort(f"--out {out}: is a folder; give a file name such as {out / 'model.json'}")
    checkpoints.remove_leftovers(out)
    identity = checkpoints.identity(file, reward, settings, learner, seed)
    base, state = None, None  # the model resumed, and the checkpoint it continues exactly
    if resume:
        resume = checkpoints.match(resume, identity)
        if resume.warning:
            errors.print(f"[yellow]warning:[/] {escape(resume.warning)}", highlight=False, soft_wrap=True)
        base, state = resume.model, resume.state
    if state is not None:
        given = click.get_current_context().get_parameter_source("window") is not click.core.ParameterSource.DEFAULT
        window = checkpoints.resumed_window(state, iterations, window if given else None)
    start = state["cycles"] if state else base.cycles if base else 0
    if start >= iterations:
        abort(f"--iterations {iterations:,}: {resume_file} has trained {start:,} cycles already; "
              "--iterations is the number of cycles to train to, theirs included")
    training = Training(file, None, reward, settings, learner, seed, iterations, window, base, state)
    for d in training.drive.interpreter.program.warnings:
        errors.print(display.diagnostic(d), soft_wrap=True)
    saved = None  # (cycle, diagnostics, title) of the last checkpoint written
    resumed_here = start if resume_file and out == Path(resume_file) else None  # a model already at out

    def title() -> str:
        return f"{reward.name}, seed {seed}, {settings.density:g} cars/mile/lane: {training.learner.cycle:,} cycles"

    def save(picture: bool = False):
        """The checkpoint first (if killed between the two, it is the newer, and resuming uses it), the model,
        its diagnostics; the picture (a second or so to draw) last, and not at checkpoints."""
        model = training.model()
        checkpoints.save_state(training, identity, checkpoints.state_path(out))
        save_model(model, out)
        report = training.report()
        save_diagnostics(report, out)
        if picture:
            save_diagnostics(report, out, _diagnostics_picture(report, title()))
        return model, report, title()

    try:
        with _progress() as progress, _interrupts_between_cycles() as interrupted:
            task = progress.add_task(f"training {reward.name}", total=iterations, completed=start, rate="")
            started, recent = time.perf_counter(), []
            while training.cycle < iterations:
                training.step()
                cycle = training.cycle
                recent.append(training.drive.reward)
                if cycle % 500 == 0:
                    rate = (cycle - start) / (time.perf_counter() - started)
                    mean = sum(recent) / len(recent)
                    recent.clear()
                    progress.update(task, completed=cycle, rate=f"{rate:,.0f} cycles/s  mean reward {mean:+.3f}")
                if checkpoint and cycle % checkpoint == 0 and cycle < iterations:
                    saved = (cycle, *save()[1:])
                if interrupted:
                    raise KeyboardInterrupt
            model, report, _ = save(picture=True)
    except KeyboardInterrupt:
        save(picture=True)
        errors.print(f"[yellow]interrupted after {training.cycle:,} cycles: model saved to {escape(str(out))}; "
                     f"rerun with --resume {escape(str(out))} to continue the run[/]")
        sys.exit(130)
    except IcarusError as error:  # divergence, an illegal action or a runtime error of the plan
        at = saved[0] if saved else resumed_here
        kept = f"the model saved at cycle {at:,} is kept in {out}" if at else "no model was saved"
        if saved:  # the checkpoint's diagnostics are beside it already: draw them too
            save_diagnostics(saved[1], out, _diagnostics_picture(saved[1], saved[2]))
        what = "training diverged" if isinstance(error, Divergence) else f"training stopped at cycle {training.cycle:,}"
        abort(f"{what}: {error}; {kept}")
    program = training.drive.interpreter.program
    console.print(display.coefficients_table(program, model.functions, top=6))
    console.print(display.metrics_table(training.drive.metrics.summary(), METRICS,
                                        f"{reward.name}, behaviour over the last {min(window, iterations):,} cycles"))
    _print_diagnostics_report(report, min_met)
    console.print(f"model saved to [bold]{escape(str(out))}[/] ({model.cycles:,} cycles trained), "
                  f"diagnostics beside it ({escape(out.stem)}.*.csv, {escape(out.stem)}.diagnostics.png)",
                  highlight=False)


def _diagnostics_picture(report, title: str) -> bytes:
    from icarus_lang.learning.diagnostics_report import picture

    return picture(report, title)


def _print_diagnostics_report(report, min_met: int) -> None:
    """The diagnostics table and learning curve on stdout; the warnings on stderr."""
    from icarus_lang.learning.diagnostics_report import warnings

    console.print(display.choices_table(report))
    console.print(display.learning_curve(report), highlight=False)
    for warning in warnings(report, min_met):
        errors.print(f"[bold yellow]warning:[/] {escape(warning)}", highlight=False, soft_wrap=True)


@main.command(short_help="Run the paper's experiments and check its claims.")
@click.option("--config", type=click.Path(exists=True, dir_okay=False),
              help="TOML file: an [experiment] table (drivers, runs, cycles, window, densities, plan, ...), "
                   "and [freeway] and [learner] settings for every run.")
@click.option("--drivers", help="Comma-separated reward table names (default: the paper's six).")
@click.option("--runs", type=click.IntRange(1), help="Runs per driver and density (default 10).")
@click.option("--cycles", type=click.IntRange(1), help="Cycles per run (default 32,000).")
@click.option("--window", type=click.IntRange(1), help="Metrics over the last N cycles (default 20,000).")
@click.option("--densities", help="Comma-separated densities (default: low,high).")
@click.option("--seed", type=int, help="Seed of the first run (default 0).")
@click.option("--road-rage/--no-road-rage", default=None, help="Also run section 3.5 (default: yes).")
@click.option("--fixed-policies/--no-fixed-policies", default=None,
              help="Also drive fixed policies on the same seeds, to check the learned policies against "
                   "(default: yes).")
@click.option("--policies", help="Comma-separated fixed policies: first, random, prefer-K (default: first,random).")
@click.option("--out", "out_dir", default="results", show_default=True, type=click.Path(file_okay=False),
              help="Results folder; rerunning resumes, skipping the runs saved there.")
@click.option("--workers", type=click.IntRange(1), help="Local processes (default: every core).")
@click.option("--backend", type=click.Choice(["local", "ray"]), default="local", show_default=True,
              help="Run on a local process pool, or on a Ray cluster (pip install 'icarus-lang[ray]').")
@click.option("--address", help="With --backend ray: the cluster to join (default: start one here).")
def experiment(config, drivers, runs, cycles, window, densities, seed, road_rage, fixed_policies, policies, out_dir,
               workers, backend, address) -> None:
    """Reproduce the paper's experiments: train every driver many times, summarise, check the claims."""
    from icarus_lang.experiments import tables
    from icarus_lang.experiments.protocol import job_name, load_protocol
    from icarus_lang.experiments.report import write_report
    from icarus_lang.experiments.runner import run_jobs

    split = lambda text: tuple(t.strip() for t in text.split(",") if t.strip()) if text else None  # noqa: E731
    protocol = load_protocol(config, drivers=split(drivers), runs=runs, cycles=cycles, window=window,
                             densities=split(densities), seed=seed, road_rage=road_rage,
                             fixed_policies=fixed_policies, policies=split(policies), config=config or None)
    jobs = protocol.jobs()
    from icarus_lang.learning.settings import load_learner

    _warn_exploration(load_learner(protocol.config or None), protocol.cycles, protocol.window)
    for job in jobs:  # fail early on a bad plan or reward file, before any process starts
        for key in ("plan", "reward"):
            if job[key] and not Path(job[key]).is_file():
                abort(f"{job[key]}: no such file (needed by {job_name(job)})")
    out = Path(out_dir)
    with _progress() as progress:
        task = progress.add_task("experiment", total=len(jobs), rate="", unit="run")
        started = time.perf_counter()
        done = {"n": 0, "cycles": 0}

        def on_done(job, result, failure):
            done["n"] += 1
            if failure:
                errors.print(f"[red]run {escape(job_name(job))} failed:[/] {escape(failure.error)}")
            else:
                done["cycles"] += job["cycles"]
            rate = done["cycles"] / max(time.perf_counter() - started, 1e-9)
            progress.update(task, advance=1, rate=f"{rate:,.0f} cycles/s")

        from icarus_lang.experiments.runner import result_path

        already = sum(1 for job in jobs if result_path(out, job).exists())
        progress.update(task, completed=already)
        outcome = run_jobs(jobs, out, ".", workers, backend, address, on_done)
    elapsed = time.perf_counter() - started
    report = write_report(outcome, protocol, out)
    console.print(display.summary_table(report.summary))
    console.print(tables.claims_table(report))
    if report.quality:
        console.print(tables.quality_table(report))
    for table in tables.reliability_tables(report):
        console.print(table)
    console.print(f"{outcome.ran} runs made in {elapsed:,.1f} s, {outcome.reused} reused; results, "
                  f"figures ({len(report.figures)}) and claims in [bold]{escape(str(out))}/[/]", highlight=False)
    if outcome.failures:
        abort(f"{len(outcome.failures)} runs failed (listed in {out / 'failures.json'}); "
              "rerun the same command to retry them")


@main.command(short_help="Search reward weights for a target behaviour.")
@click.argument("space_file", metavar="SPACE", type=click.Path(exists=True, dir_okay=False))
@click.option("--trials", default=30, show_default=True, type=click.IntRange(1), help="Reward tables to try.")
@click.option("--runs", default=8, show_default=True, type=click.IntRange(1),
              help="Training runs per trial (fewer make the scores noisy).")
@click.option("--cycles", default=32_000, show_default=True, type=click.IntRange(1), help="Cycles per run.")
@click.option("--window", default=20_000, show_default=True, type=click.IntRange(1), help="Metrics window.")
@click.option("--seed", default=0, show_default=True, type=int, help="Seeds the sampler and the runs.")
@click.option("--out", "out_dir", default="results/search", show_default=True, type=click.Path(file_okay=False),
              help="Results folder; rerunning resumes the study stored there.")
@click.option("--workers", type=click.IntRange(1), help="Trials evaluated at once (default: every core).")
@click.option("--backend", type=click.Choice(["local", "ray"]), default="local", show_default=True,
              help="Where trials run: local processes, or a Ray cluster (pip install 'icarus-lang[ray]').")
@click.option("--address", help="With --backend ray: the cluster to join.")
def search(space_file, trials, runs, cycles, window, seed, out_dir, workers, backend, address) -> None:
    """Search reward weights for a target behaviour (paper 3.5), with Optuna; write the best table as TOML.

    SPACE is a TOML file with a [search] table: the plan, a weight range per
    reward feature, and the objective as coefficients on behaviour metrics
    (see rewards/search/road-rage.toml).
    """
    from icarus_lang.experiments.search import load_space, run_search

    space = load_space(space_file)
    from icarus_lang.learning.settings import load_learner

    _warn_exploration(load_learner(None), cycles, min(window, cycles))
    for path in (space.plan, space.baseline):
        if path and not Path(path).is_file():
            abort(f"{space_file}: {path}: no such file")
    with _progress() as progress:
        task = progress.add_task(f"searching {space.name}", total=trials, rate="", unit="trial")
        best = {"score": None}

        def on_trial(number, weights, score):
            if best["score"] is None or score > best["score"]:
                best["score"] = score
            progress.update(task, advance=1, rate=f"best score {best['score']:.4g}")

        result = run_search(space, Path(out_dir), trials, runs, cycles, min(window, cycles),
                            seed, workers, backend, address, on_trial)
    from rich.table import Table

    table = Table(title=f"reward search: {space.name}", title_justify="left")
    for column in ("table", "score", *space.objective, "weights"):
        table.add_column(column)
    rows = [("best", result["best"])] + ([("baseline", result["baseline"])] if result["baseline"] else [])
    for label, row in rows:
        metrics = row["metrics"]
        table.add_row(f"{label} (trial {row['trial']})", f"{row['score']:.4g}",
                      *[f"{metrics.get(m):.3g}" if metrics.get(m) is not None else "-" for m in space.objective],
                      ", ".join(f"{k} {v:+.3g}" for k, v in row["weights"].items()))
    console.print(table)
    console.print(f"best reward table written to [bold]{escape(str(Path(out_dir) / 'best.toml'))}[/] "
                  f"({result['trials']} trials)", highlight=False)


def _warn_exploration(learner, cycles: int, window: int, start: int = 0) -> None:
    from icarus_lang.experiments.runner import exploration_warning

    warning = exploration_warning(learner, cycles, window, start)
    if warning:
        errors.print(f"[yellow]warning:[/] {escape(warning)}", highlight=False, soft_wrap=True)


@contextlib.contextmanager
def _interrupts_between_cycles():
    """Ctrl-C takes effect at the end of the cycle under way, so what is saved is a whole cycle's state."""
    interrupted: list[bool] = []
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.append(True))
    try:
        yield interrupted
    finally:
        signal.signal(signal.SIGINT, previous)


def _progress():
    """Progress on stderr, tasks carrying a ``rate`` text field (and a ``unit``, "cycle" by default).

    On a terminal, a bar that disappears when done; elsewhere (a CI log, a
    file) plain lines, since a bar would print nothing there until the end.
    """
    if not errors.is_terminal:
        return _PlainProgress()
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[rate]}"), TimeRemainingColumn(), console=errors, transient=True)


class _PlainProgress:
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


if __name__ == "__main__":
    main()
