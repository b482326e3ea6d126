"""A probe: one step of policy improvement from randomized choices, not from Sarsa's values.

benchmarks/order_evaluation.py shows that the greedy step on SHARSHA's values makes good orders worse:
each option's value is learned where that option is taken, so the options are compared on different
situations. This compares them on the same ones. For the first ``--explore`` cycles (12,000: as
long as SHARSHA explores) the skill takes the first applicable option, or with chance ``--epsilon``
a uniformly random one; at each random pick it records the choice point's numeric bindings (its
situation: for Avoid-trouble-ahead the time to impact, the gap, the speed deviation) and the option,
and later the discounted reward of the ``--horizon`` cycles that followed (γ 0.99). Then, per choice
point and option, a ridge regression of that return on the situation; from then on the skill takes
the option of highest predicted return. An option picked at random fewer than 30 times has no
regression and is not a candidate; where fewer than two of the applicable options have one (a choice
point never met, say), the skill keeps the base policy's pick: the first applicable option, or with
``--order DRIVER=LABEL`` that order, which is then also what the exploring phase follows. The window
is the paper's, the last 20,000 of 32,000 cycles: the trained policy against SHARSHA's runs on the
same seeds (``--trained DIR``, an experiment's folder).

Run:  python benchmarks/rollout_improvement.py --densities low --seed 4000 --runs 5 --trained RESULTS
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from order_policies import OrderChooser, _drive, driver_orders, parse_label  # noqa: E402
from run_options import add_run_options, check_tables, listed  # noqa: E402

from icarus_lang.experiments.summary import window_rewards  # noqa: E402
from icarus_lang.freeway.features import FEATURES  # noqa: E402
from icarus_lang.rewards import load_reward  # noqa: E402

GAMMA = 0.99
MIN_SAMPLES = 30  # random picks of an option before its regression is trusted
RIDGE = 1.0  # on standardised situations


def situation(frame, lane: int | None = None) -> list[float]:
    """A choice point's numeric bindings, slot by slot (0 where a slot holds no number), after a bias; with
    ``lane`` (1-3), also which lane the agent is in, one 0/1 flag per lane."""
    flags = [] if lane is None else [float(lane == k) for k in (1, 2, 3)]
    return [1.0, *(float(v) if type(v) in (int, float) else 0.0 for v in frame.env), *flags]


class RandomizedImprovement:
    """First applicable option, with chance ``epsilon`` a random one (recorded), until ``fit`` is called;
    then the option of highest predicted return."""

    def __init__(self, seed: int, epsilon: float, lane=None, base=None):
        self.random, self.epsilon = random.Random(seed), epsilon
        self.lane = lane  # None, or a function that reads the agent's lane
        self.base = base  # the policy improved on (an OrderChooser); None: the first applicable option
        self.cycle = 0
        self.samples: dict[tuple[str, int], list[tuple[list[float], int]]] = {}
        self.models: dict[tuple[str, int], np.ndarray] | None = None
        self.scales: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def choose(self, point, frame, candidates):
        if self.models is None:
            if len(candidates) > 1 and self.random.random() < self.epsilon:
                pick = candidates[self.random.randrange(len(candidates))]
                self.samples.setdefault((point.plan, pick.site.index), []).append((self._situation(frame), self.cycle))
                return pick
            return self._base(point, frame, candidates)
        scored = [(self._predict(point.plan, c.site.index, frame), i) for i, c in enumerate(candidates)]
        known = [(value, -i) for value, i in scored if value is not None]
        if len(known) < 2:
            return self._base(point, frame, candidates)
        return candidates[-max(known)[1]]

    def _base(self, point, frame, candidates):
        return candidates[0] if self.base is None else self.base.choose(point, frame, candidates)

    def _situation(self, frame) -> list[float]:
        return situation(frame, None if self.lane is None else self.lane())

    def _predict(self, plan: str, index: int, frame) -> float | None:
        weights = self.models.get((plan, index))
        if weights is None:
            return None
        mean, scale = self.scales[plan]
        x = (np.array(self._situation(frame)) - mean) / scale
        return float(x @ weights)

    def fit(self, rewards: list[float], horizon: int) -> None:
        """Regress each recorded pick's discounted return over ``horizon`` cycles (picks too recent for a whole
        horizon are left out) on its situation, per choice point and option."""
        r = np.array(rewards)
        discounts = GAMMA ** np.arange(horizon)
        returns = {key: [(x, float(r[t:t + horizon] @ discounts)) for x, t in picks if t + horizon <= len(r)]
                   for key, picks in self.samples.items()}
        self.models = {}
        for plan in {key[0] for key in returns}:
            rows = np.array([x for key, picks in returns.items() if key[0] == plan for x, _ in picks])
            if not len(rows):
                continue
            mean, scale = rows.mean(axis=0), rows.std(axis=0)
            mean[0], scale[0] = 0.0, 1.0  # the bias stays 1
            scale[scale == 0] = 1.0
            self.scales[plan] = (mean, scale)
            for (name, index), picks in returns.items():
                if name != plan or len(picks) < MIN_SAMPLES:
                    continue
                x = (np.array([p[0] for p in picks]) - mean) / scale
                y = np.array([p[1] for p in picks])
                penalty = RIDGE * np.eye(x.shape[1])
                penalty[0, 0] = 0.0
                self.models[(name, index)] = np.linalg.solve(x.T @ x + penalty, x.T @ y)


def run(task) -> dict:
    driver, density, seed, label, args = task
    table = load_reward(ROOT / "rewards" / f"{driver}.toml", FEATURES)
    base = OrderChooser(parse_label(label)) if label else None
    chooser = RandomizedImprovement(seed + 7919, args.epsilon, base=base)
    drive = _drive(args.plan, density, seed, chooser, args.cycles - args.window)
    if args.with_lane:
        chooser.lane = drive.world.sensor_functions["lane"]
    rewards, window = [], 0.0
    for cycle in range(args.cycles):
        chooser.cycle = cycle
        reward = table.reward(drive.step().features)
        rewards.append(reward)
        if cycle + 1 == args.explore:
            chooser.fit(rewards, args.horizon)
        if cycle >= args.cycles - args.window:
            window += reward
    return {"driver": driver, "density": density, "seed": seed, "reward": window / args.window,
            "lane_changes": drive.metrics.summary()["lane_changes"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_options(parser, densities="low", workers=2)
    parser.add_argument("--explore", type=int, default=12_000, help="cycles of randomized choices before the fit")
    parser.add_argument("--epsilon", type=float, default=0.5, help="chance of a random pick while exploring")
    parser.add_argument("--horizon", type=int, default=300, help="cycles of reward a pick's return counts")
    parser.add_argument("--order", action="append", default=[],
                        help="DRIVER=LABEL: improve on that order (order_policies.py's label) for that driver "
                             "instead of the first applicable option (repeatable)")
    parser.add_argument("--with-lane", action="store_true", help="the situation also says which lane the agent is in")
    parser.add_argument("--trained", type=Path, default=None, help="an experiment's folder on the same seeds")
    args = parser.parse_args()
    if not 0 < args.explore <= args.cycles - args.window:
        parser.error("--explore must end before the window begins")
    drivers = listed(args.drivers)
    check_tables(parser, drivers)
    orders = driver_orders(parser, args.order, drivers)
    densities = listed(args.densities)
    trained = window_rewards(args.trained / "runs.csv") if args.trained else {}
    tasks = [(d, den, s, orders.get(d), args) for den in densities for d in drivers
             for s in range(args.seed, args.seed + args.runs)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run, tasks))
    print(f"window reward per cycle, mean (min / max) over seeds {args.seed}-{args.seed + args.runs - 1}; "
          f"explore {args.explore} cycles at epsilon {args.epsilon}, horizon {args.horizon}"
          f"{', the lane in the situation' if args.with_lane else ''}")
    print("| density | driver | randomized improvement | lane changes, median | SHARSHA | better than SHARSHA in |")
    print("|---|---|---|---|---|---|")
    for density in densities:
        for driver in drivers:
            rows = [r for r in results if r["driver"] == driver and r["density"] == density]
            values = [r["reward"] for r in rows]
            mine = {r["seed"]: r["reward"] for r in rows}
            theirs = {s: trained[(density, driver, s)] for s in mine if (density, driver, s) in trained}
            sharsha = (f"{statistics.fmean(theirs.values()):.3g}" if theirs else "-")
            better = f"{sum(mine[s] > v for s, v in theirs.items())} of {len(theirs)}" if theirs else "-"
            print(f"| {density} | {driver} | {statistics.fmean(values):.3g} ({min(values):.3g} / {max(values):.3g}) | "
                  f"{statistics.median(r['lane_changes'] for r in rows):g} | {sharsha} | {better} |")


if __name__ == "__main__":
    main()
