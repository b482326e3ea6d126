"""A Gymnasium env as an Icarus world: sensors, actions, reward features, episodes, and the truncation rule."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import icarus_lang
from icarus_lang.agent import Agent
from icarus_lang.envs import GymAgent, GymWorld
from icarus_lang.envs.gym_world import NotReproducible
from icarus_lang.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent
CARTPOLE = ROOT / "bindings" / "cartpole.toml"
ALWAYS_RIGHT = "Go () :means [ push-right() ]"


def test_the_sensors_read_the_observation_and_the_actions_step_the_env():
    world = GymWorld("CartPole-v1", CARTPOLE, seed=3)
    env = gymnasium.make("CartPole-v1")
    obs, _ = env.reset(seed=3)
    sensors = world.sensor_functions
    names = ("cart-position", "cart-velocity", "pole-angle", "pole-velocity")
    assert [sensors[name]() for name in names] == obs.tolist()
    assert set(world.vocabulary.actions) == {"push-left", "push-right"}
    for name, action in (("push-right", 1), ("push-right", 1), ("push-left", 0)):
        world.execute(icarus_lang.Action(name, (), None, None))
        world.advance()
        obs, reward, terminated, truncated, _ = env.step(action)
        assert [sensors[n]() for n in names] == obs.tolist()
        assert world.feature_values() == {"reward": reward, "failure": float(terminated)}
    assert world.reward_features == {"reward": "the env's reward for the step",
                                     "failure": "1 on the step the pole fell past 12 degrees or the cart left the track"}
    assert world.conditions == set()  # failure reads terminated: an event of the step, not a state


def test_a_feature_of_the_observation_is_a_condition_and_a_boolean_expression_a_boolean_sensor(tmp_path):
    binding = tmp_path / "b.toml"
    binding.write_text('[sensors]\nleaning-right = "obs[2] > 0"\nangle = "obs[2]"\n[actions]\nleft = 0\n'
                       '[features]\nlean = "abs(obs[2])"\nfell = "terminated"\n')
    world = GymWorld("CartPole-v1", binding, seed=0)
    assert world.vocabulary.sensors["leaning-right"].returns == "boolean"
    assert world.vocabulary.sensors["angle"].returns == "number"
    assert world.conditions == {"lean"}
    assert world.sensor_functions["leaning-right"]() is (world.sensor_functions["angle"]() > 0)


def test_episodes_end_and_restart_as_the_env_says_seeded_once():
    world = GymWorld("CartPole-v1", CARTPOLE, seed=5)
    agent = Agent(icarus_lang.loads(ALWAYS_RIGHT, world.vocabulary), world, reward=world.default_reward)
    # The same episodes, independently: pushing right until the pole falls, then reset without a seed.
    env = gymnasium.make("CartPole-v1")
    env.reset(seed=5)
    lengths, length, starts = [], 0, []
    while len(lengths) < 3:
        _, _, terminated, truncated, _ = env.step(1)
        length += 1
        if terminated or truncated:
            lengths.append(length)
            length = 0
            starts.append(env.reset()[0].tolist())
    summary = agent.train(sum(lengths))
    assert summary.episodes == 3 and world.returns == [float(n) for n in lengths]  # +1 a step
    assert summary.returns == [-1.0, -1.0, -1.0]  # the binding's reward: -1 on failure
    assert world.scope["obs"] == starts[-1]  # the fourth episode has started where the env's did


def test_the_same_seed_gives_the_same_episodes():
    returns = []
    for _ in range(2):
        world = GymWorld("CartPole-v1", CARTPOLE, seed=9)
        GymAgent(ROOT / "plans" / "cartpole.icarus", world, reward=world.default_reward, seed=2).train(1500)
        returns.append(world.returns)
    assert returns[0] == returns[1] and len(returns[0]) > 5


def test_a_cycle_without_an_action_takes_the_default_action_or_says_how_to_name_one(tmp_path):
    binding = tmp_path / "b.toml"
    binding.write_text('default-action = "right"\n[sensors]\nangle = "obs[2]"\n[actions]\nleft = 0\nright = 1\n')
    world = GymWorld("CartPole-v1", binding, seed=0)
    world.execute(None)
    assert world.pending == 1
    binding.write_text('[sensors]\nangle = "obs[2]"\n[actions]\nleft = 0\nright = 1\n')
    world = GymWorld("CartPole-v1", binding, seed=0)
    with pytest.raises(ConfigError) as raised:
        world.execute(None)
    assert (raised.value.file, raised.value.key) == (str(binding), "default-action")


def test_a_feature_that_cannot_be_computed_names_its_key(tmp_path):
    binding = tmp_path / "b.toml"
    binding.write_text('[sensors]\nangle = "obs[2]"\n[actions]\nleft = 0\n[features]\nodd = "1 / (obs[0] - obs[0])"\n')
    world = GymWorld("CartPole-v1", binding, seed=0)
    with pytest.raises(ConfigError, match="features.odd: cannot be computed: float division by zero"):
        world.feature_values()


def test_a_gym_agent_needs_a_gym_world():
    with pytest.raises(TypeError, match="needs a GymWorld"):
        GymAgent(icarus_lang.loads("Go () :requires [ true ]"), icarus_lang.World())


class Corridor(gymnasium.Env):
    """One step right per action, reward 1 a step; terminated at position ``goal``, truncated after ``limit`` steps."""

    def __init__(self, goal: int, limit: int):
        self.goal, self.limit = goal, limit
        self.observation_space = gymnasium.spaces.Box(0.0, 100.0, (1,), dtype=np.float32)
        self.action_space = gymnasium.spaces.Discrete(1)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.position = 0
        return np.array([0.0], dtype=np.float32), {}

    def step(self, action):
        self.position += 1
        obs = np.array([float(self.position)], dtype=np.float32)
        return obs, 1.0, self.position >= self.goal, self.position >= self.limit, {}


def updates(binding: Path, goal: int, limit: int, agent_class, time_ran_out: bool = True
            ) -> tuple[list[tuple[float, bool]], list]:
    """(reward, bootstrapped) of every update of one episode, and the rewards end_episode got."""
    world = GymWorld(Corridor(goal, limit), binding, seed=0)
    if not time_ran_out:
        world.time_ran_out = lambda: False
    agent = agent_class(icarus_lang.loads("Walk () :requires [ bind (?x, position()) ] :means [ step() ]",
                                          world.vocabulary), world, reward={"reward": 1.0})
    seen, ends = [], []
    learner = agent.learner
    update, end_episode = learner.update, learner.end_episode
    learner.update = lambda previous, reward, following: (seen.append((reward, following is not None)),
                                                          update(previous, reward, following))
    learner.end_episode = lambda reward: (ends.append(reward), end_episode(reward))
    while agent.episodes == 0:
        agent.step()
    return seen, ends


def test_at_a_truncation_the_last_step_bootstraps_and_at_a_termination_it_does_not(tmp_path):
    binding = tmp_path / "corridor.toml"
    binding.write_text('[sensors]\nposition = "obs[0]"\n[actions]\nstep = 0\n')
    # Four steps, cut by the time limit: three updates between cycles and a fourth from the last state, all
    # bootstrapped; then the traces are cut with no terminal update.
    assert updates(binding, goal=10, limit=4, agent_class=GymAgent) == ([(1.0, True)] * 4, [None])
    # The goal reached: the last update has nothing to bootstrap from.
    assert updates(binding, goal=4, limit=10, agent_class=GymAgent) == ([(1.0, True)] * 3 + [(1.0, False)], [1.0])
    # The rule is the Agent's, read from the world: a plain Agent does the same, and a world that does not say
    # its time ran out (a GymWorld with time_ran_out() false) gets the terminal update.
    assert updates(binding, goal=10, limit=4, agent_class=Agent) == ([(1.0, True)] * 4, [None])
    assert updates(binding, goal=10, limit=4, agent_class=Agent, time_ran_out=False) == \
        ([(1.0, True)] * 3 + [(1.0, False)], [1.0])


def test_a_sensor_that_fails_says_where_the_binding_writes_it(tmp_path):
    from icarus_lang.errors import IcarusRuntimeError

    text = (ROOT / "bindings" / "cartpole.toml").read_text()
    assert '\npole-angle = "obs[2]"' in text
    binding = tmp_path / "b.toml"
    binding.write_text(text.replace('\npole-angle = "obs[2]"', '\npole-angle = "obs[2] / 0"'))
    world = GymWorld("CartPole-v1", binding, seed=0)
    agent = Agent(ROOT / "plans" / "cartpole.icarus", world, reward=None)
    with pytest.raises(IcarusRuntimeError) as raised:
        agent.run(5)
    assert raised.value.reason == (f"sensor pole-angle raised ZeroDivisionError: float division by zero "
                                   f"({binding}: sensors.pole-angle = 'obs[2] / 0')")
    assert isinstance(raised.value.__cause__, ZeroDivisionError)


@pytest.mark.parametrize("env, plan, binding", [("CartPole-v1", "cartpole", "cartpole"),
                                                 ("MountainCar-v0", "mountaincar", "mountaincar")])
def test_a_seeded_env_worlds_state_restored_in_a_new_agent_goes_on_as_the_agent_would(env, plan, binding):
    """Mid-episode, and just after an episode ended (the reset under way): the same values, episodes and returns."""
    def agent():
        world = GymWorld(env, ROOT / "bindings" / f"{binding}.toml", seed=6)
        return GymAgent(ROOT / "plans" / f"{plan}.icarus", world, reward=world.default_reward, seed=6)

    ended = agent()
    while ended.episodes < 2:  # the cycle at which the second episode ended
        ended.step()
    for at in (1, 137, ended.cycle):
        whole, half, rest = agent(), agent(), agent()
        whole.train(1500)
        half.train(at)
        state = json.loads(json.dumps(half.state()))
        assert state["world"]["actions"] == [] if at == ended.cycle else len(state["world"]["actions"]) > 0
        rest.restore(state)
        rest.train(1500 - at)
        assert json.dumps(rest.state()) == json.dumps(whole.state()), at
        assert rest.world.returns == whole.world.returns and len(whole.world.returns) >= 2


class Gusty(gymnasium.Env):
    """CartPole's spaces, and a gust from a generator the env's own does not fix: no state can replay it."""

    observation_space, action_space = gymnasium.make("CartPole-v1").observation_space, gymnasium.spaces.Discrete(2)

    def __init__(self):
        self.gusts = np.random.default_rng()  # unseeded, as an env with a random stream of its own would be

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(4, dtype=np.float32), {}

    def step(self, action):
        return np.full(4, self.gusts.random(), dtype=np.float32), 1.0, False, False, {}


def test_an_env_whose_episodes_its_generator_does_not_fix_is_refused_on_restore_and_unseeded_keeps_no_state():
    world = GymWorld(Gusty(), CARTPOLE, seed=1)
    agent = GymAgent(icarus_lang.loads(ALWAYS_RIGHT, world.vocabulary), world, reward=world.default_reward, seed=1)
    agent.train(20)
    state = json.loads(json.dumps(agent.state()))
    fresh = GymWorld(Gusty(), CARTPOLE, seed=1)
    again = GymAgent(icarus_lang.loads(ALWAYS_RIGHT, fresh.vocabulary), fresh, reward=world.default_reward, seed=1)
    with pytest.raises(ValueError, match="did not come back to the observation it had: .* cannot be resumed exactly"):
        again.restore(state)
    with pytest.raises(ValueError, match="reward for the step was nan: an env's rewards must be finite"):
        class Poisoned(Gusty):
            def step(self, action):
                return np.zeros(4, dtype=np.float32), float("nan"), False, False, {}

        poisoned = GymWorld(Poisoned(), CARTPOLE, seed=1)
        poisoned.execute(icarus_lang.Action("push-right", (), None, None))
        poisoned.advance()
    with pytest.raises(ValueError, match="built without a seed keeps no state"):
        GymWorld("CartPole-v1", CARTPOLE).state()
    with pytest.raises(ValueError, match="a state of the env seeded 1, not 2"):
        GymWorld("CartPole-v1", CARTPOLE, seed=2).restore(state["world"])


JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
                    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=4),
                    max_leaves=12)


@settings(max_examples=150, deadline=None)
@given(key=st.sampled_from(["seed", "began", "actions", "obs", "episode", "episode_return", "returns", "step_reward",
                            "terminated", "truncated"]), value=JSON)
def test_a_damaged_world_state_is_refused_as_malformed_and_nothing_else(key, value):
    from icarus_lang.learning.saved_state import MALFORMED

    world = GymWorld("CartPole-v1", CARTPOLE, seed=2)
    agent = GymAgent(icarus_lang.loads(ALWAYS_RIGHT, world.vocabulary), world, reward=world.default_reward, seed=2)
    agent.train(30)  # past an episode's end: always pushing right drops the pole within a few dozen steps
    state = json.loads(json.dumps(world.state()))
    state[key] = value
    try:
        GymWorld("CartPole-v1", CARTPOLE, seed=2).restore(state)
    except MALFORMED:
        pass


def test_an_observation_json_cannot_hold_is_kept_by_its_digest_and_a_replay_past_an_episodes_end_is_refused():
    class Far(Gusty):
        def step(self, action):
            return np.full(4, np.inf, dtype=np.float32), 1.0, False, False, {}

    world = GymWorld(Far(), CARTPOLE, seed=1)
    for _ in range(5):
        world.execute(icarus_lang.Action("push-right", (), None, None))
        world.advance()
    state = json.loads(json.dumps(world.state(), allow_nan=False))  # an infinite observation, kept as its digest
    GymWorld(Far(), CARTPOLE, seed=1).restore(state)
    # CartPole's episodes end within 10 steps of always pushing right: a state's actions never cross an end.
    crossing = {**json.loads(json.dumps(GymWorld("CartPole-v1", CARTPOLE, seed=1).state())), "actions": [1] * 10_000}
    with pytest.raises(NotReproducible, match=r"episode ended at action \d+ of the 10,000 replayed, which the run"):
        GymWorld("CartPole-v1", CARTPOLE, seed=1).restore(crossing)
