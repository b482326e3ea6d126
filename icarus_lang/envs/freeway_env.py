"""The freeway as a Gymnasium environment, ``icarus/Freeway-v0``: for any RL library, no Icarus skill.

Each step is one cycle (0.2 s) of the freeway of ``icarus run`` and
``icarus train``: the agent's action, then the traffic and the agent's car
move one time step. The actions are the skill's six primitive actions, the
observation the freeway's sensors (``observation.py``), the reward a
reward weight table over the freeway's reward features, and ``info`` the
features, the behaviour metrics of the episode so far (the paper's, as
``icarus train`` reports them) and what the world refused. Documented in
docs/gymnasium.md.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium
import numpy as np
from gymnasium import spaces

from ..freeway.features import FEATURES, Metrics
from ..freeway.params import DENSITIES, FreewaySettings
from ..freeway.view import road
from ..freeway.vocabulary import ACTIONS
from ..freeway.world import LANE_NAMES, FreewayWorld, IllegalAction
from ..rewards import RewardTable, load_reward
from ..runtime import Action
from . import observation, picture

ACTION_NAMES = tuple(spec.name for spec in ACTIONS)  # index i is ACTION_NAMES[i]: accelerate ... change-right
CRUISE = Action("cruise", (), None, None)
# The safe driver of rewards/safe.toml (the README's main command), for an env made without a table;
# tests/test_gym_freeway.py checks the two agree.
SAFE_DRIVER = RewardTable("safe driver", "penalised for short times to impact ahead and behind",
                          {"tti-ahead": 0.1, "tti-behind": 0.1})
PAPER_CYCLES = 32_000  # the paper's training run: 6,400 s of driving


class FreewayEnv(gymnasium.Env):
    """The agent's car on the three-lane ring road, one cycle per step.

    ``reward``: a reward table file (checked against the freeway's features),
    a :class:`~icarus_lang.rewards.RewardTable`, or None for the safe driver.
    ``density``: ``"low"``, ``"high"`` or cars per mile per lane, over
    ``settings`` (a :class:`FreewaySettings`, default the code's, whose
    density is low); None keeps the settings' density.
    ``max_cycles``: the episode is truncated after this many steps; it never
    terminates (the ring has no end and a collision does not stop the car).
    ``warmup``: seconds the traffic drives alone before the agent's car is placed.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 5}  # 5 cycles of 0.2 s per second

    def __init__(self, reward: str | Path | RewardTable | None = None, density: float | str | None = None,
                 settings: FreewaySettings | None = None, max_cycles: int = PAPER_CYCLES,
                 render_mode: str | None = None, warmup: float = 60.0):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {', '.join(self.metadata['render_modes'])} or None, "
                             f"not {render_mode!r}")
        if isinstance(density, str) and density not in DENSITIES:
            raise ValueError(f"density must be {' or '.join(DENSITIES)} or cars per mile per lane, not {density!r}")
        self.settings = settings or FreewaySettings()
        if density is not None:
            self.settings = self.settings.with_density(density)
        problem = self.settings.check()
        if problem:
            raise ValueError(f"freeway settings: {problem}")
        if max_cycles < 1:
            raise ValueError(f"max_cycles must be at least 1, not {max_cycles}")
        self.reward_table = (load_reward(reward, FEATURES) if isinstance(reward, (str, Path))
                             else reward if reward is not None else SAFE_DRIVER)
        self.max_cycles, self.warmup, self.render_mode = max_cycles, warmup, render_mode
        self.components = observation.layout(self.settings)
        low = np.array([c.low for c in self.components], dtype=np.float32)
        high = np.array([c.high for c in self.components], dtype=np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Discrete(len(ACTION_NAMES))
        self.world: FreewayWorld | None = None
        self.metrics = Metrics()
        self.cycle = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new episode. ``seed`` is the freeway's own seed (``icarus run --seed``'s traffic); without
        one, the next seed is drawn from the env's generator, itself seeded by the last ``seed`` given."""
        super().reset(seed=seed)
        world_seed = seed if seed is not None else int(self.np_random.integers(2**31))
        self.world = self.new_world(world_seed)
        self.metrics = Metrics()
        self.cycle = 0
        return self._observe(), self._info(self.world.features, refused="")

    def new_world(self, seed: int):
        """The world of a new episode (``sumo_env.py``'s is SUMO traffic)."""
        return FreewayWorld(self.settings, seed, self.warmup)

    def step(self, action):
        if self.world is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in 0-{self.action_space.n - 1}, not {action!r}")
        world, refused = self.world, ""
        try:
            world.execute(Action(ACTION_NAMES[int(action)], (), None, None))
        except IllegalAction as error:  # into a wall, an occupied gap or mid-change: cruise instead
            refused = str(error)
            world.execute(CRUISE)
        features = world.advance()
        self.metrics.record(world.last_action, features, world.agent_lane, world.following_gap())
        self.cycle += 1
        reward = self.reward_table.reward(features)
        return self._observe(), reward, False, self.cycle >= self.max_cycles, self._info(features, refused)

    def _observe(self) -> np.ndarray:
        space = self.observation_space
        return observation.observe(self.world, self.components, space.low, space.high)

    def _info(self, features: dict[str, float], refused: str) -> dict:
        return {"features": dict(features), "metrics": self.metrics.summary(), "refused": refused,
                "action": self.world.last_action or ""}

    def render(self):
        if self.render_mode is None or self.world is None:
            return None
        if self.render_mode == "rgb_array":
            return picture.draw(self.world)
        return road(self.world).plain + self.status() + "\n"

    def status(self) -> str:
        """The ``ansi`` picture's last line: the cycle, the agent's speed, lane and gap ahead."""
        world = self.world
        gap = world.following_gap()
        return (f"cycle {self.cycle}  speed {world.sense_velocity():.1f} mph  lane {LANE_NAMES[world.agent_lane]}  "
                f"gap ahead {'-' if gap is None else f'{gap:.0f} ft'}")
