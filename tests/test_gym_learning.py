"""The shipped Gymnasium examples learn: after training, SHARSHA's greedy choices earn far higher episode returns
than the untrained skill's (the first applicable option), at every seed.

Short runs to keep the test fast: 8,000 cycles (CartPole's, which has more to learn, 16,000), exploration
ending at 60% of them and the step size decaying over the run (the defaults are tuned for the freeway's 32,000).
docs/gymnasium.md has the numbers at the defaults.
"""

from __future__ import annotations

import statistics
from pathlib import Path

import pytest

from icarus_lang.agent import Agent
from icarus_lang.envs import GymAgent, GymWorld
from icarus_lang.learning import SharshaSettings
from icarus_lang.learning.settings import Schedule

ROOT = Path(__file__).resolve().parent.parent


def short(cycles: int) -> SharshaSettings:
    return SharshaSettings(epsilon=Schedule(0.2, 0.0, cycles=cycles * 6 // 10), alpha=Schedule(0.1, 0.01, cycles=cycles))


def mean_returns(example: str, env: str, seed: int, evaluate: int, cycles: int = 8_000) -> tuple[float, float]:
    """The env's mean episode return over ``evaluate`` cycles of fresh episodes: trained, then untrained."""
    plan, binding = ROOT / "plans" / f"{example}.icarus", ROOT / "bindings" / f"{example}.toml"
    world = GymWorld(env, binding, seed=seed)
    agent = GymAgent(plan, world, reward=world.default_reward, learner=short(cycles), seed=seed)
    agent.train(cycles)
    trained, untrained = GymWorld(env, binding, seed=1000 + seed), GymWorld(env, binding, seed=1000 + seed)
    agent.greedy(trained).run(evaluate)
    Agent(plan, untrained, reward=untrained.default_reward).greedy().run(evaluate)
    assert len(trained.returns) >= 5 and len(untrained.returns) >= 5
    return statistics.mean(trained.returns), statistics.mean(untrained.returns)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cartpole_learns_to_balance_several_times_longer(seed):
    trained, untrained = mean_returns("cartpole", "CartPole-v1", seed, evaluate=3_000, cycles=16_000)
    # Measured: untrained 41.4-42.4 steps at seeds 0-4 (always following the lean, it overshoots), trained
    # 221-500 (395, 500, 500 at seeds 0-2). The skill valued by the signed angle and spin alone reached 191-222:
    # a constant preference, which the mirrored task leaves it (docs/gymnasium.md).
    assert untrained < 50
    assert trained > 6 * untrained


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mountaincar_learns_to_reach_the_goal(seed):
    trained, untrained = mean_returns("mountaincar", "MountainCar-v0", seed, evaluate=2_000)
    assert untrained == -200  # heading straight for the goal never gets there: every episode cut at 200 steps
    assert trained > -150  # measured: -117.6 to -118.9 at seeds 0-4, swinging with the motion
