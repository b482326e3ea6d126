"""Episode ends: the terminal update (the reward alone, no bootstrap), traces cut, a fresh start after."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import icarus_lang
from icarus_lang import Agent
from icarus_lang.learning import Schedule, SharshaSettings
from icarus_lang.learning.reference import EagerSharsha

CONSTANT = Schedule(0.5, 0.5, shape="constant")
PLAIN = SharshaSettings(alpha=CONSTANT, normalize=False, exploration="greedy", gamma=0.9, lam=0.8)


class Coin(icarus_lang.World):
    """One action, reward 1, and every cycle ends an episode."""

    def __init__(self):
        super().__init__()
        self.add_action("go")
        self.add_feature("paid", lambda: 1.0)
        self.resets = 0

    def episode_over(self) -> bool:
        return True

    def reset(self) -> None:
        self.resets += 1


def test_one_cycle_episodes_learn_the_reward_itself_by_hand():
    world = Coin()
    agent = Agent(icarus_lang.loads("Top ()\n  :means [ go() ]\n", world.vocabulary), world, reward={"paid": 1.0},
                  learner=PLAIN)
    agent.train(3)
    # Each episode: no update on its first (and only) observe, then the terminal update toward r = 1 of
    # both frames (bias feature 1, step 0.5): w <- w + 0.5 (1 - w), from 0: 0.5, 0.75, 0.875. Had the
    # trace of an earlier episode survived (0.5, decayed by gamma lambda = 0.72), it would have earned
    # 0.36 of each later error, and without the terminal update the values would head for 1 / (1 - 0.9).
    assert {key: vf.weights for key, vf in agent.learner.functions.items()} == {"Top": [0.875], "Top>go@means/0": [0.875]}
    assert world.resets == 3 and agent.episodes == 3 and agent.returns == [1.0, 1.0, 1.0]
    assert all(vf.trace is None for vf in agent.learner.functions.values())


def test_the_bootstrap_where_time_ran_out_is_not_a_cycle_of_training():
    world = Coin()
    world.time_ran_out = lambda: True  # every one-cycle episode is cut by a time limit
    agent = Agent(icarus_lang.loads("Top ()\n  :means [ go() ]\n", world.vocabulary), world, reward={"paid": 1.0},
                  learner=dataclasses.replace(PLAIN, normalize=True))
    agent.train(5)
    # Each time-out observes the stack the skill would choose next, to bootstrap from: an update, not a cycle.
    # The schedules and the model count the five cycles trained.
    assert agent.episodes == 5 and agent.learner.cycle == 5 and agent.model().cycles == 5
    assert agent.learner.functions["Top"].count == 10  # both stacks of each episode are in the statistics


class Walk(icarus_lang.World):
    """States 0..3 on a line; reaching 3 ends the episode (reward 1), each other move costs 0.1."""

    def __init__(self):
        super().__init__()
        self.state, self.moved = 0, 0
        self.add_sensor("position", lambda: self.state)
        self.add_sensor("noise", lambda: (0.3, -1.2, 2.0, 0.7)[self.state])
        self.add_action("left", self.left)
        self.add_action("right", self.right)
        self.add_feature("goal", lambda: 1.0 if self.state == 3 else 0.0)
        self.add_feature("step", lambda: 1.0)

    def left(self) -> None:
        self.state = max(0, self.state - 1)

    def right(self) -> None:
        self.state += 1

    def episode_over(self) -> bool:
        return self.state == 3

    def reset(self) -> None:
        self.state = 0


WALK = """
Top ()
  :requires [ bind (?p, position())
              bind (?n, noise()) ]
  :means [ left() right() ]
