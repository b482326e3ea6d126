"""Does SHARSHA keep a good fixed order once it has valued it? One step of policy iteration from an order.

benchmarks/order_policies.py finds fixed option orders that earn more than the trained policy for
most tables. If Sarsa's values could represent such an order's worth, an order would be near a
fixed point of SHARSHA: the greedy policy of the values learned while following the order would
take what the order takes, and Sarsa started from those values would stay there. This measures it,
per driver and seed, in three phases of one run (the default learner and schedules):

1. **evaluate** (``--cycles``, the paper's 32,000): the skill follows the order, exploring as
   SHARSHA does (a uniformly random option with the learner's chance ε, 0.2 falling to 0 at cycle
   12,000), while SHARSHA learns on its stacks (Sarsa evaluating the order's policy); over the last
   ``--window`` cycles, the order's reward per cycle, and how often the learner's greedy choice
   would differ from the order's at a choice between two or more options;
2. **greedy** (``--window`` cycles): the greedy policy of those values, learning off: one step of
   policy improvement;
3. **continue** (``--cycles`` cycles, the last ``--window`` measured): Sarsa continues from those
   values, greedy and learning (its schedules have ended): where it settles when started from the
   order instead of from zero.

Run:  python benchmarks/order_evaluation.py --densities low --seed 4000 --runs 5 \\
          --order "airport=Avoid-trouble-ahead:2,3,0,1" --order "goldfish=Avoid-trouble-ahead:0,3,2,1"
An order is ``DRIVER=LABEL``, LABEL in order_policies.py's form (``PLAN:i,j,... PLAN:...``, option
indices in source order; a choice point not named keeps source order).
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from order_policies import OrderChooser, driver_orders, parse_label  # noqa: E402
from run_options import add_run_options, checked_densities  # noqa: E402

from icarus_lang.freeway.features import FEATURES  # noqa: E402
from icarus_lang.freeway.run import parse_density  # noqa: E402
from icarus_lang.freeway.train import Training  # noqa: E402
from icarus_lang.learning import Learner  # noqa: E402
from icarus_lang.rewards import load_reward  # noqa: E402
from icarus_lang.settings import load_settings  # noqa: E402


class FollowOrder:
    """Takes the order's option at every choice, or with the learner's exploration chance ε a uniformly
    random one (so that every option is tried, as SHARSHA tries them, and none is left at its starting
    value), while asking the learner for its values; counts the choices, with two or more options and
    ε spent, at which the learner's greedy pick (the first of the highest value) differs from the order's."""

    def __init__(self, learner, order: OrderChooser, seed: int):
        self.learner, self.order = learner, order
        self.random = random.Random(seed)
        self.choices = self.disagreements = 0

    def choose(self, point, frame, candidates):
        learner = self.learner
        learner.choose(point, frame, candidates)
        pick = self.order.choose(point, frame, candidates)
        epsilon = learner.settings.epsilon.at(learner.cycle)
        if epsilon and self.random.random() < epsilon:
            return candidates[self.random.randrange(len(candidates))]
        if len(candidates) > 1 and not epsilon:
            scored = learner.last_values[id(frame)]
            greedy = max(scored, key=lambda pair: pair[1])[0]
            self.choices += 1
            self.disagreements += greedy is not pick
        return pick

    def rank(self, point, frame, candidates):
        self.learner.rank(point, frame, candidates)
        return self.order.rank(point, frame, candidates)


def reward_per_cycle(training: Training, cycles: int, window: int) -> float:
    """Run ``cycles`` cycles; the mean reward per cycle over the last ``window``."""
    total = 0.0
    for k in range(cycles):
        reward = training.step().reward
        if k >= cycles - window:
            total += reward
    return total / window


def run(task: tuple) -> dict:
    driver, density, seed, label, args = task
    reward = load_reward(ROOT / "rewards" / f"{driver}.toml", FEATURES)
    settings = load_settings(None)
    training = Training(ROOT / args.plan, reward=reward, cycles=args.cycles, seed=seed,
                        freeway=settings.freeway_at(parse_density(density)), learner=settings.learner,
                        diagnostics=None)
    learner, interpreter = training.learner, training.drive.interpreter
    follow = FollowOrder(learner, OrderChooser(parse_label(label)), seed)
    interpreter.chooser = follow
    evaluated = reward_per_cycle(training, args.cycles, args.window)
    disagreement = follow.disagreements / follow.choices if follow.choices else 0.0
    # Phase 2 drives a frozen copy of the values, traces folded in, as `icarus run --model` would.
    frozen = Learner(learner.settings.frozen(), seed=seed, functions=training.drive.trained_functions(),
                     cycle=learner.cycle)
    interpreter.chooser = training.drive.learner = frozen
    greedy = reward_per_cycle(training, args.window, args.window)
    interpreter.chooser = training.drive.learner = learner
    training.drive.reward = None  # the stack the learner last saw is 20,000 cycles old: no update across the gap
    continued = reward_per_cycle(training, args.cycles, args.window)
    return {"driver": driver, "density": density, "seed": seed, "order": label, "evaluated": evaluated,
            "disagreement": disagreement, "greedy": greedy, "continued": continued}


def spread(values: list[float]) -> str:
    return f"{statistics.fmean(values):.3g} ({min(values):.3g} / {max(values):.3g})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_options(parser, densities="low", workers=2, drivers=False)
    parser.add_argument("--order", action="append", required=True, help="DRIVER=LABEL (repeatable)")
    args = parser.parse_args()
    orders = driver_orders(parser, args.order)
    densities = checked_densities(parser, args.densities)
    tasks = [(driver, density, seed, label, args) for density in densities for driver, label in orders.items()
             for seed in range(args.seed, args.seed + args.runs)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run, tasks))
    print(f"reward per cycle over the last {args.window} cycles of each phase: mean (min / max) over seeds "
          f"{args.seed}-{args.seed + args.runs - 1}; greedy differs: share of choices between two or more "
          "options at which the learner's greedy pick differs from the order's, while following it")
    print("| density | driver | order | following it | greedy differs | greedy, learning off | Sarsa continued |"
          " continued below the order in |")
    print("|---|---|---|---|---|---|---|---|")
    for density in densities:
        for driver, label in orders.items():
            rows = [r for r in results if r["driver"] == driver and r["density"] == density]
            below = sum(r["continued"] < r["evaluated"] for r in rows)
            print(f"| {density} | {driver} | {label} | {spread([r['evaluated'] for r in rows])} | "
                  f"{statistics.fmean(r['disagreement'] for r in rows):.0%} | {spread([r['greedy'] for r in rows])} | "
                  f"{spread([r['continued'] for r in rows])} | {below} of {len(rows)} |")


if __name__ == "__main__":
    main()
