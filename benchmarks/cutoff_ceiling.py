"""How many cutoffs can any driver make? Hand-written cutoff-seeking policies on section 3.5's skill.

The paper's road-rage claim asks for ten times the reckless teenager's cutoffs. Whether a learner
and a reward table can reach that depends first on whether the skill and the traffic allow that
many: a cutoff is a lane change started in front of a faster car within 300 ft behind, so it needs
a faster car coming up in the next lane and a gap to move into. This drives fixed policies made to
cut off as often as they can, on the skill and traffic of the experiment's road-rage study (low
density, ``plans/drive-flexible.icarus``), and prints their cutoffs over the window (min / median /
max over seeds, and the mean) beside the trained drivers' of an experiment on the same seeds:

- ``cutter-G``: at every choice, a lane change in front of a faster car at most G ft behind in the
  lane moved to whenever one applies; else a move right that is no cutoff (toward the slower lane,
  where the next cutoff can start); else the first applicable option.
- ``weaver``: a lane change whenever one applies (one that cuts off first); else the first option.

The window reward of each policy under the road-rage and reckless tables is printed too: a policy
that cuts off more and also earns more of road rage's own reward than its trained driver shows the
learner short of the table's optimum, one that earns less shows the table not asking for it.

Run:  python benchmarks/cutoff_ceiling.py --seed 10000 --runs 10 [--trained RESULTS] [--workers 2]
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from run_options import add_run_options, checked_densities, listed  # noqa: E402

from icarus_lang.experiments.policies import spread_text  # noqa: E402

PLAN = "plans/drive-flexible.icarus"
LANE_CHANGES = ("move-left", "move-right")
TABLES = ("road-rage", "reckless")


def cuts_off(candidate, most_behind: float) -> bool:
    """A lane change in front of a faster car at most ``most_behind`` ft behind (the skill's ?closing, ?gap)."""
    if candidate.site.callee not in LANE_CHANGES or candidate.frame is None:
        return False
    bindings = candidate.frame.bindings
    return bindings.get("?closing", 0) > 0 and 0 < bindings.get("?gap", 0) <= most_behind


class Cutter:
    """A cutoff whenever one applies; else a move right that is no cutoff; else the first option."""

    def __init__(self, most_behind: float):
        self.most_behind = most_behind

    def choose(self, point, frame, candidates):
        for candidate in candidates:
            if cuts_off(candidate, self.most_behind):
                return candidate
        for candidate in candidates:
            if candidate.site.callee == "move-right" and not cuts_off(candidate, float("inf")):
                return candidate
        return candidates[0]

    def rank(self, point, frame, candidates):  # the skill's choice points investigate: never called
        return list(candidates)


class Weaver(Cutter):
    """A lane change whenever one applies, one that cuts off first; else the first option."""

    def choose(self, point, frame, candidates):
        changes = [c for c in candidates if c.site.callee in LANE_CHANGES]
        return next((c for c in changes if cuts_off(c, self.most_behind)), changes[0] if changes else candidates[0])


def policy(name: str):
    if name == "weaver":
        return Weaver(300.0)
    if name.startswith("cutter-"):
        return Cutter(float(name.removeprefix("cutter-")))
    raise SystemExit(f"unknown policy {name!r}: expected cutter-G (G in ft) or weaver")


def drive(name: str, seed: int, density: str, cycles: int, window: int) -> dict:
    """One seed of one policy: the window's metrics and each table's window reward."""
    from icarus_lang import load
    from icarus_lang.experiments.policies import window_reward
    from icarus_lang.experiments.runner import feature_means
    from icarus_lang.experiments.worlds import build_world
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.freeway.run import Drive
    from icarus_lang.rewards import load_reward

    world = build_world("freeway", FreewaySettings().with_density(density), seed)  # as the experiment's runs
    program = load(ROOT / PLAN, world.vocabulary)
    agent = Drive(program, world, chooser=policy(name), record_from=cycles - window)
    means = feature_means(agent.step, cycles, window)
    rewards = {t: window_reward(load_reward(ROOT / f"rewards/{t}.toml", FEATURES).weights, means) for t in TABLES}
    return {"policy": name, "seed": seed, **agent.metrics.summary(), **{f"reward {t}": r for t, r in rewards.items()}}


def trained_rows(results: Path, seeds: range) -> dict[str, list[dict]]:
    """The road-rage study's runs of an experiment at these seeds, by driver."""
    rows: dict[str, list[dict]] = {}
    with open(results / "runs.csv", newline="") as file:
        for row in csv.DictReader(file):
            if row["study"] == "road-rage" and int(row["seed"]) in seeds:
                rows.setdefault(row["driver"], []).append(row)
    return rows



def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_options(parser, plan=False, drivers=False)
    parser.add_argument("--policies", default="cutter-150,cutter-300,cutter-1000,weaver")
    parser.add_argument("--trained", type=Path, default=None,
                        help="an experiment's results folder at the same seeds (its runs.csv)")
    args = parser.parse_args()
    seeds = range(args.seed, args.seed + args.runs)
    names = listed(args.policies)
    for name in names:
        policy(name)  # a bad name fails before any run
    density = checked_densities(parser, args.densities)[0]
    jobs = [(n, s, density, args.cycles, args.window) for n in names for s in seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(drive, *zip(*jobs)))
    reckless = None
    rows = []
    if args.trained is not None:
        for driver, found in sorted(trained_rows(args.trained, seeds).items()):
            cutoffs = [float(r["cutoffs"]) for r in found]
            rows.append((f"trained {driver}", cutoffs, [float(r["lane_changes"]) for r in found],
                         {"reward " + driver: [float(r["window_reward"]) for r in found]}))
            if driver == "reckless":
                reckless = statistics.fmean(cutoffs)
    for name in names:
        mine = [r for r in runs if r["policy"] == name]
        rows.append((name, [r["cutoffs"] for r in mine], [r["lane_changes"] for r in mine],
                     {f"reward {t}": [r[f"reward {t}"] for r in mine] for t in TABLES}))
    print(f"{density} density, seeds {seeds.start}-{seeds.stop - 1}, {args.cycles} cycles, the last {args.window} "
          f"measured; {PLAN}; mean (min / median / max)")
    print("| policy | cutoffs | × reckless (trained) | lane changes | window reward: road rage | reckless |")
    print("|---|---|---|---|---|---|")
    for name, cutoffs, changes, rewards in rows:
        ratio = f"{statistics.fmean(cutoffs) / reckless:.2f}×" if reckless else "-"
        cells = [spread_text(rewards[f"reward {t}"]) if f"reward {t}" in rewards else "" for t in TABLES]
        print(f"| {name} | {spread_text(cutoffs)} | {ratio} | {spread_text(changes)} | {' | '.join(cells)} |")
    if reckless:
        print(f"ten times the trained reckless teenager's cutoffs: {10 * reckless:.3g} a run")


if __name__ == "__main__":
    main()
