"""Are the values offered at a choice the returns that follow? Per option, over a run's last window.

Trains one driver (the paper's protocol: 32,000 cycles, the last 20,000 measured) and records, at
each choice in the window, the value the learner offered for every option and which it took; then
compares each option's mean offered value, when taken, with the mean discounted return that
followed (sum of gamma^k r over the rest of the run, gamma the learner's). An unbiased learner offers
about the return for every option; one whose estimates lag by how often each option was trained
offers rarely taken options values further from it (docs/learning.md, "Why the reward did not
decide the behaviour").

Run:  python benchmarks/choice_values.py --driver crowd-lover --density low --seed 600 [--config FILE]
          [--plan plans/drive-flexible.icarus] [--explore-seed 601]
``--explore-seed E`` seeds the learner's exploration with E + 7919 instead of the world's seed + 7919
(as benchmarks/seed_variance.py does), to compare two learners in one world.
"""

from __future__ import annotations

import argparse
import random
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from icarus_lang.agent import EXPLORATION_SEED  # noqa: E402
from icarus_lang.freeway.features import FEATURES  # noqa: E402
from icarus_lang.freeway.params import FreewaySettings  # noqa: E402
from icarus_lang.freeway.train import Training  # noqa: E402
from icarus_lang.rewards import load_reward  # noqa: E402
from icarus_lang.settings import load_settings  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--driver", default="crowd-lover")
    parser.add_argument("--density", default="low")
    parser.add_argument("--seed", type=int, default=600)
    parser.add_argument("--cycles", type=int, default=32_000)
    parser.add_argument("--window", type=int, default=20_000)
    parser.add_argument("--config", default=None, help="TOML file with [learner] settings")
    parser.add_argument("--plan", default="plans/drive.icarus", help="the skill (road rage: plans/drive-flexible.icarus)")
    parser.add_argument("--explore-seed", type=int, default=None, help="exploration seed (+ 7919); default: --seed")
    args = parser.parse_args()
    reward = load_reward(ROOT / f"rewards/{args.driver}.toml", FEATURES)
    learner_settings = load_settings(args.config, ("learner",)).learner
    training = Training(ROOT / args.plan, reward=reward, freeway=FreewaySettings().with_density(args.density),
                        learner=learner_settings, seed=args.seed, cycles=args.cycles,
                        window=args.window, diagnostics=None)
    if args.explore_seed is not None:  # nothing has drawn from the learner's stream yet
        training.learner.random = random.Random(args.explore_seed + EXPLORATION_SEED)
    learner, start = training.learner, args.cycles - args.window
    trained = defaultdict(int)  # option key -> times taken over the whole run
    choices = []  # (cycle, option key, value offered) in the window
    choose = learner.choose

    def recording(point, frame, candidates):
        pick = choose(point, frame, candidates)
        trained[pick.site.key] += 1
        if training.cycle >= start:
            values = dict((c.site.key, v) for c, v in learner.last_values[id(frame)])
            choices.append((training.cycle, pick.site.key, values[pick.site.key]))
        return pick

    learner.choose = recording
    rewards = []
    for _ in range(args.cycles):
        training.step()
        rewards.append(training.drive.reward)
    gamma = learner_settings.gamma
    returns = [0.0] * (len(rewards) + 1)
    for t in range(len(rewards) - 1, -1, -1):
        returns[t] = rewards[t] + gamma * returns[t + 1]
    horizon = int(5 / max(1e-9, 1 - gamma))  # skip choices whose return the run's end cuts short
    rows = defaultdict(lambda: [0, 0.0, 0.0])
    for cycle, key, value in choices:
        if cycle < args.cycles - horizon:
            row = rows[key]
            row[0] += 1
            row[1] += value
            row[2] += returns[cycle]  # the reward that followed this cycle's action, and on
    # With reward centering the values are of reward minus its mean: add the mean's share back.
    offset = learner.rewards.mean / (1 - gamma) if learner_settings.reward_centering and gamma < 1 else 0.0
    print(f"{args.driver} {args.density} seed {args.seed}: mean reward per cycle over the window "
          f"{sum(rewards[start:]) / args.window:.4g}" + (f"; values offered + {offset:.4g} (centering)" if offset else ""))
    print(f"{'option':45} {'taken (run)':>11} {'in window':>9} {'offered':>9} {'return':>9}")
    for key in sorted(rows):
        n, offered, realised = rows[key]
        print(f"{key:45} {trained[key]:>11} {n:>9} {offered / n + offset:>9.2f} {realised / n:>9.2f}")


if __name__ == "__main__":
    main()
