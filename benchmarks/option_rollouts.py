"""Does the trained driver choose the best option where it chooses? Each option tried from the same moment.

Trains one driver (the paper's 32,000 cycles by default), then goes on for ``--probe`` more cycles
of the same run. At every ``--every``-th choice between two or more options in them, the run is
branched from the moment before the choice, once per option: each branch (a checkpoint of the run
restored, ``icarus_lang/checkpoint.py``, so the same traffic, values and random streams) takes that
option and then drives on as the run would, learning as it would, for ``--horizon`` cycles. The
discounted return of each branch (the learner's gamma) is that option's worth there, for this
policy; no value function, feature or regression stands between the choice and what it led to.

Per option it prints how often it applied, how often the learner took it, the mean value the learner
offered for it, and the mean return of its branch; per choice point, how often the learner's pick was
the branch with the highest return, and the regret: the best branch's return minus the pick's, mean
and median. A learner whose values rank the options as their returns do has regret near the noise;
one whose values lag where options are rarely taken picks against the returns.

Run:  python benchmarks/option_rollouts.py --driver crowd-lover --density low --seed 4000
          [--probe 2000] [--every 4] [--horizon 500] [--gamma G] [--config FILE] [--plan plans/drive.icarus]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from icarus_lang.freeway.features import FEATURES  # noqa: E402
from icarus_lang.freeway.params import FreewaySettings  # noqa: E402
from icarus_lang.freeway.train import Training  # noqa: E402
from icarus_lang.rewards import load_reward  # noqa: E402
from icarus_lang.settings import load_settings  # noqa: E402


class Branching:
    """Builds and branches one run: ``fresh()`` a Training like the original, ready for ``restore``."""

    def __init__(self, args):
        self.plan = ROOT / args.plan
        self.reward = load_reward(ROOT / f"rewards/{args.driver}.toml", FEATURES)
        self.freeway = FreewaySettings().with_density(args.density)
        self.learner = load_settings(args.config, ("learner",)).learner
        self.seed, self.cycles = args.seed, args.cycles + args.probe + args.horizon

    def fresh(self) -> Training:
        return Training(self.plan, reward=self.reward, freeway=self.freeway, learner=self.learner, seed=self.seed,
                        cycles=self.cycles, window=1, diagnostics=None)


def watch_choices(training: Training, forced: dict | None = None) -> list:
    """Record each choice of ``training`` as (point, candidates, values, pick); with ``forced``
    ({"point": key, "index": i}), the first choice at that point takes option i instead."""
    learner, choose, seen = training.learner, training.learner.choose, []

    def choosing(point, frame, candidates):
        pick = choose(point, frame, candidates)
        if forced is not None and not forced.get("done") and point.plan == forced["point"]:
            pick = next(c for c in candidates if c.site.index == forced["index"])
            forced["done"] = True
        values = [v for _, v in learner.last_values[id(frame)]]
        seen.append((point.plan, list(candidates), values, pick))
        return pick

    learner.choose = choosing
    return seen


def branch_rewards(branching: Branching, state: dict, point: str, index: int, horizon: int) -> list[float]:
    """The rewards of ``horizon`` cycles from ``state`` with option ``index`` taken at the first choice at ``point``."""
    run = branching.fresh()
    run.restore(state)
    forced = {"point": point, "index": index}
    watch_choices(run, forced)
    rewards = [run.step().reward for _ in range(horizon)]
    assert forced.get("done"), "the branch did not meet the choice the run met"
    return rewards


def discounted(rewards: list[float], gamma: float) -> float:
    total = 0.0
    for reward in reversed(rewards):
        total = reward + gamma * total
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--driver", default="crowd-lover")
    parser.add_argument("--density", default="low")
    parser.add_argument("--seed", type=int, default=4000)
    parser.add_argument("--cycles", type=int, default=32_000, help="training before the probe")
    parser.add_argument("--probe", type=int, default=2_000, help="cycles of the run in which choices are branched")
    parser.add_argument("--every", type=int, default=4, help="branch every N-th choice")
    parser.add_argument("--horizon", type=int, default=500, help="cycles each branch drives on")
    parser.add_argument("--gamma", type=float, default=None,
                        help="discount of the branches' returns (default: the learner's); the values offered stay the learner's")
    parser.add_argument("--config", default=None, help="TOML file with [learner] settings")
    parser.add_argument("--plan", default="plans/drive.icarus")
    args = parser.parse_args()
    branching = Branching(args)
    run = branching.fresh()
    for _ in range(args.cycles):
        run.step()
    learner_gamma = run.learner.settings.gamma
    gamma = learner_gamma if args.gamma is None else args.gamma
    centring = run.learner.settings.reward_centering and learner_gamma < 1
    seen = watch_choices(run)
    options = defaultdict(lambda: {"applied": 0, "taken": 0, "offered": [], "returns": []})
    points, met = [], 0
    for _ in range(args.probe):
        state = run.state()
        before = len(seen)
        run.step()
        for key, candidates, values, pick in seen[before:]:
            if len(candidates) < 2:
                continue
            met += 1
            if met % args.every:
                continue
            offset = run.learner.rewards.mean / (1 - learner_gamma) if centring else 0.0
            returns = [discounted(branch_rewards(branching, state, key, c.site.index, args.horizon), gamma)
                       for c in candidates]
            for c, value, ret in zip(candidates, values, returns):
                row = options[c.site.key]
                row["applied"] += 1
                row["taken"] += c is pick
                row["offered"].append(value + offset)
                row["returns"].append(ret)
            best = max(range(len(returns)), key=returns.__getitem__)
            chosen = candidates.index(pick)
            points.append((key, chosen == best, returns[best] - returns[chosen], candidates[chosen].site.key))
    print(f"{args.driver}, {args.density} density, seed {args.seed}: {len(points)} choices branched of {met} "
          f"met in cycles {args.cycles + 1}-{args.cycles + args.probe}; returns over {args.horizon} cycles, "
          f"gamma {gamma}")
    if not points:
        raise SystemExit(f"no choice between two or more options was branched: give a longer --probe or a smaller "
                         f"--every (met {met})")
    print("| option | applied | taken | value offered | return of its branch |")
    print("|---|---|---|---|---|")
    for key in sorted(options):
        row = options[key]
        print(f"| {key} | {row['applied']} | {row['taken']} | {statistics.fmean(row['offered']):.1f} | "
              f"{statistics.fmean(row['returns']):.1f} |")
    by_pick = defaultdict(list)
    for _, right, regret, picked in points:
        by_pick[picked].append((right, regret))
    print("| learner's pick | times | the best branch | regret: mean | median |")
    print("|---|---|---|---|---|")
    for picked, rows in sorted(by_pick.items()) + [("all", [(r, g) for _, r, g, _ in points])]:
        regrets = [g for _, g in rows]
        print(f"| {picked} | {len(rows)} | {sum(r for r, _ in rows) / len(rows):.0%} | "
              f"{statistics.fmean(regrets):.1f} | {statistics.median(regrets):.1f} |")


if __name__ == "__main__":
    main()
