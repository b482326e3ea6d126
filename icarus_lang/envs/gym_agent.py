"""An Agent for Gymnasium worlds: an episode cut short by the env's time limit is not a terminal state.

Gymnasium tells the two ends apart: ``terminated`` (the pole fell, the car
reached the goal: nothing follows) and ``truncated`` (the time limit: the
state would have gone on). :class:`~icarus_lang.agent.Agent` ends every
episode with a terminal update, the last stack moved toward the last reward
alone. At a truncation that would teach the learner that the state where
time ran out is worth no more than one step's reward: with MountainCar's
-1 per step and 200-step limit, the state at step 200 would look as good
as the goal (measured: one seed in four then never learned to reach it,
docs/gymnasium.md). So here, at a truncation, the skill first chooses in
the last state as if the episode went on, the learner bootstraps from that
choice as in any cycle, and only then are the traces cut, with no terminal
update.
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

    def _end_episode(self, reward: float | None) -> None:
        world, learner = self.world, self.learner
        if learner is not None and learner.settings.learn and world.truncated and not world.terminated:
            decision = self.interpreter.decide()  # what the skill would do next, in the state time ran out in
            learner.observe(decision.stack, reward)  # the last transition, bootstrapped from it
            reward = None  # end_episode(None): traces cut, no terminal update
        super()._end_episode(reward)
