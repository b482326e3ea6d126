"""``icarus train PLAN --env ID --binding FILE``: a skill trained on a Gymnasium environment.

The world is a :class:`~icarus_lang.envs.GymWorld` (the binding names the
env's observation, actions and reward features); the training is that of
``--world`` (``user_world.train_in``: the model, progress, coefficients,
diagnostics, and checkpoints for exact resume, which a seeded GymWorld
keeps), and the report adds the env's own mean episode return over the
window, whatever reward trained.
"""

from __future__ import annotations

from pathlib import Path

import click
from rich.markup import escape

from icarus_lang.errors import ConfigError

from .app import abort, say
from .user_world import Place, drive_world, train_in


def gym_options(command):
    """``--env`` and ``--binding``, for the commands that can drive a Gymnasium env."""
    command = click.option("--binding", "binding_file", type=click.Path(exists=True, dir_okay=False),
                           metavar="FILE.toml", help="With --env: the env's sensors, actions and reward features "
                                                     "for plans (bindings/*.toml; docs/gymnasium.md).")(command)
    return click.option("--env", "env_id", metavar="ID",
                        help="A Gymnasium env with discrete actions, such as CartPole-v1, instead of --world "
                             "(default with --binding: the env the binding names).")(command)


def env_of(env_id: str | None, binding_file: str | None):
    """The binding of ``--binding`` and the env's id: ``--env``'s, or else the one the binding names."""
    from icarus_lang.envs import load_binding

    if binding_file is None:
        raise ConfigError("--binding", "", "--env needs a binding file: the Icarus names of the env's observation "
                                           "and actions (bindings/cartpole.toml is one)")
    binding = load_binding(binding_file)
    env_id = env_id or binding.env
    if env_id is None:
        raise ConfigError("--env", "", f"which Gymnasium env? {binding_file} names none (env = \"...\")")
    return binding, env_id


def gym_world(env_id: str | None, binding_file: str | None, seed: int):
    """The GymWorld of ``--env`` and ``--binding``; a mistake in either is a ConfigError naming it."""
    import gymnasium

    from icarus_lang.envs import GymWorld

    named_by = ("--env", "") if env_id else (binding_file, "env")  # where the id came from, for its errors
    binding, env_id = env_of(env_id, binding_file)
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
    """``icarus train --env``: a user world's training (``user_world.train_in``), checkpointed for exact resume as
    a seeded GymWorld keeps its state; the report adds the env's own returns over the window."""
    from icarus_lang.models import file_sha256
    from icarus_lang.rewards import load_reward, reward_table

    env_id = env_of(env_id, binding_file)[1]

    def reward(world):
        if reward_file:
            return load_reward(reward_file, world.reward_features)
        # the binding's [reward] table, or the env's own reward
        return reward_table(world.default_reward, world.reward_features, f"{env_id} reward", file=binding_file)

    def reported(world, tally):  # the tally counts the episodes ended in the window, the world's returns every one
        print_env_returns(world.returns[len(world.returns) - tally.episodes:], env_id, f"{tally.cycles:,} cycles")

    def cannot_resume(seed, saved) -> str | None:  # asked before the run is built, on a world of its own
        from icarus_lang.envs.gym_world import NotReproducible
        from icarus_lang.learning.saved_state import MALFORMED

        try:
            gym_world(env_id, binding_file, seed)[0].restore(saved["agent"]["world"])
        except NotReproducible as error:
            return str(error)
        except MALFORMED as error:
            raise ConfigError(saved["file"], "agent.world", f"malformed training checkpoint: {error}") from None
        return None

    # A checkpoint continues only a run of the same env through a binding of the same contents (its names and
    # features), wherever the file lies.
    key = f"{env_id} through a binding of sha256 {file_sha256(binding_file)[:12]}"
    place = Place(env_id, key, (None, env_id), lambda seed: gym_world(env_id, binding_file, seed)[0],
                  {"env": env_id, "binding": binding_file}, reward, reward_file or binding_file, label=f"on {env_id}",
                  reported=reported, option="--env", checkpoints_optional=True, cannot_resume=cannot_resume)
    train_in(place, file, reward_file, iterations, seed, window, out_file, resume_file, config, checkpoint, min_met,
             against)
