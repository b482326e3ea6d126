"""Icarus and Gymnasium, both ways (docs/gymnasium.md).

Out: the freeway as the Gymnasium environment ``icarus/Freeway-v0``,
registered when this package is imported::

    import gymnasium
    import icarus_lang.envs  # registers icarus/Freeway-v0
    env = gymnasium.make("icarus/Freeway-v0", reward="rewards/safe.toml", density="high")
    env = gymnasium.make("icarus/SumoFreeway-v0", density="high")  # on SUMO traffic (the [sumo] extra)

or, without the import, ``gymnasium.make("icarus_lang.envs:icarus/Freeway-v0")``.

In: an Icarus skill over any Gymnasium env with discrete actions, through a
binding file that names its observation's parts, its actions and its
reward features::

    world = GymWorld("CartPole-v1", "bindings/cartpole.toml", seed=0)
    agent = GymAgent("plans/cartpole.icarus", world, reward=world.default_reward)
    agent.train(20_000)
"""

from __future__ import annotations

import gymnasium

from .binding import Binding, load_binding
from .freeway_env import ACTION_NAMES, FreewayEnv
from .gym_agent import GymAgent
from .gym_world import GymWorld

FREEWAY_ID = "icarus/Freeway-v0"
SUMO_ID = "icarus/SumoFreeway-v0"  # the same env on SUMO traffic (needs the [sumo] extra, docs/sumo.md)

if FREEWAY_ID not in gymnasium.registry:
    gymnasium.register(FREEWAY_ID, entry_point="icarus_lang.envs.freeway_env:FreewayEnv")
if SUMO_ID not in gymnasium.registry:
    gymnasium.register(SUMO_ID, entry_point="icarus_lang.envs.sumo_env:SumoFreewayEnv")

__all__ = ["ACTION_NAMES", "FREEWAY_ID", "SUMO_ID", "Binding", "FreewayEnv", "GymAgent", "GymWorld", "load_binding"]
