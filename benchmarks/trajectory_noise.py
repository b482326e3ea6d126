"""How much of a window reward is the traffic's trajectory? One fixed policy, one seed, many perturbations.

The policy-quality check (icarus_lang/experiments/policies.py) pairs a trained run with fixed-policy
runs of the same seed, but their traffic is the same only until their first different action: from
then on the cars around the agent differ. This drives one fixed order policy (by default the skill's
source order, the first-applicable policy) at each seed ``--perturbations`` times, each time with the
exploration a learner has (a uniformly random option with chance ε, 0.2 falling to 0 at cycle
12,000, SHARSHA's default schedule), from its own random stream; the policy in the measured window
(the last 20,000 of 32,000 cycles) is the same every time. One run serves every reward table.

Per table it reports the spread between seeds (the standard deviation of the seeds' means), the
spread within a seed (the pooled standard deviation over perturbations: what the trajectory alone
does), and the advantage in mean window reward that a policy needs over this one to beat it in a
paired seed with probability 0.84, which makes 9 or more of 10 seeds an even chance: 0.99 standard
deviations of the difference of two runs, sqrt(2) times the within-seed spread, for runs as
independent as two perturbations are. It also counts the runs that spent the whole window in one
lane: a policy that changes lanes only to get round a slower car stays where exploration left it.
``--explore-among "Avoid-trouble-ahead:0,1"`` explores only between cruising and slowing down, so
that the lane stays the policy's and what differs is the traffic alone.

Run:  python benchmarks/trajectory_noise.py --densities low --seed 4000 --runs 5 --perturbations 5
          [--order "Avoid-trouble-ahead:1"] [--explore-among "Avoid-trouble-ahead:0,1"]
          [--plan plans/drive.icarus] [--workers 2]
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from order_policies import OrderChooser, _drive, parse_label  # noqa: E402
from run_options import add_run_options, check_tables, listed  # noqa: E402

from icarus_lang.experiments.policies import window_reward  # noqa: E402
from icarus_lang.experiments.runner import feature_means  # noqa: E402
from icarus_lang.freeway.features import FEATURES  # noqa: E402
from icarus_lang.learning import SharshaSettings  # noqa: E402
from icarus_lang.rewards import load_reward  # noqa: E402

# The paired win probability that makes 9 or more wins of 10 an even chance, and its normal quantile.
WIN_PROBABILITY = 0.84
QUANTILE = statistics.NormalDist().inv_cdf(WIN_PROBABILITY)


class ExploringOrder(OrderChooser):
    """An order policy that, while ε lasts, takes a uniformly random option with chance ε; with ``among``
    ({choice point: option indices}), only among those options of those points, and nowhere else."""

    def __init__(self, orders: dict[str, tuple[int, ...]], seed: int, among: dict[str, tuple[int, ...]] | None = None):
        super().__init__(orders)
        self.random, self.epsilon, self.cycle, self.among = random.Random(seed), SharshaSettings().epsilon, 0, among

    def choose(self, point, frame, candidates):
        epsilon = self.epsilon.at(self.cycle)
        if epsilon and self.random.random() < epsilon:
            allowed = candidates if self.among is None else [
                c for c in candidates if c.site.index in self.among.get(point.plan, ())]
            if allowed:
                return allowed[self.random.randrange(len(allowed))]
        return super().choose(point, frame, candidates)


def run(task) -> dict:
    plan, density, seed, perturbation, order, among, cycles, window = task
    chooser = ExploringOrder(order, 7919 * perturbation + seed, among)
    drive = _drive(plan, density, seed, chooser, cycles - window)

    def step():
        chooser.cycle = drive.cycle
        return drive.step()

    means = feature_means(step, cycles, window)
    lanes = drive.metrics.summary()
    return {"density": density, "seed": seed, "perturbation": perturbation, "feature_means": means,
            "one_lane": max(lanes[f"lane_{side}"] for side in ("left", "center", "right")) >= 0.999}


def noise(rewards: dict[int, list[float]]) -> dict:
    """{seed: [window reward per perturbation]} -> between- and within-seed spread, and the advantage needed."""
    means = [statistics.fmean(v) for v in rewards.values()]
    within = math.sqrt(statistics.fmean(statistics.variance(v) for v in rewards.values()))
    return {"mean": statistics.fmean(means), "between": statistics.stdev(means) if len(means) > 1 else 0.0,
            "within": within, "needed": QUANTILE * math.sqrt(2) * within,
            "range": max(max(v) - min(v) for v in rewards.values())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_options(parser, densities="low", workers=2)
    parser.add_argument("--order", default="", help="order_policies.py's label; default: source order")
    parser.add_argument("--explore-among", default="",
                        help="explore only among these options (a label: PLAN:i,j ...); default: every option")
    parser.add_argument("--perturbations", type=int, default=5)
    args = parser.parse_args()
    if args.perturbations < 2:
        parser.error("--perturbations must be at least 2: the within-seed spread needs two runs")
    try:
        order = parse_label(args.order) if args.order else {}
        among = parse_label(args.explore_among) if args.explore_among else None
    except ValueError:
        parser.error("--order and --explore-among take PLAN:i,j,... (option indices), e.g. Avoid-trouble-ahead:0,1")
    densities = listed(args.densities)
    drivers = listed(args.drivers)
    check_tables(parser, drivers)
    tables = {d: load_reward(ROOT / "rewards" / f"{d}.toml", FEATURES).weights for d in drivers}
    tasks = [(args.plan, density, seed, p, order, among, args.cycles, args.window) for density in densities
             for seed in range(args.seed, args.seed + args.runs) for p in range(args.perturbations)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run, tasks))
    explored = f", exploring among {args.explore_among}" if args.explore_among else ""
    print(f"{args.order or 'source order'}{explored}: window reward per cycle at seeds {args.seed}-{args.seed + args.runs - 1}, "
          f"{args.perturbations} perturbed runs each; spread: standard deviation; advantage needed: over this "
          f"policy, to beat it in a paired seed with probability {WIN_PROBABILITY} (9 of 10 seeds an even chance)")
    print("| density | driver | mean | between seeds | within a seed | widest range within a seed | advantage needed |")
    print("|---|---|---|---|---|---|---|")
    for density in densities:
        here = [r for r in results if r["density"] == density]
        print(f"{density}: {sum(r['one_lane'] for r in here)} of {len(here)} runs spent the whole window in one lane")
    for density in densities:
        for driver, weights in tables.items():
            rewards: dict[int, list[float]] = {}
            for r in results:
                if r["density"] == density:
                    rewards.setdefault(r["seed"], []).append(window_reward(weights, r["feature_means"]))
            n = noise(rewards)
            print(f"| {density} | {driver} | {n['mean']:.3g} | {n['between']:.3g} | {n['within']:.3g} | "
                  f"{n['range']:.3g} | {n['needed']:.3g} |")


if __name__ == "__main__":
    main()
