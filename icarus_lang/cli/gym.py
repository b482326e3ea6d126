"""``icarus train PLAN --env ID --binding FILE``: a skill trained on a Gymnasium environment.

The world is a :class:`~icarus_lang.envs.GymWorld` (the binding names the
env's observation, actions and reward features) and the agent a
:class:`~icarus_lang.envs.GymAgent`; the model, progress, coefficients and
diagnostics are those of ``--world`` (``user_world.py``), and the report adds
the env's own mean episode return over the window, whatever reward trained.
"""

from __future__ import annotations

from pathlib import Path

import click
from rich.markup import escape

from icarus_lang import display
from icarus_lang.errors import ConfigError

from .against import checked, compare
from .app import abort, console, print_diagnostics_report, say, warn
from .carried import fit_resumed
from .training_loop import diagnostics_picture, print_saved, train_with_progress
from .user_world import behaviour, drive_world, model_path, resume, seed_or_resumed, start_training


def gym_options(command):
    """``--env`` and ``--binding``, for the commands that can drive a Gymnasium env."""
    command = click.option("--binding", "binding_file", type=click.Path(exists=True, dir_okay=False),
                           metavar="FILE.toml", help="With --env: the env's sensors, actions and reward features "
                                                     "for plans (bindings/*.toml; docs/gymnasium.md).")(command)
    return click.option("--env", "env_id", metavar="ID",
                        help="A Gymnasium env with discrete actions, such as CartPole-v1, instead of --world "
                             "(default with --binding: the env the binding names).")(command)


def gym_world(env_id: str | None, binding_file: str | None, seed: int):
    """The GymWorld of ``--env`` and ``--binding``; a mistake in either is a ConfigError naming it."""
    import gymnasium

    from icarus_lang.envs import GymWorld, load_binding

    if binding_file is None:
        raise ConfigError("--binding", "", "--env needs a binding file: the Icarus names of the env's observation "
                                           "and actions (bindings/cartpole.toml is one)")
    binding = load_binding(binding_file)
    named_by = ("--env", "") if env_id else (binding_file, "env")  # where the id came from, for its errors
    env_id = env_id or binding.env
    if env_id is None:
        raise ConfigError("--env", "", f"which Gymnasium env? {binding_file} names none (env = \"...\")")
    try:
        env = gymnasium.make(env_id)
    except gymnasium.error.Error as error:
        raise ConfigError(*named_by, str(error)) from None
    return GymWorld(env, binding, seed=seed), env_id


def one_world(world: str, vocabulary_file: str | None = None) -> None:
    """--env with --world (or --vocabulary) names two sets of names: a usage error, not a guess."""
    if world != "freeway":
        abort("--env and --world name two worlds: give one", 2)
    if vocabulary_file:
        abort("--env and --vocabulary name two vocabularies: give one", 2)


def env_vocabulary(env_id: str | None, binding_file: str | None, world: str, vocabulary_file: str | None):
    """``icarus check --env ID --binding FILE``: the names the binding gives the env."""
    one_world(world, vocabulary_file)
    return gym_world(env_id, binding_file, 0)[0].vocabulary


def run_gym(file: Path, env_id: str | None, binding_file: str | None, reward_file: str | None, cycles: int,
            seed: int, window: int | None, trace: bool, model_file: str | None) -> None:
    """``icarus run --env ID --binding FILE``: the skill (or a model, greedy) on the env; the behaviour
    of ``--world``, its reward by default the binding's, and the env's mean episode return."""
    from icarus_lang.rewards import load_reward, reward_table

    world, env_id = gym_world(env_id, binding_file, seed)
    if reward_file:
        reward = load_reward(reward_file, world.reward_features)
    else:
        reward = reward_table(world.default_reward, world.reward_features, f"{env_id} reward", file=binding_file)
    first = [0]

    def from_cycle(cycle: int) -> None:  # the episodes ended in the window start at world.returns[first[0]]
        first[0] = len(world.returns)

    drive_world(file, world, env_id, cycles, seed, window, trace, model_file, reward, from_cycle)
    print_env_returns(world.returns[first[0]:], env_id, f"{window:,} cycles" if window else f"{cycles:,} cycles")


def print_env_returns(returns: list[float], env_id: str, span: str) -> None:
    if returns:
        say(f"{escape(env_id)}: mean episode return {sum(returns) / len(returns):,.1f} (the env's reward) over the "
            f"{len(returns):,} episodes ended in the last {span}")


def train_gym(file: Path, env_id: str | None, binding_file: str | None, reward_file: str | None, iterations: int,
              seed: int | None, window: int, out_file: str | None, resume_file: str | None, config: str | None,
              checkpoint: int, min_met: int, against: str | None = None) -> None:
    from icarus_lang.agent import Tally
    from icarus_lang.envs import GymAgent
    from icarus_lang.models import save_diagnostics, save_model
    from icarus_lang.rewards import load_reward, reward_table
    from icarus_lang.settings import load_settings

    settings = load_settings(config, ("learner",))
    resumed, (functions, start, learner) = resume(file, resume_file, settings, iterations, window)
    seed = seed_or_resumed(seed, resumed)
    world, env_id = gym_world(env_id, binding_file, seed)
    if resumed is not None:
        functions = fit_resumed(resumed, resume_file, file, world, (None, env_id))
        warn(f"{resume_file}'s values train on in new episodes of {env_id} (a user world has no checkpoint of its "
             "state)")
    if reward_file:
        reward = load_reward(reward_file, world.reward_features)
    else:  # the binding's [reward] table, or the env's own reward
        reward = reward_table(world.default_reward, world.reward_features, f"{env_id} reward", file=binding_file)
    out = model_path(out_file, resume_file, reward_file or binding_file, seed)
    agent = GymAgent(file, world, reward=reward, learner=learner, seed=seed, functions=functions, cycle=start)
    policies = checked(against, [agent.program])
    cycles, window, continuing = start_training(agent, settings, env_id, iterations, start, window, out, resume_file)
    tally, described = Tally(world.reward_features), {"env": env_id, "binding": binding_file, "seed": seed}
    first = [0]  # the env's returns of the episodes ended in the window start at world.returns[first[0]]

    def save(picture: bool = False):
        model = agent.model(described, tally.summary())
        save_model(model, out)
        report = continuing(agent.report())
        title = f"{reward.name} in {env_id}, seed {seed}: {agent.learner.cycle:,} cycles"
        save_diagnostics(report, out, diagnostics_picture(report, title) if picture else None)
        return model, report, title

    def step() -> float | None:
        if agent.cycle == cycles - window:
            first[0] = len(world.returns)
        done = agent.step()
        if done.cycle > cycles - window:
            tally.record(done)
        return done.reward

    model, report, _ = train_with_progress(step, lambda: start + agent.cycle, start=start, iterations=iterations,
                                           label=f"on {env_id}", save=save, checkpoint=checkpoint, out=out,
                                           resume_says="train its values on")
    console.print(display.coefficients_table(agent.program, model.functions, top=6))
    console.print(behaviour(tally, f"{reward.name}, behaviour over the last {window:,} cycles"))
    print_diagnostics_report(report, min_met)
    print_env_returns(world.returns[first[0]:], env_id, f"{window:,} cycles")
    compare(policies, plan=file, new_world=lambda: gym_world(env_id, binding_file, seed)[0], seed=seed, reward=reward,
            cycles=cycles, window=window, trained=tally.reward_sum / tally.cycles, out=out)
    print_saved(out, model)
