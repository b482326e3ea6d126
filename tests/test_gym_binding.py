"""Binding files: their expressions, and a ConfigError naming the file and the key for every mistake."""

from __future__ import annotations

from pathlib import Path

import gymnasium
import pytest

from icarus_lang.envs.binding import load_binding
from icarus_lang.envs.expressions import Expression
from icarus_lang.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent
SCOPE = {"obs": [0.5, -2.0, 3.0], "reward": 1.0, "terminated": True, "truncated": False}
NAMES = ("obs", "reward", "terminated", "truncated")


@pytest.mark.parametrize("text, value", [
    ("obs[0]", 0.5),
    ("obs[1] + 0.5 * obs[2]", -0.5),
    ("-obs[1] ** 2", -4.0),
    ("(obs[0] - 1) / 2", -0.25),
    ("obs[2] % 2", 1.0),
    ("abs(obs[1]) + max(obs[0], obs[2], 1) - min(0, obs[1])", 7.0),
    ("sqrt(obs[2] + 1) + atan2(0, 1) + cos(0) - exp(0) + log(1) + sin(0)", 2.0),
    ("1 if obs[1] < 0 else 2", 1),
    ("terminated", True),
    ("obs[0] > 0 and not truncated", True),
    ("obs[0] > 1 or reward == 1", True),
    ("obs[0] != 0.5", False),
])
def test_an_expression_computes_what_python_would(text, value):
    assert Expression(text, NAMES)(SCOPE) == pytest.approx(value)


def test_whole_numbers_are_floats_so_a_power_tower_overflows_at_once():
    with pytest.raises(OverflowError):
        Expression("9 ** 9 ** 9", NAMES)(SCOPE)


def test_an_expression_knows_whether_it_is_a_truth_value_and_what_it_reads():
    assert Expression("obs[0] > 0", NAMES).boolean and Expression("not obs[0]", NAMES).boolean
    assert Expression("obs[0] > 0 and obs[1] < 0", NAMES).boolean
    assert not Expression("obs[0] + 1", NAMES).boolean
    expression = Expression("obs[3] - obs[1] * reward", NAMES)
    assert expression.indices == [3, 1] and expression.names == {"obs", "reward"}


@pytest.mark.parametrize("text, message", [
    ("obs[", "not an expression"),
    ("x + 1", "unknown name 'x'; the names here are obs"),
    ("reward", "unknown name 'reward'"),
    ("obs[-1]", "counts from 0"),
    ("obs[0.5]", "whole number"),
    ("obs[obs[0]]", "whole number"),
    ("len(obs)", "unknown function 'len'"),
    ("__import__('os')", "unknown function '__import__'"),
    ("obs.real", "is not allowed"),
    ("[1, 2]", "is not allowed"),
    ("'text'", "is not allowed"),
    ("1 < obs[0] < 2", "is not allowed"),
    ("lambda: 1", "is not allowed"),
    ("1 + " * 2000 + "1", "at most 1000 characters"),
])
def test_anything_but_arithmetic_over_the_names_is_refused(text, message):
    with pytest.raises(ValueError, match=message):
        Expression(text, ("obs",))


def test_the_shipped_bindings_load_and_fit_their_envs():
    for name, env in (("cartpole", "CartPole-v1"), ("mountaincar", "MountainCar-v0")):
        binding = load_binding(ROOT / "bindings" / f"{name}.toml")
        assert binding.env == env
        made = gymnasium.make(env)
        binding.check_spaces(made.observation_space, made.action_space)
    cartpole = load_binding(ROOT / "bindings" / "cartpole.toml")
    assert [q.name for q in cartpole.sensors] == ["cart-position", "cart-velocity", "pole-angle", "pole-velocity"]
    assert cartpole.actions == {"push-left": 0, "push-right": 1}
    assert cartpole.default_reward == {"failure": -1.0}
    assert load_binding(ROOT / "bindings" / "mountaincar.toml").default_reward == {"reward": 1.0}


GOOD = '[sensors]\nangle = "obs[2]"\n[actions]\nleft = 0\nright = 1\n'


