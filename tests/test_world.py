"""The world interface: arity from Python signatures, reward features, the lifecycle's defaults."""

from __future__ import annotations

import pytest

import icarus_lang
from icarus_lang.freeway.features import CONDITIONS, FEATURES
from icarus_lang.freeway.world import FreewayWorld
from icarus_lang.rewards import load_reward


def _arities(world, name):
    specs = {**world.vocabulary.sensors, **world.vocabulary.actions}
    return specs[name].arities


@pytest.mark.parametrize("function, arities", [
    (lambda: 0, (0,)),
    (lambda car: 0, (1,)),
    (lambda a, b: 0, (2,)),
    (lambda car=None: 0, (0, 1)),
    (lambda a, b=1, c=2: 0, (1, 2, 3)),
    (lambda a, *, unit="mph": 0, (1,)),  # a keyword-only parameter with a default: a plan never passes it
    (lambda a, **options: 0, (1,)),
])
def test_a_sensors_arity_comes_from_its_signature(function, arities):
    world = icarus_lang.World()
    world.add_sensor("s", function)
    world.add_action("a", function)
    assert _arities(world, "s") == arities
    assert _arities(world, "a") == arities


def test_an_explicit_arity_wins_over_the_signature():
    world = icarus_lang.World()
    world.add_sensor("s", lambda *args: len(args), arity=(0, 2))
    world.add_action("go", lambda a, b: None, arity=2)
    assert _arities(world, "s") == (0, 2)
    assert _arities(world, "go") == (2,)


def test_decorators_take_arity_from_the_signature_and_bound_methods_leave_out_self():
    world = icarus_lang.World()

    class Thing:
        def speed(self, car, unit=None):
            return 1.0

    world.add_sensor("speed", Thing().speed)

    @world.action()
    def move_to(x, y):
        """go there"""

    assert _arities(world, "speed") == (1, 2)
    assert _arities(world, "move-to") == (2,)
    assert world.vocabulary.actions["move-to"].doc == "go there"


@pytest.mark.parametrize("function, says", [
    (lambda *cars: 0, "takes *cars, so its arity is not fixed; declare arity="),
    (lambda *, unit: 0, "required keyword-only parameter unit"),
])
def test_a_signature_that_cannot_say_asks_for_an_arity(function, says):
    world = icarus_lang.World()
    with pytest.raises(TypeError, match="sensor 's'") as raised:
        world.add_sensor("s", function)
    assert says in str(raised.value)


def test_the_arity_error_names_the_python_function_and_hints_at_the_cause():
    world = icarus_lang.World()

    @world.sensor()
    def temperature():
        return 20.0

    with pytest.raises(icarus_lang.IcarusCheckError) as raised:
        icarus_lang.loads("Top ()\n  :requires [ bind (?t, temperature(1, 2)) ]\n  :means [ ]\n", world.vocabulary)
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.message == "sensor temperature takes 0 arguments, not 2"
    line = temperature.__code__.co_firstlineno
    assert f"test_the_arity_error_names_the_python_function_and_hints_at_the_cause.<locals>.temperature() " \
           f"at test_world.py:{line}" in diagnostic.hint
    assert "give the function a parameter per argument" in diagnostic.hint


def test_the_arity_error_of_a_declared_arity_says_it_was_declared():
    world = icarus_lang.World()
    world.add_action("go", lambda *args: None, arity=1)
    with pytest.raises(icarus_lang.IcarusCheckError) as raised:
        icarus_lang.loads("Top ()\n  :means [ go() ]\n", world.vocabulary)
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.message == "action go takes 1 argument, not 0"
    assert diagnostic.hint == "the action's arity was declared with arity= when the world registered it"


def test_features_are_named_documented_and_measured_now():
    room = {"temperature": 14.0}
    world = icarus_lang.World()

    @world.feature(condition=True)
    def comfort():
        """minus the distance from 20 degrees"""
        return -abs(room["temperature"] - 20)

    world.add_feature("heating", lambda: 1 if room["temperature"] > 15 else 0, "1 while warm")
    assert world.reward_features == {"comfort": "minus the distance from 20 degrees", "heating": "1 while warm"}
    assert world.conditions == {"comfort"}
    assert world.feature_values() == {"comfort": -6.0, "heating": 0.0}
    room["temperature"] = 21.5
    values = world.feature_values()
    assert values == {"comfort": -1.5, "heating": 1.0} and all(type(v) is float for v in values.values())
    with pytest.raises(ValueError, match="declared twice"):
        world.add_feature("comfort", lambda: 0.0)


def test_a_reward_table_is_checked_against_a_user_worlds_features(tmp_path):
    world = icarus_lang.World()
    world.add_feature("comfort", lambda: 0.0, "how comfortable")
    table = tmp_path / "cosy.toml"
    table.write_text("[weights]\ncomfort = 2.5\n")
    assert load_reward(table, world.reward_features).weights == {"comfort": 2.5}
    table.write_text("[weights]\ncomfrot = 2.5\n")
    with pytest.raises(icarus_lang.ConfigError, match="unknown reward feature; the features are comfort; did you mean comfort"):
        load_reward(table, world.reward_features)


def test_the_freeway_offers_the_same_feature_interface():
    world = FreewayWorld(seed=3)
    assert world.reward_features == FEATURES and world.conditions == set(CONDITIONS)
    world.execute(None)
    measured = world.advance()
    assert world.feature_values() is measured and set(measured) == set(FEATURES)


def test_the_lifecycle_defaults_are_one_endless_episode_moved_by_the_actions():
    world = icarus_lang.World()
    moved = []
    world.add_action("go", lambda: moved.append(1))
    world.execute(None)  # no action this cycle: nothing happens
    assert world.advance() is None and not world.episode_over() and world.reset() is None and moved == []
    world.execute(icarus_lang.Action("go", (), None, None))
    assert moved == [1]
