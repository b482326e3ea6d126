"""Icarus and Gymnasium, both ways (docs/gymnasium.md).

Out: the freeway as the Gymnasium environment ``icarus/Freeway-v0``,
registered when this package is imported::

    import gymnasium
    import icarus_lang.envs  # registers icarus/Freeway-v0
    env = gymnasium.make("icarus/Freeway-v0", reward="rewards/safe.toml", density="high")

or, without the import, ``gymnasium.make("icarus_lang.envs:icarus/Freeway-v0")``.
"""

from __future__ import annotations

import gymnasium

from .freeway_env import ACTION_NAMES, FreewayEnv

FREEWAY_ID = "icarus/Freeway-v0"

if FREEWAY_ID not in gymnasium.registry:
    gymnasium.register(FREEWAY_ID, entry_point="icarus_lang.envs.freeway_env:FreewayEnv")

__all__ = ["ACTION_NAMES", "FREEWAY_ID", "FreewayEnv"]
