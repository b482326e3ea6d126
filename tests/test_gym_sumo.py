"""SUMO traffic as the Gymnasium env icarus/SumoFreeway-v0: icarus/Freeway-v0's spaces and reward on SUMO's ring.

Skipped without the ``[sumo]`` extra. Each reset runs SUMO's 60 s warm-up (300 steps).
"""

from __future__ import annotations

import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from icarus_lang.envs import ACTION_NAMES, FreewayEnv
from icarus_lang.envs.sumo_env import SumoFreewayEnv
from icarus_lang.freeway.features import FEATURES
from icarus_lang.sumo import SumoMissing


@pytest.fixture(scope="module")
def libsumo():
    return pytest.importorskip("libsumo")


def test_check_env_passes_without_a_warning(libsumo):
    env = gymnasium.make("icarus/SumoFreeway-v0", density="high", render_mode="ansi", max_cycles=200)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker reports what it dislikes as warnings
        check_env(env.unwrapped)
    env.close()


def test_the_spaces_are_the_freeways_and_a_seed_fixes_an_episode(libsumo):
    env = gymnasium.make("icarus/SumoFreeway-v0", density="high", max_cycles=120, render_mode="ansi").unwrapped
    freeway = FreewayEnv(density="high")
    assert env.observation_space == freeway.observation_space and env.action_space == freeway.action_space
    actions = np.random.default_rng(1).integers(0, len(ACTION_NAMES), 120).tolist()

    def episode(seed):
        observations = [env.reset(seed=seed)[0]]
        rewards, speeds = [], []
        for action in actions:
            before = env.world.v
            obs, reward, terminated, truncated, info = env.step(action)
            observations.append(obs)
            rewards.append(reward)
            speeds.append((info["action"], before, env.world.v - before))
            assert not terminated and set(info["features"]) == set(FEATURES)
        assert truncated and info["metrics"]["cycles"] == len(actions)
        return np.array(observations), rewards, speeds

    first, again, other = episode(7), episode(7), episode(8)
    assert np.array_equal(first[0], again[0]) and first[1] == again[1]
    assert not np.array_equal(first[0], other[0])
    # accelerate is +3 mph/s for one 0.2 s cycle, as on the freeway, where SUMO's speed is not clamped
    gains = [dv for action, before, dv in first[2] if action == "accelerate" and 1 < before < 80]
    assert gains and np.median(gains) == pytest.approx(3 * 0.2 * 5280 / 3600, rel=1e-6)
    assert env.render().startswith("cycle 120  speed ")
    env.close()
    assert env.world.closed


def test_without_the_extra_making_the_env_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "libsumo", None)
    with pytest.raises(SumoMissing, match=r"icarus-lang\[sumo\]"):
        SumoFreewayEnv(density="low")


def test_a_car_standing_longer_than_sumos_teleport_time_stays_on_the_road(libsumo):
    env = SumoFreewayEnv(density="low", max_cycles=2000)
    env.reset(seed=2)
    for _ in range(1600):  # 320 s: SUMO's default would take a car standing for 300 s off the road
        obs, *_ = env.step(ACTION_NAMES.index("hard-brake"))
    assert env.world.v == 0 and env.world.sumo.simulation.getStartingTeleportNumber() == 0
    assert "agent" in env.world.sumo.vehicle.getIDList()
    env.close()
