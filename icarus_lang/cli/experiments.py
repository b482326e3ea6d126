"""``icarus experiment`` and ``icarus search``: many training runs in parallel, summarised, claims checked."""

from __future__ import annotations

from pathlib import Path

import click
from rich.markup import escape

import icarus_lang
from icarus_lang import display
from icarus_lang.world_loader import shipped

from .app import abort, console, main, say, warn, warn_exploration
from .gym import gym_options
from .progress import Stopwatch, counting_runs, progress, run_count
from .user_world import is_freeway, world_option


def where_it_runs(out: str, out_help: str, workers_help: str, backend_help: str, address_help: str):
    """The options experiment and search share: the results folder and the processes or cluster the runs use."""
    options = [
        click.option("--out", "out_dir", default=out, show_default=True, type=click.Path(file_okay=False),
                     help=out_help),
        click.option("--workers", type=click.IntRange(1), help=workers_help),
        click.option("--backend", type=click.Choice(["local", "ray"]), default="local", show_default=True,
                     help=backend_help),
        click.option("--address", help=address_help),
    ]

    def decorate(command):
        for option in reversed(options):
            command = option(command)
        return command

    return decorate


@main.command(short_help="Run the paper's experiments (or train a skill in your world many times).")
@click.argument("plan", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--config", type=click.Path(exists=True, dir_okay=False),
              help="TOML file: an [experiment] table (drivers, runs, cycles, window, densities, plan, ...), "
                   "and [freeway] and [learner] settings for every run (in a world of yours, [learner] alone).")
@click.option("--drivers", help="Comma-separated reward table names (default: the paper's six).")
@click.option("--runs", type=click.IntRange(1), help="Runs per driver and density (default 10).")
@click.option("--cycles", type=click.IntRange(1), help="Cycles per run (default 32,000).")
@click.option("--window", type=click.IntRange(1), help="Metrics over the last N cycles (default 20,000).")
@click.option("--densities", help="Comma-separated densities: low, high or cars per mile per lane (8 is low, 25 "
                                   "high; default: low,high).")
@click.option("--seed", type=click.IntRange(0), help="Seed of the first run (default 0).")
@click.option("--road-rage/--no-road-rage", default=None, help="Also run section 3.5 (default: yes).")
@click.option("--fixed-policies/--no-fixed-policies", default=None,
              help="Also drive fixed policies on the same seeds, to check the learned policies against "
                   "(default: yes).")
@click.option("--policies", help="Comma-separated fixed policies: first, random, prefer-K (option K whenever it applies, "
                   "counted from 0; default: first,random).")
@where_it_runs("results", "Results folder; rerunning resumes, skipping the runs saved there (in a world of yours, "
                          "default results/<plan>).",
               "Local processes (default: every core).",
               "Run on a local process pool, or on a Ray cluster (pip install 'icarus-lang[ray]').",
               "With --backend ray: the cluster to join (default: start one here).")
@world_option
@gym_options
@click.option("--reward", "rewards", multiple=True, type=click.Path(exists=True, dir_okay=False),
              metavar="FILE.toml", help="With PLAN in a world of yours (--world, --env): a reward table to train "
                                        "by; once per table.")
