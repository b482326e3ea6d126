"""``icarus experiment PLAN --world MODULE:FACTORY`` (or ``--env ID --binding FILE``) ``--reward A.toml --reward B.toml``.

Every table trained ``--runs`` times, the fixed policies on the same seeds,
on a local process pool (``experiments/any_world.py``); the report is
``experiments/any_world_report.py``'s, printed as ``world_tables.py``'s tables.
"""

from __future__ import annotations

from pathlib import Path

import click
from rich.markup import escape

from .app import abort, console, say, warn_exploration
from .progress import Stopwatch, counting_runs, progress, run_count

FREEWAY_ONLY = ("drivers", "densities", "road_rage", "address")


def world_experiment(plan: Path | None, world: str, env_id: str | None, binding_file: str | None,
                     rewards: tuple[str, ...], config: str | None, runs: int | None, cycles: int | None,
                     window: int | None, seed: int | None, fixed_policies: bool | None, policies: tuple | None,
                     out_dir: str, workers: int | None, backend: str) -> None:
    from icarus_lang.agent import Agent
    from icarus_lang.experiments.any_world import result_path, run_world_jobs, world_jobs
    from icarus_lang.experiments.any_world_report import write_world_report
    from icarus_lang.experiments.policies import check_policy, unreachable_preference
    from icarus_lang.experiments.world_tables import world_tables
    from icarus_lang.rewards import load_reward
    from icarus_lang.settings import load_settings

    ctx = click.get_current_context()
    for name in FREEWAY_ONLY:
        if ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT:
            abort(f"--{name.replace('_', '-')} is the freeway experiment's; an experiment in "
                  f"{world if env_id is None and binding_file is None else 'an env'} takes PLAN and --reward", 2)
    if backend != "local":
        abort("--backend ray: an experiment in a world of yours runs on local processes for now", 2)
    if plan is None:
        abort("missing PLAN: the skill to train, as in icarus experiment PLAN --world MODULE:FACTORY "
              "--reward A.toml --reward B.toml", 2)
    if not rewards and not (env_id or binding_file):
        abort("missing option --reward: a reward table to train by (give --reward once per table)", 2)
    learner = load_settings(config, ("learner",)).learner
    if env_id or binding_file:
        from .gym import gym_world, one_world

        one_world(world)
        built, env_id = gym_world(env_id, binding_file, seed or 0)
        label = env_id
    else:
        from icarus_lang.world_loader import load_world

        built, env_id, label = load_world(world, seed or 0), None, world
    rewards = rewards or ("",)  # an env's: the binding's own reward, as icarus train --env has it
    for file in filter(None, rewards):  # every table checked against the world's features before any process starts
        load_reward(file, built.reward_features)
    agent = Agent(plan, built)  # and the plan against its names
    cycles = cycles or 32_000
    window = min(window or 20_000, cycles)
    names = (policies or ("first", "random")) if fixed_policies is not False else ()
    for name in names:
        check_policy(name)
    problem = unreachable_preference(names, [agent.program])
    if problem:
        abort(f"--policies {problem}", 2)
    jobs = world_jobs(str(plan), "" if env_id else world, env_id or "", binding_file or "", list(rewards),
                      runs or 10, cycles, window, seed or 0, config or "", tuple(names))
    warn_exploration(learner, cycles, window)
    out = Path(out_dir)
    if ctx.get_parameter_source("out_dir") is click.core.ParameterSource.DEFAULT:
        out = Path("results") / plan.stem
    watch = Stopwatch()
    with progress() as shown:
        task = shown.add_task(f"experiment in {label}", total=len(jobs), rate="", unit="run")
        shown.update(task, completed=sum(1 for job in jobs if result_path(out, job).exists()))
        on_done = counting_runs(shown, task, watch.started)

        outcome = run_world_jobs(jobs, out, ".", workers, on_done)
    report = write_world_report(outcome.results, out)
    for table in world_tables(report, window):
        console.print(table)
    say(f"{run_count(outcome.ran)} made in {watch.text()}, {outcome.reused} reused; "
        f"runs.csv, summary.json and each run in [bold]{escape(str(out))}/[/]")
    if outcome.failures:
        abort(f"{run_count(len(outcome.failures))} failed; rerun the same command to retry them")
