"""The freeway as the Gymnasium env icarus/Freeway-v0: spaces, seeding, reward, info, rendering, vector envs."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from icarus_lang.envs import ACTION_NAMES, FreewayEnv
from icarus_lang.envs.freeway_env import SAFE_DRIVER
from icarus_lang.envs.observation import PLAIN, observe
from icarus_lang.errors import ConfigError
from icarus_lang.freeway.features import FEATURES
from icarus_lang.freeway.params import MPH
from icarus_lang.freeway.world import FreewayWorld
from icarus_lang.rewards import load_reward

ROOT = Path(__file__).resolve().parent.parent


def index(env, name: str) -> int:
    return [c.name for c in env.unwrapped.components].index(name)


@pytest.mark.parametrize("render_mode", ["ansi", "rgb_array"])
def test_check_env_passes_without_a_warning(render_mode):
    env = gymnasium.make("icarus/Freeway-v0", density="high", render_mode=render_mode, max_cycles=200)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker reports what it dislikes as warnings
        check_env(env.unwrapped)


def test_the_registered_id_reads_and_checks_a_reward_table(tmp_path):
    env = gymnasium.make("icarus/Freeway-v0", reward=str(ROOT / "rewards" / "airport.toml"), density="high")
    assert env.unwrapped.reward_table.weights == {"speed-deviation": -1.0}
    assert env.unwrapped.settings.density == 25.0
    _, info = env.reset(seed=4)
    _, reward, _, _, info = env.step(3)
    assert reward == pytest.approx(-info["features"]["speed-deviation"])
    bad = tmp_path / "bad.toml"
    bad.write_text("[weights]\nspeed_deviation = -1\n")
    with pytest.raises(ConfigError) as raised:
        gymnasium.make("icarus/Freeway-v0", reward=str(bad))
    assert raised.value.file == str(bad) and raised.value.key == "weights.speed_deviation"
    assert "did you mean speed-deviation" in str(raised.value)


def test_the_default_reward_is_the_safe_driver_of_rewards_safe_toml():
    assert SAFE_DRIVER.weights == load_reward(ROOT / "rewards" / "safe.toml", FEATURES).weights
    env = FreewayEnv(density="high")
    env.reset(seed=2)
    rewards = []
    for _ in range(300):
        _, reward, _, _, info = env.step(0)  # accelerating into traffic: times to impact get short
        features = info["features"]
        assert reward == pytest.approx(0.1 * features["tti-ahead"] + 0.1 * features["tti-behind"])
        rewards.append(reward)
    assert min(rewards) < 0


def test_the_id_loads_its_module_in_a_fresh_process():
    code = ("import gymnasium; env = gymnasium.make('icarus_lang.envs:icarus/Freeway-v0'); "
            "print(env.observation_space.shape, env.action_space)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "(37,) Discrete(6)"


def test_actions_are_the_six_primitive_actions_in_vocabulary_order():
    assert ACTION_NAMES == ("accelerate", "decelerate", "hard-brake", "cruise", "change-left", "change-right")
    env = FreewayEnv()
    env.reset(seed=0)
    for action, name in enumerate(ACTION_NAMES[:4]):
        _, _, _, _, info = env.step(action)
        assert info["action"] == name and info["refused"] == ""
    with pytest.raises(ValueError, match="integer in 0-5"):
        env.step(6)


def run(env, actions, seed):
    observations, rewards, infos = [env.reset(seed=seed)[0]], [], []
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
    return np.array(observations), rewards, infos


def test_an_impossible_lane_change_is_refused_and_the_car_cruises():
    env = FreewayEnv(density="low")
    observations, _, infos = run(env, [4] * 80, seed=5)  # change left, again and again
    lanes = observations[1:, index(env, "lane")]
    refused = [i for i, info in enumerate(infos) if "no lane to the left" in info["refused"]]
    assert refused and lanes[refused[0]] == 1  # reached the left lane, and the wall refuses the next one
    assert all(infos[i]["action"] == "cruise" and lanes[i] == 1 for i in refused)
    assert all(info["action"] == "change-left" for info in infos if not info["refused"])


def test_a_seed_reproduces_the_episode_exactly_and_seeds_differ():
    actions = np.random.default_rng(0).integers(0, 6, 400).tolist()
    first, second, other = FreewayEnv(density="high"), FreewayEnv(density="high"), FreewayEnv(density="high")
    obs_a, rewards_a, infos_a = run(first, actions, seed=11)
    obs_b, rewards_b, infos_b = run(second, actions, seed=11)
    assert np.array_equal(obs_a, obs_b) and rewards_a == rewards_b and infos_a == infos_b
    obs_c, _, _ = run(other, actions, seed=12)
    assert not np.array_equal(obs_a, obs_c)
    # The seed is the freeway's own: the traffic of `icarus run --seed 11`.
    world = FreewayWorld(first.settings, 11)
    assert obs_a[0][index(first, "velocity")] == np.float32(world.sense_velocity())
    # Without a seed the next episode's is drawn from the generator the last seed started.
    after_a, after_b = first.reset()[0], second.reset()[0]
    assert np.array_equal(after_a, after_b) and not np.array_equal(after_a, obs_a[0])


def test_the_observation_is_the_sensors_in_the_documented_order_with_missing_values_flagged():
    # Centre lane at 60 mph; a car 100 ft ahead at 50 mph, one 100 ft behind in the left lane at 70 mph,
    # and one far off in the right lane, out of sensor range (500 ft) both ways round the 5,280 ft ring.
    world = FreewayWorld.from_scene([(1, 1100.0, 50.0), (0, 900.0, 70.0), (2, 3600.0, 55.0)], (1, 1000.0, 60.0))
    env = FreewayEnv(settings=world.settings)
    space = env.observation_space
    obs = dict(zip((c.name for c in env.components), observe(world, env.components, space.low, space.high)))
    assert [c.name for c in env.components[:len(PLAIN)]] == list(PLAIN)
    gap = 100.0 - 15.0  # bumper to bumper: one car length less
    expected = {
        "velocity": 60, "target-speed": 62, "lane": 2, "changing-lanes": 0, "nearby-cars": 2,
        "cars-near-left": 1, "cars-near-left.present": 1, "cars-near-right": 0, "cars-near-right.present": 1,
        "distance-ahead": gap, "distance-ahead.present": 1, "distance-behind": 0, "distance-behind.present": 0,
        "time-to-impact": gap / (10 * MPH), "time-to-impact.present": 1,
        "time-to-impact-behind": 0, "time-to-impact-behind.present": 0,
        "car-ahead-center.present": 1, "car-ahead-center.distance": gap, "car-ahead-center.velocity": 50,
        "car-behind-left.present": 1, "car-behind-left.distance": -gap, "car-behind-left.velocity": 70,
    }
    for name in ("car-behind-center", "car-ahead-left", "car-ahead-right", "car-behind-right"):
        expected |= {f"{name}.present": 0, f"{name}.distance": 0, f"{name}.velocity": 0}
    for name, value in expected.items():
        assert obs[name] == pytest.approx(value, rel=1e-5), name
    assert obs["lane-clear-right"] == 1  # nothing within 2,500 ft in the right lane
    assert set(obs) == set(expected) | {"lane-clear-left", "lane-clear-right"}


def test_the_bounds_hold_every_value_unclipped_in_random_driving():
    env = FreewayEnv(density="high")
    space, unbounded = env.observation_space, np.full(len(env.components), np.inf, dtype=np.float32)
    env.reset(seed=8)
    seen = []
    for action in np.random.default_rng(3).integers(0, 6, 3000):
        env.step(int(action))
        seen.append(observe(env.world, env.components, -unbounded, unbounded))
    seen = np.array(seen)
    assert (seen >= space.low).all() and (seen <= space.high).all()
    assert seen[:, index(env, "distance-behind.present")].min() == 0  # the flags do flag missing values
    assert seen[:, index(env, "distance-behind.present")].max() == 1


def test_info_holds_the_features_and_the_episode_metrics():
    env = FreewayEnv(density="high")
    actions = np.random.default_rng(1).integers(0, 6, 500).tolist()
    _, rewards, infos = run(env, actions, seed=3)
    metrics = infos[-1]["metrics"]
    assert metrics["cycles"] == 500
    assert metrics["lane_changes"] == sum(info["features"]["lane-change"] for info in infos) > 0
    assert metrics["collisions"] == sum(info["features"]["collision"] for info in infos)
    assert metrics["speed_deviation"] == pytest.approx(np.mean([i["features"]["speed-deviation"] for i in infos]))
    assert metrics["lane_left"] + metrics["lane_center"] + metrics["lane_right"] == pytest.approx(1.0)
    assert set(infos[0]["features"]) == set(FEATURES)


def test_episodes_are_truncated_after_max_cycles_and_never_terminate():
    env = FreewayEnv(max_cycles=25)
    env.reset(seed=0)
    ends = [env.step(3)[2:4] for _ in range(25)]
    assert ends == [(False, False)] * 24 + [(False, True)]
    assert FreewayEnv().max_cycles == 32_000  # the paper's run
    with pytest.raises(ValueError, match="max_cycles"):
        FreewayEnv(max_cycles=0)
    with pytest.raises(ValueError, match="density"):
        FreewayEnv(density="medium")
    with pytest.raises(ValueError, match="render_mode"):
        FreewayEnv(render_mode="human")


def test_ansi_draws_the_lanes_and_rgb_array_the_agent_in_its_lane():
    env = FreewayEnv(render_mode="ansi")
    env.reset(seed=1)
    env.step(3)
    text = env.render()
    assert text.count("▶") == 1 and "left" in text and "right" in text and text.startswith("═")
    assert "cycle 1  speed" in text
    env = FreewayEnv(render_mode="rgb_array")
    obs, _ = env.reset(seed=1)
    image = env.render()
    assert image.shape == (6 + 3 * 24 + 6, 500, 3) and image.dtype == np.uint8
    lane = int(obs[index(env, "lane")]) - 1
    green = np.argwhere((image == (40, 200, 60)).all(axis=2))
    rows, columns = set(green[:, 0]), set(green[:, 1])
    assert min(rows) >= 6 + lane * 24 and max(rows) < 6 + (lane + 1) * 24  # the agent in its own lane
    assert max(columns) == 125  # its front at 250 ft from the left edge, 2 ft a pixel
    assert FreewayEnv().render() is None


@pytest.mark.parametrize("vector", [gymnasium.vector.SyncVectorEnv, gymnasium.vector.AsyncVectorEnv])
def test_a_vector_env_steps_each_copy_as_a_single_env_would(vector):
    make = [lambda: FreewayEnv(density="high", max_cycles=30) for _ in range(3)]
    envs = vector(make)
    try:
        obs, _ = envs.reset(seed=[0, 1, 2])
        assert obs.shape == (3, 37)
        actions = np.random.default_rng(2).integers(0, 6, (40, 3))
        trajectory, truncations = [obs], []
        for row in actions:
            obs, rewards, terminated, truncated, infos = envs.step(row)
            trajectory.append(obs)
            truncations.append(truncated.copy())
        assert not terminated.any()
        assert truncations[29].all() and not np.any(truncations[:29])  # all three at their 30th step
    finally:
        envs.close()
    single, _, _ = run(FreewayEnv(density="high", max_cycles=30), actions[:30, 1].tolist(), seed=1)
    assert np.array_equal(np.array(trajectory)[:31, 1], single)