def experiment(plan, config, drivers, runs, cycles, window, densities, seed, road_rage, fixed_policies, policies,
               out_dir, workers, backend, address, world, env_id, binding_file, rewards) -> None:
    """Reproduce the paper's experiments: train every driver many times, summarise, check the claims.

    With --world sumo (or sumo:high, sumo:12 for one density): the same on SUMO traffic (pip install
    'icarus-lang[sumo]'), its results in results/sumo unless --out says otherwise.

    With PLAN --world MODULE:FACTORY (or --env ID --binding FILE) and --reward
    once per table: train the skill on each table --runs times in your world,
    and compare the tables' reward and behaviour (docs/worlds.md).
    """
    split = lambda text: tuple(t.strip() for t in text.split(",") if t.strip()) if text else None  # noqa: E731
    # SUMO traffic runs the paper's protocol as the freeway does; with PLAN and --reward, any world's experiment.
    sumo = shipped(world) and plan is None and not rewards and not (env_id or binding_file)
    if not (is_freeway(world) or sumo) or env_id or binding_file:
        from .world_experiment import world_experiment

        return world_experiment(plan, world, env_id, binding_file, rewards, config, runs, cycles, window, seed,
                                fixed_policies, split(policies), out_dir, workers, backend)
    if plan is not None or rewards:
        abort("PLAN and --reward are for an experiment in a world of yours (--world MODULE:FACTORY or --env ID); "
              "the freeway's plan and drivers come from --config's [experiment] table and --drivers", 2)
    from icarus_lang.experiments import tables
    from icarus_lang.experiments.report import write_report
    from icarus_lang.experiments.runner import run_jobs
    from icarus_lang.settings import load_settings

    settings = load_settings(config)
    if sumo and ":" in world:  # sumo:high, sumo:12: that density alone
        from icarus_lang.errors import ConfigError
        from icarus_lang.world_loader import ring_density

        try:
            ring = ring_density(world)
        except ConfigError as error:
            abort(str(error))
        if densities and split(densities) != (ring,):
            abort(f"--densities {densities}: --world {world} is the ring at {ring} density alone; give --world sumo "
                  f"--densities {densities}", 2)
        densities = ring
    protocol = settings.experiment.with_options(drivers=split(drivers), runs=runs, cycles=cycles, window=window,
                                                densities=split(densities), seed=seed, road_rage=road_rage,
                                                fixed_policies=fixed_policies, policies=split(policies),
                                                world="sumo" if sumo else None)
    if protocol.world == "sumo":
        from icarus_lang.sumo import require_sumo

        require_sumo()  # a missing extra said once now, not by every run
    jobs = protocol.jobs()
    unknown_driver(protocol, drivers_from(drivers, config, settings.experiment))
    for job in jobs:  # fail early on a bad plan or reward file, before any process starts
        for path in (job.plan, job.reward):
            if path and not Path(path).is_file():
                abort(f"{path}: no such file (needed by {job.name})")
    if protocol.fixed_policies:
        from icarus_lang.experiments.policies import unreachable_preference
        from icarus_lang.freeway.vocabulary import freeway_vocabulary

        plans = {job.plan for job in jobs if job.policy}
        problem = unreachable_preference(protocol.policies, [icarus_lang.load(p, freeway_vocabulary()) for p in plans])
        if problem:  # named where the policies came from, as a config file's other errors are
            abort(f"--policies {problem}" if policies or not config else f"{config}: experiment.policies: {problem}",
                  2 if policies or not config else 1)
    warn_exploration(settings.learner, protocol.cycles, protocol.window)
    out = Path(out_dir)
    if protocol.world != "freeway" and click.get_current_context().get_parameter_source("out_dir") \
            is click.core.ParameterSource.DEFAULT:
        out = Path("results") / protocol.world  # apart from the freeway's results
    with progress() as shown:
        label = "experiment" if protocol.world == "freeway" else f"experiment in {protocol.world}"
        task = shown.add_task(label, total=len(jobs), rate="", unit="run")
        watch = Stopwatch()
        on_done = counting_runs(shown, task, watch.started)

        from icarus_lang.experiments.runner import result_path

        already = sum(1 for job in jobs if result_path(out, job).exists())
        shown.update(task, completed=already)
        outcome = run_jobs(jobs, out, ".", workers, backend, address, on_done)
    elapsed = watch.text()
    report = write_report(outcome, protocol, out)
    console.print(display.summary_table(report.summary))
    console.print(tables.claims_table(report))
    if report.quality:
        console.print(tables.quality_table(report))
    for table in tables.reliability_tables(report):
        console.print(table)
    say(f"{run_count(outcome.ran)} made in {elapsed}, {outcome.reused} reused; results, "
        f"figures ({len(report.figures)}) and claims in [bold]{escape(str(out))}/[/]")
    if outcome.failures:
        abort(f"{run_count(len(outcome.failures))} failed (listed in {out / 'failures.json'}); "
              "rerun the same command to retry them")


@main.command(short_help="Search reward weights for a target behaviour.")
@click.argument("space_file", metavar="SPACE", type=click.Path(exists=True, dir_okay=False))
@click.option("--trials", default=30, show_default=True, type=click.IntRange(1), help="Reward tables to try.")
@click.option("--runs", default=8, show_default=True, type=click.IntRange(1),
              help="Training runs per trial (fewer make the scores noisy).")
@click.option("--cycles", default=32_000, show_default=True, type=click.IntRange(1), help="Cycles per run.")
@click.option("--window", default=20_000, show_default=True, type=click.IntRange(1), help="Metrics window.")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(0), help="Seeds the sampler and the runs.")
@where_it_runs("results/search", "Results folder; rerunning resumes the study stored there.",
               "Trials evaluated at once (default: every core).",
               "Where trials run: local processes, or a Ray cluster (pip install 'icarus-lang[ray]').",
               "With --backend ray: the cluster to join.")
