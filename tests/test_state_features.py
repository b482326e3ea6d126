"""State features: with ``state_features`` on, every value function also sees the reward table's conditions."""

from __future__ import annotations

import dataclasses

from icarus_lang.freeway.features import CONDITIONS, FEATURES
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.run import Drive
from icarus_lang.freeway.train import Training, evaluation_learner
from icarus_lang.freeway.world import FreewayWorld
from icarus_lang.learning import SharshaSettings
from icarus_lang.rewards import load_reward

ON = dataclasses.replace(SharshaSettings(), state_features=True)


def trained(driver: str, cycles: int = 600) -> Training:
    reward = load_reward(f"rewards/{driver}.toml", FEATURES)
    training = Training("plans/drive.icarus", reward=reward, freeway=FreewaySettings().with_density("high"), learner=ON,
                        seed=5, cycles=cycles, diagnostics=None)
    seen = []
    encode_stack = training.learner.encoder.encode_stack

    def spy(stack):  # what the top frame was valued by, against the world's features at that moment
        encodings = encode_stack(stack)
        seen.append((encodings[0].raw[1:1 + len(training.learner.encoder.state)],
                     [training.world.features[n] for n in training.learner.encoder.state]))
        return encodings

    training.learner.encoder.encode_stack = spy
    for _ in range(cycles):
        training.step()
    training.seen = seen
    return training


def test_the_conditions_the_reward_weighs_come_right_after_the_bias_in_every_value_function():
    training = trained("road-rage")
    weighted = [name for name in training.reward.weights if name in CONDITIONS]
    assert weighted == ["being-passed", "following-distance", "tti-ahead", "speed-deviation"]
    names = [f"state.{name}" for name in weighted]
    assert all(vf.names[1:1 + len(names)] == names for vf in training.learner.functions.values())
    # The values are the world's current features, cycle by cycle, and they vary.
    assert all(state == world for state, world in training.seen)
    assert len({tuple(state) for state, _ in training.seen}) > 50


def test_events_are_left_out():
    training = trained("goldfish", 200)  # slowing, speeding-up and lane-change are all events
    assert training.learner.encoder.state == ()
    assert all(not name.startswith("state.") for vf in training.learner.functions.values() for name in vf.names)


def test_a_trained_model_is_driven_with_the_same_state_features():
    training = trained("crowd-lover")
    model = training.model()
    assert model.learner.state_features
    world = FreewayWorld(FreewaySettings().with_density("high"), 5)
    learner = evaluation_learner(model, world)
    assert learner.encoder.state == ("nearby-cars",)
    drive = Drive(training.drive.interpreter.program, world, learner=learner)
    for _ in range(200):
        drive.step()
    # Evaluation finds every calling path in the model: no new value function (a layout mismatch would add one).
    assert set(learner.functions) == set(model.functions)