"""


class EpisodicReference(EagerSharsha):
    """The plain update with the terminal step written as the issue states it: the target is the reward
    alone (an empty following stack is worth 0), then every trace is cleared."""

    def estimate(self, stack):
        return super().estimate(stack) if stack else 0.0

    def end_episode(self, previous, reward: float, alpha: float) -> None:
        self.update(previous, reward, [], alpha)
        self.z.clear()


@pytest.mark.parametrize("values, traces", [("separate", "accumulating"), ("additive", "replacing")])
def test_the_fast_learner_equals_the_plain_reference_across_episode_ends(values, traces):
    settings = dataclasses.replace(SharshaSettings(), values=values, traces=traces,
                                   epsilon=Schedule(0.3, 0.3, shape="constant"), alpha=Schedule(0.2, 0.05, 400))
    world = Walk()
    agent = Agent(icarus_lang.loads(WALK, world.vocabulary), world, reward={"goal": 1.0, "step": -0.1},
                  learner=settings, seed=2)
    learner = agent.learner
    reference = EpisodicReference(settings.gamma, settings.lam, traces == "replacing", values == "additive")
    fast_update, calls = learner.update, {"update": 0, "terminal": 0}

    def chain(encoding):
        out = []
        while encoding is not None:
            learner.features(encoding)
            out.append((encoding.vf.key, list(encoding.x)))
            encoding = encoding.parent
        return out[::-1]

    def update(previous, reward, next_primitive):
        alpha = settings.alpha.at(learner.cycle)
        if next_primitive is None:
            calls["terminal"] += 1
            reference.end_episode(chain(previous[-1]), reward, alpha)
        else:
            calls["update"] += 1
            reference.update(chain(previous[-1]), reward, chain(next_primitive), alpha)
        fast_update(previous, reward, next_primitive)

    learner.update = update
    cycles = 600
    summary = agent.train(cycles)
    learner.finite()
    started = summary.episodes + (agent.reward is not None)  # None: the run ended with an episode
    assert summary.episodes >= 40 and calls["terminal"] == summary.episodes
    # No update crosses an episode boundary: an episode's first cycle updates nothing.
    assert calls["update"] == cycles - started
    for key, w in reference.w.items():
        assert np.allclose(learner.functions[key].weights, w, rtol=1e-9, atol=1e-12), key
    assert len(reference.w) == 3 and any(abs(w[1:]).max() > 0.05 for w in reference.w.values())


def test_a_terminal_update_of_a_learner_that_does_not_learn_changes_nothing():
    world = Coin()
    program = icarus_lang.loads("Top ()\n  :means [ go() ]\n", world.vocabulary)
    trained = Agent(program, world, reward={"paid": 1.0}, learner=PLAIN)
    trained.train(2)
    frozen = trained.greedy()
    before = {key: list(vf.weights) for key, vf in frozen.learner.functions.items()}
    frozen.run(5)
    assert {key: vf.weights for key, vf in frozen.learner.functions.items()} == before == {"Top": [0.75], "Top>go@means/0": [0.75]}
    assert frozen.episodes == 5 and trained.episodes == 2


class Steps(icarus_lang.World):
    """Three actions; an episode is two cycles long."""

    def __init__(self):
        super().__init__()
        self.done = []
        for name in ("a", "b", "c"):
            self.add_action(name, lambda name=name: self.done.append(name), arity=0)

    def episode_over(self) -> bool:
        return len(self.done) % 2 == 0


def test_a_sequence_starts_again_from_its_first_step_in_a_new_episode():
    world = Steps()
    program = icarus_lang.loads("Top () :objective [ sequence [ a() b() c() ] ]\n", world.vocabulary)
    Agent(program, world).run(6)
    # Without the reset it would go on a b c a b c across the episode ends.
    assert world.done == ["a", "b", "a", "b", "a", "b"]


class EndlessCoin(icarus_lang.World):
    """Coin's action and reward, in a world that never ends an episode."""

    def __init__(self):
        super().__init__()
        self.add_action("go")
        self.add_feature("paid", lambda: 1.0)


def test_rewards_are_centred_only_in_a_world_that_never_ends_an_episode():
    """A constant reward per step is the task in an episodic world (Coin pays 1 per episode) and must be
    learned as it is; in an endless one the default centring subtracts its running mean."""
    program = "Top ()\n  :means [ go() ]\n"
    episodic = Agent(icarus_lang.loads(program, Coin().vocabulary), Coin(), reward={"paid": 1.0})
    endless = Agent(icarus_lang.loads(program, EndlessCoin().vocabulary), EndlessCoin(), reward={"paid": 1.0})
    assert SharshaSettings().reward_centering > 0
    episodic.train(50)
    endless.train(50)
    assert not episodic.learner.continuing and episodic.learner.rewards.mean == 0.0
    assert endless.learner.continuing and endless.learner.rewards.mean == 1.0  # the first reward sets the mean
    assert episodic.learner.functions["Top"].weights[0] > 0.5  # learned toward the reward of 1
    assert episodic.model().learner.reward_centering == 0.0  # a model records the centring applied
    assert endless.model().learner.reward_centering == SharshaSettings().reward_centering
    assert abs(endless.learner.functions["Top"].weights[0]) < 1e-12  # every centred reward is 0
    assigned = EndlessCoin()
    assigned.episode_over = lambda: True  # a world built with decorators ends episodes this way
    assert not Agent(icarus_lang.loads(program, assigned.vocabulary), assigned, reward={"paid": 1.0}).learner.continuing