def search(space_file, trials, runs, cycles, window, seed, out_dir, workers, backend, address) -> None:
    """Search reward weights for a target behaviour (paper 3.5), with Optuna; write the best table as TOML.

    SPACE is a TOML file with a [search] table: the plan, a weight range per
    reward feature, and the objective as coefficients on behaviour metrics
    (see rewards/search/road-rage.toml). With must_beat = ["first", "random"]
    a table counts only if its trained runs earn more of its own reward than
    those fixed policies on the same seeds.
    """
    from icarus_lang.experiments.search import load_space, require_optuna, run_search
    from icarus_lang.learning import SharshaSettings

    space = load_space(space_file)
    require_optuna()  # before anything else is said, as the other commands say a missing extra
    for path in (space.plan, space.baseline):
        if path and not Path(path).is_file():
            abort(f"{space_file}: {path}: no such file")
    if space.must_beat:
        from icarus_lang.experiments.policies import unreachable_preference
        from icarus_lang.freeway.vocabulary import freeway_vocabulary

        problem = unreachable_preference(space.must_beat, [icarus_lang.load(space.plan, freeway_vocabulary())])
        if problem:
            abort(f"{space_file}: search.must_beat: {problem}")
    warn_exploration(SharshaSettings(), cycles, min(window, cycles))  # a search trains with the default learner
    with progress() as shown:
        task = shown.add_task(f"searching {space.name}", total=trials, rate="", unit="trial")
        best = {"score": None}

        def on_trial(number, weights, score, feasible):
            if feasible and (best["score"] is None or score > best["score"]):
                best["score"] = score
            shown.update(task, advance=1, rate="" if best["score"] is None else f"best score {best['score']:.4g}")

        result = run_search(space, Path(out_dir), trials, runs, cycles, min(window, cycles),
                            seed, workers, backend, address, on_trial)
    from rich.table import Table

    table = Table(title=f"reward search: {space.name}", title_justify="default")
    earned = ["reward per cycle: trained, " + ", ".join(space.must_beat)] if space.must_beat else []
    for column in ("table", "score", *space.objective, *earned, "weights"):
        table.add_column(column)
    rows = [("best", result["best"])] + ([("baseline", result["baseline"])] if result["baseline"] else [])
    for label, row in rows:
        metrics = row["metrics"]
        rewards = [", ".join(f"{v:.3g}" for v in row["rewards"].values())] if earned else []
        table.add_row(f"{label} (trial {row['trial']})", f"{row['score']:.4g}",
                      *[f"{metrics.get(m):.3g}" if metrics.get(m) is not None else "-" for m in space.objective],
                      *rewards, ", ".join(f"{k} {v:+.3g}" for k, v in row["weights"].items()))
    console.print(table)
    if space.must_beat and not result["feasible"]:
        warn(f"no trial's trained runs out-earned {', '.join(space.must_beat)} on its own reward: the table "
             "shown came closest, and its behaviour is partly the learner's mistakes")
    say(f"best reward table written to [bold]{escape(str(Path(out_dir) / 'best.toml'))}[/] "
        f"({result['trials']} trials)")


def drivers_from(option: str | None, config: str | None, experiment) -> tuple[str, int]:
    """Where the experiment's drivers and their folder were named, for an error, and its exit status."""
    from icarus_lang.experiments.protocol import ProtocolSettings

    if option:
        return "--drivers", 2
    default = ProtocolSettings()
    if config and experiment.drivers != default.drivers:
        return f"{config}: experiment.drivers", 1
    if config and experiment.rewards != default.rewards:
        return f"{config}: experiment.rewards", 1
    return "the paper's drivers", 1


def unknown_driver(protocol, where: tuple[str, int]) -> None:
    """Stop, naming the tables there are, if a driver has no reward table in the protocol's rewards folder."""
    import difflib

    rewards = Path(protocol.rewards)
    for driver in protocol.drivers:
        if not (rewards / f"{driver}.toml").is_file():
            if not rewards.is_dir():
                abort(f"{where[0]}: no folder {protocol.rewards}/ of reward tables here (run from the project's "
                      "folder, or set experiment.rewards in a --config file)", where[1])
            known = sorted(path.stem for path in rewards.glob("*.toml"))
            close = difflib.get_close_matches(driver, known, n=1)
            hint = f"; did you mean {close[0]}?" if close else ""
            abort(f"{where[0]}: no reward table {driver!r} in {protocol.rewards}/{hint} (the drivers there: "
                  f"{', '.join(known) or 'none'})", where[1])