@pytest.mark.parametrize("text, key, message", [
    ("[sensors\n", "", "not valid TOML"),
    ('color = "red"\n' + GOOD, "color", "unknown key"),
    ('env = 3\n' + GOOD, "env", "Gymnasium id"),
    ('[actions]\nleft = 0\n', "sensors", "missing or empty"),
    ('[sensors]\n[actions]\nleft = 0\n', "sensors", "missing or empty"),
    ('[sensors]\nangle = 2\n[actions]\nleft = 0\n', "sensors.angle", "expression in quotes"),
    ('[sensors]\nangle = "obs[2] +"\n[actions]\nleft = 0\n', "sensors.angle", "not an expression"),
    ('[sensors]\nangle = "reward"\n[actions]\nleft = 0\n', "sensors.angle", "unknown name 'reward'"),
    ('[sensors]\nangle = { value = "obs[2]", unit = "rad" }\n[actions]\nleft = 0\n', "sensors.angle.unit", "unknown field"),
    ('[sensors]\nangle = { value = "obs[2]", doc = 1 }\n[actions]\nleft = 0\n', "sensors.angle.doc", "a string"),
    ('[sensors]\n"pole angle" = "obs[2]"\n[actions]\nleft = 0\n', "sensors.pole angle", "not a name a plan can call"),
    ('[sensors]\n"angle-" = "obs[2]"\n[actions]\nleft = 0\n', "sensors.angle-", "not a name a plan can call"),
    ('[sensors]\n"true" = "obs[2]"\n[actions]\nleft = 0\n', "sensors.true", "not a name a plan can call"),
    ('[sensors]\nangle = "obs[2]"\n', "actions", "missing or empty"),
    ('[sensors]\nangle = "obs[2]"\n[actions]\nleft = "0"\n', "actions.left", "whole number"),
    ('[sensors]\nangle = "obs[2]"\n[actions]\nleft = true\n', "actions.left", "whole number"),
    ('[sensors]\nangle = "obs[2]"\n[actions]\nangle = 0\n', "actions.angle", "a sensor's name too"),
    ('default-action = "up"\n' + GOOD, "default-action", "one of the actions left, right"),
    (GOOD + '[features]\nreward = "obs[0]"\n', "features.reward", "the env's own reward"),
    (GOOD + '[features]\nfell = "terminated or x"\n', "features.fell", "unknown name 'x'"),
    (GOOD + '[features]\nfell = "terminated"\n[reward]\nfall = -1\n', "reward.fall", "the features are fell, reward"),
    (GOOD + '[features]\nfell = "terminated"\n[reward]\nfell = "-1"\n', "reward.fell", "a finite number"),
    (GOOD + '[reward]\n', "reward", "a table of feature = weight"),
])
def test_a_mistake_names_the_file_and_the_key(tmp_path, text, key, message):
    path = tmp_path / "binding.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as raised:
        load_binding(path)
    assert (raised.value.file, raised.value.key) == (str(path), key)
    assert message in raised.value.expected


@pytest.mark.parametrize("text, env, key, message", [
    (GOOD.replace('"obs[2]"', '"obs[4]"'), "CartPole-v1", "sensors.angle", "obs[4]: the env's observation has components 0-3"),
    (GOOD + "up = 2\n", "CartPole-v1", "actions.up", "2 is not an action of the env: its actions are 0-1"),
    (GOOD, "FrozenLake-v1", "sensors.angle", "has one number, obs, not obs[i]"),
    (GOOD, "Pendulum-v1", "actions", "not Discrete"),
    (GOOD + '[features]\nfar = "obs[9]"\n', "CartPole-v1", "features.far", "obs[9]"),
])
def test_a_binding_that_does_not_fit_its_env_is_refused(tmp_path, text, env, key, message):
    path = tmp_path / "binding.toml"
    path.write_text(text)
    binding = load_binding(path)
    made = gymnasium.make(env)
    with pytest.raises(ConfigError) as raised:
        binding.check_spaces(made.observation_space, made.action_space)
    assert (raised.value.file, raised.value.key) == (str(path), key)
    assert message in raised.value.expected


def test_a_discrete_observation_is_the_number_obs(tmp_path):
    path = tmp_path / "lake.toml"
    path.write_text('[sensors]\ncell = "obs"\nrow = "obs // 4"\n[actions]\nleft = 0\n')
    with pytest.raises(ConfigError, match="is not allowed"):  # // is not among the operators
        load_binding(path)
    path.write_text('[sensors]\ncell = "obs"\ncolumn = "obs % 4"\n[actions]\nleft = 0\n')
    binding = load_binding(path)
    made = gymnasium.make("FrozenLake-v1")
    binding.check_spaces(made.observation_space, made.action_space)
    assert binding.sensors[1].expression({"obs": 6}) == 2
    assert binding.sensors[0].expression({"obs": 0}) == 0
