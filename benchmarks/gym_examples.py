"""The shipped Gymnasium examples at the default learner settings: trained against untrained, seed by seed.

For each seed: train the skill for --cycles cycles (the reward the binding names), then drive fresh
episodes (seed 1000 + seed) for --evaluate cycles with the greedy copy and with the untrained skill
(the first applicable option), and print each one's mean episode return (the env's own reward).

    python benchmarks/gym_examples.py --seeds 10 --first-seed 2000 [--config FILE]   (FILE: [learner] settings)

The skills were designed at seeds 0-4: report at seeds never used to choose them.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from icarus_lang.agent import Agent
from icarus_lang.envs import GymAgent, GymWorld
from icarus_lang.settings import load_settings

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = {"cartpole": "CartPole-v1", "mountaincar": "MountainCar-v0"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="how many seeds")
    parser.add_argument("--first-seed", type=int, default=0, help="the first seed (the skills were designed at 0-4)")
    parser.add_argument("--cycles", type=int, default=32_000, help="training cycles (icarus train's default)")
    parser.add_argument("--evaluate", type=int, default=10_000, help="cycles of fresh episodes to evaluate on")
    parser.add_argument("--examples", default=",".join(EXAMPLES), help="comma-separated: " + ", ".join(EXAMPLES))
    parser.add_argument("--config", default=None, help="TOML file with [learner] settings (default: the defaults)")
    args = parser.parse_args()
    learner = load_settings(args.config, ("learner",)).learner
    for example in args.examples.split(","):
        env, plan, binding = EXAMPLES[example], ROOT / "plans" / f"{example}.icarus", ROOT / "bindings" / f"{example}.toml"
        trained_means, untrained_means, started = [], [], time.perf_counter()
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            world = GymWorld(env, binding, seed=seed)
            agent = GymAgent(plan, world, reward=world.default_reward, learner=learner, seed=seed)
            agent.train(args.cycles)
            trained, untrained = GymWorld(env, binding, seed=1000 + seed), GymWorld(env, binding, seed=1000 + seed)
            agent.greedy(trained).run(args.evaluate)
            Agent(plan, untrained, reward=untrained.default_reward).greedy().run(args.evaluate)
            trained_means.append(statistics.mean(trained.returns))
            untrained_means.append(statistics.mean(untrained.returns))
            print(f"{env} seed {seed}: trained {trained_means[-1]:8.1f} over {len(trained.returns):4d} episodes, "
                  f"untrained {untrained_means[-1]:8.1f} over {len(untrained.returns):4d}", flush=True)
        print(f"{env}: trained mean {statistics.mean(trained_means):.1f} (min {min(trained_means):.1f}, "
              f"max {max(trained_means):.1f}); untrained mean {statistics.mean(untrained_means):.1f} "
              f"(min {min(untrained_means):.1f}, max {max(untrained_means):.1f}); "
              f"trained better in {sum(t > u for t, u in zip(trained_means, untrained_means))} of {args.seeds} seeds; "
              f"{time.perf_counter() - started:.0f} s", flush=True)


if __name__ == "__main__":
    main()
