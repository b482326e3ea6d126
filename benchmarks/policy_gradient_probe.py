"""Probe: does online policy gradient over option preferences find what SHARSHA misses?

SHARSHA's values see the world through calling paths and plan bindings, which alias many
situations; Sarsa's fixed point under such aliasing can be far from the best memoryless policy
(Singh, Jaakkola & Jordan 1994), which a policy-gradient method climbs toward instead. This drives
the skill with OLPOMDP (Baxter & Bartlett 2001) over one preference per option of each choice point
(no features: a stochastic option order): at a choice, option o with probability softmax(theta) over
the applicable ones; every cycle z <- beta z + grad log pi and theta <- theta + alpha (r - rbar) / sd z,
rbar and sd the reward's running mean and spread (icarus_lang/learning/running.py). It is a probe,
not a learner of the product: it compares its window reward with an experiment's fixed policies and
trained runs on the same seeds (``--against``, an ``icarus experiment`` folder).

Run:  python benchmarks/policy_gradient_probe.py --against results --seed 4000 --runs 5 [--alpha 0.01]
          [--beta 0.99] [--densities low,high] [--drivers airport,goldfish] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import math
import random
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from run_options import listed  # noqa: E402

from icarus_lang.agent import EXPLORATION_SEED  # noqa: E402
from icarus_lang.experiments.policies import window_reward  # noqa: E402
from icarus_lang.experiments.protocol import PAPER_DRIVERS  # noqa: E402
from icarus_lang.experiments.summary import window_rewards  # noqa: E402
from icarus_lang.learning.running import RunningMoments  # noqa: E402


class PolicyGradient:
    """OLPOMDP over one preference per option of each choice point; a chooser for the interpreter."""

    def __init__(self, seed: int, alpha: float, beta: float):
        self.random = random.Random(seed + EXPLORATION_SEED)
        self.alpha, self.beta = alpha, beta
        self.theta: dict[str, list[float]] = {}
        self.trace: dict[str, list[float]] = {}
        self.rewards = RunningMoments(0.001)

    def choose(self, point, frame, candidates):
        theta = self.theta.setdefault(point.plan, [0.0] * len(point.options))
        trace = self.trace.setdefault(point.plan, [0.0] * len(point.options))
        indices = [c.site.index for c in candidates]
        top = max(theta[i] for i in indices)
        weights = [math.exp(theta[i] - top) for i in indices]
        total = sum(weights)
        pick = self.random.choices(range(len(indices)), weights)[0]
        for k, i in enumerate(indices):
            trace[i] += (k == pick) - weights[k] / total
        return candidates[pick]

    def rank(self, point, frame, candidates):
        raise NotImplementedError("the probe drives investigate-mode choice points only")

    def reward(self, r: float) -> None:
        self.rewards.add(r)
        step = self.alpha * (r - self.rewards.mean) / (math.sqrt(self.rewards.variance) or 1.0)
        for point, trace in self.trace.items():
            theta = self.theta[point]
            for i, e in enumerate(trace):
                theta[i] += step * e
                trace[i] = e * self.beta


def run(task) -> dict:
    from icarus_lang import load
    from icarus_lang.experiments.worlds import build_world
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.run import Drive, parse_density
    from icarus_lang.rewards import load_reward
    from icarus_lang.settings import load_settings

    driver, density, seed, args = task
    table = load_reward(ROOT / "rewards" / f"{driver}.toml", FEATURES)
    world = build_world("freeway", load_settings(None).freeway_at(parse_density(density)), seed)
    chooser = PolicyGradient(seed, args.alpha, args.beta)
    drive = Drive(load(ROOT / args.plan, world.vocabulary), world, chooser=chooser,
                  record_from=args.cycles - args.window)
    total = 0.0
    for cycle in range(args.cycles):
        r = table.reward(drive.step().features)
        chooser.reward(r)
        if cycle >= args.cycles - args.window:
            total += r
    return {"driver": driver, "density": density, "seed": seed, "reward": total / args.window,
            "metrics": drive.metrics.summary(), "theta": chooser.theta}


def fixed_feature_means(folder: Path, density: str, seed: int) -> list[dict[str, float]]:
    """The window's mean reward features of every fixed policy an experiment drove at ``seed``."""
    return [json.loads(path.read_text())["feature_means"]
            for path in sorted((folder / "runs" / "policies" / "paper" / density).glob(f"*/seed{seed}.json"))]


def fixed_rewards(folder: Path, density: str, weights: dict, seed: int) -> list[float]:
    return [window_reward(weights, means) for means in fixed_feature_means(folder, density, seed)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, required=True, help="an icarus experiment folder on the same seeds")
    parser.add_argument("--plan", default="plans/drive.icarus")
    parser.add_argument("--drivers", default=",".join(PAPER_DRIVERS))
    parser.add_argument("--densities", default="low,high")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--cycles", type=int, default=32_000)
    parser.add_argument("--window", type=int, default=20_000)
    parser.add_argument("--alpha", type=float, default=0.01, help="step size, per reward standard deviation")
    parser.add_argument("--beta", type=float, default=0.99, help="decay of the gradient trace per cycle")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()

    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.rewards import load_reward

    drivers = listed(args.drivers)
    densities = listed(args.densities)
    seeds = range(args.seed, args.seed + args.runs)
    trained = window_rewards(args.against / "runs.csv")
    tasks = [(d, den, s, args) for den in densities for d in drivers for s in seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run, tasks))
    print(f"alpha {args.alpha}, beta {args.beta}; window reward, mean (min / max) over seeds {seeds[0]}-{seeds[-1]}; "
          "beats: seeds in which it beats every fixed policy of --against")
    print("| density | driver | policy gradient | beats | SHARSHA (--against) | beats |")
    print("|---|---|---|---|---|---|")
    for den in densities:
        fixed_means = {s: fixed_feature_means(args.against, den, s) for s in seeds}  # read once, for every table
        for driver in drivers:
            weights = load_reward(ROOT / "rewards" / f"{driver}.toml", FEATURES).weights
            mine = {r["seed"]: r["reward"] for r in results if r["driver"] == driver and r["density"] == den}
            fixed = {s: [window_reward(weights, m) for m in fixed_means[s]] for s in seeds}
            theirs = {s: trained.get((den, driver, s)) for s in seeds}

            def beats(values):
                return sum(v is not None and bool(fixed[s]) and v > max(fixed[s]) for s, v in values.items())

            def spread(values):
                v = [x for x in values.values() if x is not None]
                return f"{statistics.fmean(v):.3g} ({min(v):.3g} / {max(v):.3g})" if v else "-"

            print(f"| {den} | {driver} | {spread(mine)} | {beats(mine)}/{len(seeds)} | {spread(theirs)} | "
                  f"{beats(theirs)}/{len(seeds)} |")


if __name__ == "__main__":
    main()
