"""By how much does the greedy choice beat the skill's first option, and where were the values read?

Issue 10 lists as a candidate cause that "the greedy policy locks in on small value differences". This
trains each driver as the experiment does (the paper's protocol) and, at every choice between two or
more options once exploration has ended (cycle 12,000 on), records:

- whether the greedy pick is the first applicable option, and if not its margin over it, in units of
  the running root mean square TD error (the noise the updates leave: ``temperature_unit = "td-error"``);
- for each option offered, how far its features lie from where that option's own value function was
  trained: the largest |z| of its features under its own running mean and standard deviation, before
  the clip (``clip``, 5 by default). A linear value read at 5 of its own standard deviations is an
  extrapolation, and the options at one choice are each normalised by their own statistics.

Per driver and density it prints the share of choices whose greedy pick is not the first option, the
margins of those (median and 90th percentile), the share of choices at which the option valued highest
and the first option were each read beyond 3 of their own standard deviations, and the window reward.

Run:  python benchmarks/choice_margins.py --seed 4000 --runs 5 [--densities low,high] [--drivers crowd-lover]
          [--config FILE] [--workers 2]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from run_options import add_run_options, check_tables, checked_densities, listed  # noqa: E402

from icarus_lang.experiments.policies import window_reward  # noqa: E402
from icarus_lang.experiments.runner import feature_means  # noqa: E402

FAR = 3.0  # standard deviations of an option's own data beyond which its value counts as read far out


def largest_z(vf, raw: list[float]) -> float:
    """The largest |z| of the features after the bias, under the function's own statistics, unclipped."""
    mean, std = vf.mean, vf.std()
    return max((abs(x - m) / s for x, m, s in zip(raw[1:], mean[1:], std[1:]) if s > 1e-9), default=0.0)


def run(task) -> dict:
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.run import parse_density
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward
    from icarus_lang.settings import load_settings

    plan, driver, density, seed, config, cycles, window = task
    settings = load_settings(Path(config) if config else None)
    learner = settings.learner
    reward = load_reward(ROOT / "rewards" / f"{driver}.toml", FEATURES)
    training = Training(ROOT / plan, reward=reward, freeway=settings.freeway_at(parse_density(density)),
                        learner=learner, seed=seed, cycles=cycles, window=window, diagnostics=None)
    agent = training.learner
    squares = agent.td_squares
    explored_until = learner.epsilon.cycles if learner.epsilon.end == 0 else cycles
    choose, records = agent.choose, []

    def observing(point, frame, candidates):
        picked = choose(point, frame, candidates)
        if agent.cycle >= explored_until and len(candidates) > 1:
            values = [v for _, v in agent.last_values[id(frame)]]
            best = max(range(len(values)), key=values.__getitem__)
            far = [largest_z(e.vf, e.raw) for e in (agent.encoder.encode(c.value if c.frame is None else c.frame)
                                                    for c in (candidates[best], candidates[0]))]
            noise = math.sqrt(squares.mean)
            records.append((best != 0, (values[best] - values[0]) / noise if noise else math.nan, *far))
        return picked

    agent.choose = observing
    if learner.temperature_unit != "td-error":  # the TD error's running mean square is kept only for a softmax
        update = agent.update

        def updating(previous, reward_now, next_primitive):
            update(previous, reward_now, next_primitive)
            squares.add(agent.td_error * agent.td_error)

        agent.update = updating
    means = feature_means(training.drive.step, cycles, window)
    return {"driver": driver, "density": density, "seed": seed, "records": records,
            "reward": window_reward(dict(reward.weights), means)}


def quantile(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[round(q * (len(values) - 1))] if values else math.nan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_options(parser, densities="low", workers=2)
    parser.add_argument("--config", default="", help="a TOML file with [learner] settings (default: the code's)")
    args = parser.parse_args()
    drivers = listed(args.drivers)
    check_tables(parser, drivers)
    densities = checked_densities(parser, args.densities)
    tasks = [(args.plan, driver, density, seed, args.config, args.cycles, args.window)
             for density in densities for driver in drivers for seed in range(args.seed, args.seed + args.runs)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run, tasks))
    print(f"choices once exploration ended, seeds {args.seed}-{args.seed + args.runs - 1}; margin: the greedy "
          f"value over the first option's, in running RMS TD errors; far: read beyond {FAR:g} of the option's own "
          "standard deviations")
    print("| density | driver | choices | greedy not first | its margin, median / 90% | greedy pick far | first option far "
          "when not picked | window reward, mean (min / max) |")
    print("|---|---|---|---|---|---|---|---|")
    for density in densities:
        for driver in drivers:
            here = [r for r in results if r["driver"] == driver and r["density"] == density]
            records = [rec for r in here for rec in r["records"]]
            other = [rec for rec in records if rec[0]]
            margins = [rec[1] for rec in other if not math.isnan(rec[1])]
            rewards = [r["reward"] for r in here]
            share = lambda part, whole: f"{len(part) / len(whole):.0%}" if whole else "-"  # noqa: E731
            print(f"| {density} | {driver} | {len(records):,} | {share(other, records)} | "
                  f"{quantile(margins, 0.5):.2g} / {quantile(margins, 0.9):.2g} | "
                  f"{share([rec for rec in other if rec[2] > FAR], other)} | "
                  f"{share([rec for rec in other if rec[3] > FAR], other)} | "
                  f"{statistics.fmean(rewards):.3g} ({min(rewards):.3g} / {max(rewards):.3g}) |")


if __name__ == "__main__":
    main()
