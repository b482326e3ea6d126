"""The Agent: a skill trained and evaluated in a user's world, saved and loaded as a model."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import icarus_lang
from icarus_lang import Agent, RewardTable, SharshaSettings
from icarus_lang.learning import Schedule

SETTINGS = SharshaSettings(epsilon=Schedule(0.3, 0.0, cycles=1500), alpha=Schedule(0.2, 0.02, cycles=2000))


class Fork(icarus_lang.World):
    """Two roads to the same place, one cycle by the short one, three by the long one."""

    def __init__(self):
        super().__init__()
        self.left_to_go, self.taken = 0, None
        self.add_sensor("left-to-go", lambda: self.left_to_go)
        self.add_action("short", lambda: self.go("short", 1))
        self.add_action("long", lambda: self.go("long", 3))
        self.add_action("walk", lambda: self.go(None, 0))
        self.add_feature("steps", lambda: 1.0, "1 a cycle")
        self.add_feature("arrived", lambda: 1.0 if self.arrived else 0.0, "1 on arriving")
        self.arrived = False

    def go(self, road, steps):
        if road is not None:
            self.taken, self.left_to_go = road, steps
        self.left_to_go -= 1
        self.arrived = self.left_to_go <= 0

    def episode_over(self) -> bool:
        return self.arrived

    def reset(self) -> None:
        self.left_to_go, self.taken, self.arrived = 0, None, False


PLANS = """
Trip ()
  :means [ Choose-road() On-the-road() ]

On-the-road ()
  :requires [ left-to-go() > 0 ]
  :means [ walk() ]

Choose-road ()
  :requires [ left-to-go() <= 0 ]
  :means [ long() short() ]
