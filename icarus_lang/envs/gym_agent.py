"""An Agent for Gymnasium worlds: the Agent, checked to drive a GymWorld.

What a Gymnasium episode needs beyond any world's, an end by time limit that is not a terminal state, is
the GymWorld's ``time_ran_out`` (``truncated and not terminated``), which every Agent honours
(docs/worlds.md, "The loop").
"""

from __future__ import annotations

from ..agent import Agent
from .gym_world import GymWorld


class GymAgent(Agent):
    """An :class:`~icarus_lang.agent.Agent` whose world is a :class:`GymWorld`; the same arguments."""

    def __init__(self, program, world: GymWorld, **options):
        if not isinstance(world, GymWorld):
            raise TypeError(f"a GymAgent needs a GymWorld, not {type(world).__name__}")
        super().__init__(program, world, **options)
