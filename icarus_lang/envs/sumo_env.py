"""SUMO traffic as a Gymnasium environment, ``icarus/SumoFreeway-v0``: ``icarus/Freeway-v0`` on SUMO's ring.

The same actions, observation, reward tables and ``info`` as the freeway's env (``freeway_env.py``);
each episode is a new :class:`~icarus_lang.sumo.world.SumoWorld` (docs/sumo.md). libsumo runs one
simulation per process: a second env in the same process closes the first one's, so several copies
need a vector env of processes (``gymnasium.vector.AsyncVectorEnv``). Needs the ``[sumo]`` extra.
"""

from __future__ import annotations

from .freeway_env import FreewayEnv


class SumoFreewayEnv(FreewayEnv):
    """The agent's car on SUMO's three-lane ring, one cycle per step; arguments as :class:`FreewayEnv`'s."""

    metadata = {"render_modes": ["ansi"], "render_fps": 5}  # a status line: the road is SUMO's to draw (sumo-gui)

    def __init__(self, *args, **kwargs):
        from ..sumo import require_sumo

        require_sumo()  # the missing extra named when the env is made, not at its first reset
        super().__init__(*args, **kwargs)

    def new_world(self, seed: int):
        from ..sumo.world import SumoWorld

        if self.world is not None:
            self.world.close()
        return SumoWorld(self.settings.density, seed, self.warmup, self.settings)

    def render(self):
        if self.render_mode is None or self.world is None:
            return None
        return self.status() + "\n"

    def close(self):
        if self.world is not None:
            self.world.close()
        super().close()