"""


def agent(tmp_path=None, reward=None, seed=1):
    world = Fork()
    program = tmp_path / "trip.icarus" if tmp_path else icarus_lang.loads(PLANS, world.vocabulary)
    if tmp_path:
        program.write_text(PLANS)
    return Agent(program, world, reward=reward or {"steps": -1.0, "arrived": 5.0}, learner=SETTINGS, seed=seed)


def roads(trained: Agent, cycles: int = 100) -> dict[str, int]:
    evaluation = trained.greedy(Fork())
    counts = {"short": 0, "long": 0}
    for _ in range(cycles):
        step = evaluation.step()
        if step.decision.action.name in counts:
            counts[step.decision.action.name] += 1
    return counts


def test_training_learns_the_short_road_that_the_untrained_skill_does_not_take():
    trip = agent()
    assert roads(trip) == {"short": 0, "long": 34}  # a fresh agent's greedy copy: the first option, 3 cycles a trip
    summary = trip.train(2_000)
    assert summary.cycles == 2_000 and summary.episodes == trip.episodes > 500
    assert summary.mean_return == pytest.approx(sum(summary.returns) / len(summary.returns))
    assert roads(trip) == {"short": 100, "long": 0}  # one cycle a trip
    assert summary.returns[-1] == 4.0  # arriving (5) after one step (-1)


def test_a_greedy_copy_learns_nothing_and_leaves_the_original_alone():
    trip = agent()
    trip.train(300)
    before = {key: list(vf.weights) for key, vf in trip.learner.functions.items()}
    copy = trip.greedy(Fork())
    copy.run(200)
    assert {key: vf.weights for key, vf in copy.learner.functions.items()} == before
    assert trip.learner.functions is not copy.learner.functions and trip.cycle == 300
    assert {key: vf.weights for key, vf in trip.learner.functions.items()} == before


def test_training_is_the_same_whether_or_not_copies_are_taken_along_the_way():
    plain, copied = agent(), agent()
    plain.train(900)
    for _ in range(3):
        copied.train(300)
        copied.greedy(Fork()).run(20)
    assert copied.model().to_json() == plain.model().to_json()


def test_progress_is_called_every_500_cycles_and_at_the_end():
    calls = []
    agent().train(1_234, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(500, 1234), (1000, 1234), (1234, 1234)]


def test_a_saved_model_loads_into_an_agent_that_acts_and_trains_on(tmp_path):
    trip = agent(tmp_path)
    trip.train(2_000)
    trip.save(tmp_path / "models" / "trip.json")
    saved = json.loads((tmp_path / "models" / "trip.json").read_text())
    assert saved["plan"]["file"] == str(tmp_path / "trip.icarus") and saved["cycles"] == 2_000
    assert saved["reward"]["weights"] == {"steps": -1.0, "arrived": 5.0}
    assert saved["world"] == {"class": "test_agent.Fork"} and saved["metrics"]["episodes"] == trip.episodes
    loaded = Agent.load(tmp_path / "models" / "trip.json", Fork())
    assert loaded.learner.cycle == 2_000 and roads(loaded) == {"short": 100, "long": 0}
    assert loaded.model().functions.keys() == trip.model().functions.keys()
    for key, vf in loaded.model().functions.items():
        assert vf.weights == trip.model().functions[key].weights
    loaded.train(10)
    assert loaded.learner.cycle == 2_010


def test_a_model_refuses_a_plan_file_other_than_its_own(tmp_path):
    trip = agent(tmp_path)
    trip.train(50)
    trip.save(tmp_path / "trip.json")
    (tmp_path / "trip.icarus").write_text(PLANS + "\n")
    with pytest.raises(icarus_lang.ConfigError, match="trained on a different plan"):
        Agent.load(tmp_path / "trip.json", Fork())


def test_a_model_whose_plan_file_is_gone_is_a_config_error_naming_it(tmp_path):
    trip = agent(tmp_path)
    trip.train(50)
    trip.save(tmp_path / "models" / "trip.json")
    (tmp_path / "trip.icarus").unlink()
    with pytest.raises(icarus_lang.ConfigError) as raised:
        Agent.load(tmp_path / "models" / "trip.json", Fork())
    assert (raised.value.file, raised.value.key) == (str(tmp_path / "models" / "trip.json"), "plan.file")
    assert f"the plan file it was trained on, {tmp_path / 'trip.icarus'}, is neither there" in raised.value.expected


def test_the_reward_is_a_table_a_dict_or_a_file_checked_against_the_worlds_features(tmp_path):
    table = tmp_path / "hurry.toml"
    table.write_text('name = "hurry"\n[weights]\nsteps = -1\n')
    from_file = agent(reward=table).reward_table
    assert (from_file.name, from_file.weights) == ("hurry", {"steps": -1.0})
    given = RewardTable("mine", "", {"arrived": 2.0})
    assert agent(reward=given).reward_table is given
    with pytest.raises(icarus_lang.ConfigError, match="weights.step: unknown reward feature; the features are arrived, "
                                                      "steps; did you mean steps"):
        agent(reward={"step": -1.0})
    with pytest.raises(icarus_lang.ConfigError, match="unknown reward feature"):
        agent(reward=RewardTable("freeway", "", {"collision": -1.0}))


def test_without_a_reward_the_skill_acts_alone_and_has_nothing_to_save():
    world = Fork()
    alone = Agent(icarus_lang.loads(PLANS, world.vocabulary), world)
    assert alone.learner is None
    summary = alone.run(8)
    assert (summary.episodes, summary.reward_sum) == (2, 0.0)
    with pytest.raises(ValueError, match="learned nothing"):
        alone.model()


def test_an_agent_needs_a_world():
    with pytest.raises(TypeError, match="needs a World, not dict"):
        Agent(icarus_lang.loads(PLANS, Fork().vocabulary), {})


def test_state_features_read_the_reward_conditions_of_the_state_reached():
    world = Fork()
    world.conditions.add("arrived")
    settings = SharshaSettings(state_features=True)
    trip = Agent(icarus_lang.loads(PLANS, world.vocabulary), world, reward={"steps": -1.0, "arrived": 5.0},
                 learner=settings)
    trip.train(20)
    assert all(vf.names[:2] == ["bias", "state.arrived"] for vf in trip.learner.functions.values())


def test_an_agent_on_the_freeway_trains_what_icarus_train_trains():
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.freeway.train import Training
    from icarus_lang.freeway.world import FreewayWorld
    from icarus_lang.rewards import load_reward

    root = Path(__file__).resolve().parent.parent
    reward = load_reward(root / "rewards" / "airport.toml", FEATURES)
    freeway = FreewaySettings().with_density("high")
    training = Training(root / "plans" / "drive.icarus", reward=reward, freeway=freeway, seed=4, cycles=400,
                        diagnostics=None)
    for _ in range(400):
        training.step()
    agent = Agent(root / "plans" / "drive.icarus", FreewayWorld(freeway, 4), reward=root / "rewards" / "airport.toml",
                  seed=4)
    summary = agent.train(400)
    assert summary.episodes == 0 and summary.reward_sum == training.drive.reward_sum
    assert {k: vf.to_json() for k, vf in agent.trained_functions().items()} == \
           {k: vf.to_json() for k, vf in training.model().functions.items()}
