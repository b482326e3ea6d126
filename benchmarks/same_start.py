"""The trained policy against fixed policies from the same moment: the window's start of the trained run.

The experiment's policy-quality check drives each fixed policy from the seed's start, so over the
window a fixed run and a trained run share the seed but not the lane or traffic around the agent:
12,000 cycles of exploration left the trained run wherever they left it (docs/learning.md, "The
lane, not the traffic"). This separates the two: each trained run (the paper's protocol) is
checkpointed at the window's start (``icarus_lang/checkpoint.py``) and, besides going on as the
trained run, is restored once per fixed policy, which then chooses for the whole window (the first
applicable option, or uniformly at random from its own stream as in the experiment). All three
start from one state: the same lane, traffic and speed. Per driver and density it prints each
policy's window reward per cycle (mean, min / median / max) and in how many seeds the trained policy
earns more than both fixed policies from that start (and ties: the same reward, as when it
chooses as the first policy does all window), beside the same count for fixed policies driven
from the seed's start (``--against RESULTS``, an experiment's folder at the same seeds; its
``claims.json``), which is the experiment's reading.

``--variants`` adds the trained policy with options taken away, from the same start and learning on as
the trained run does: ``no-lane-changes`` (the lane changes of both choice points of plans/drive.icarus
dropped whenever another option applies) and ``cruise-first`` (safe-cruise whenever it applies, the
learner's choice otherwise). They say which of its choices a trained policy loses by.

Run:  python benchmarks/same_start.py --seed 4000 --runs 5 [--densities low,high] [--drivers airport,safe]
          [--config FILE] [--against RESULTS] [--variants no-lane-changes,cruise-first] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from run_options import add_run_options, check_tables, listed  # noqa: E402

from icarus_lang.experiments.policies import spread_text  # noqa: E402

POLICIES = ("first", "random")
LANE_CHANGES = ("move-left", "move-right")  # plans/drive.icarus's lane-change options


def _no_lane_changes(candidates):
    kept = [c for c in candidates if c.site.callee not in LANE_CHANGES]
    return kept or candidates


def _cruise_first(candidates):
    cruise = [c for c in candidates if c.site.callee == "safe-cruise"]
    return cruise or candidates


VARIANTS = {"no-lane-changes": _no_lane_changes, "cruise-first": _cruise_first}  # the candidates the learner sees


def masked(learner, keep):
    """``learner.choose`` offered only the candidates ``keep`` keeps (the one kept, without asking it)."""
    choose = learner.choose

    def choose_among(point, frame, candidates):
        kept = keep(candidates)
        return kept[0] if len(kept) == 1 else choose(point, frame, kept)
    return choose_among


def one_seed(driver: str, density: str, seed: int, cycles: int, window: int, plan: str, config: str | None,
             variants: tuple[str, ...] = ()) -> dict:
    """The trained run's window reward and each fixed policy's (and variant's) from the trained run's state at
    the window's start."""
    from icarus_lang.experiments.policies import chooser
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.run import parse_density
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward
    from icarus_lang.settings import load_settings

    settings = load_settings(config)
    reward = load_reward(ROOT / f"rewards/{driver}.toml", FEATURES)
    freeway = settings.freeway_at(parse_density(density))  # as the experiment's runs (runner.job_settings)

    def fresh() -> Training:
        return Training(ROOT / plan, reward=reward, freeway=freeway, learner=settings.learner, seed=seed,
                        cycles=cycles, window=window, diagnostics=None)

    def window_reward(run: Training) -> float:
        return sum(run.step().reward for _ in range(window)) / window

    trained = fresh()
    for _ in range(cycles - window):
        trained.step()
    start = trained.state()
    rewards = {"trained": window_reward(trained)}
    for name in POLICIES:
        run = fresh()
        run.restore(start)
        fixed = chooser(name, seed)
        run.learner.choose, run.learner.rank = fixed.choose, fixed.rank  # the learner still learns, unheeded
        rewards[name] = window_reward(run)
    for name in variants:
        run = fresh()
        run.restore(start)
        run.learner.choose = masked(run.learner, VARIANTS[name])
        rewards[name] = window_reward(run)
    return {"driver": driver, "density": density, "seed": seed, **rewards}


def beats(rows: list[dict]) -> tuple[int, int]:
    """Seeds in which the trained policy earns more than every fixed one, and those in which it ties the best."""
    best = [max(r[p] for p in POLICIES) for r in rows]
    return sum(r["trained"] > b for r, b in zip(rows, best)), sum(r["trained"] == b for r, b in zip(rows, best))


def from_seed_start(results: Path | None) -> dict:
    """(density, driver) -> seeds in which the experiment's trained runs beat both fixed policies driven from
    the seed's start, from its claims.json."""
    if results is None:
        return {}
    report = json.loads((results / "claims.json").read_text())
    return {(r["density"], r["driver"]): r["beats_all"] for r in report["policy_quality"] if r["study"] == "paper"}



def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_options(parser, densities="low,high")
    parser.add_argument("--config", default=None, help="TOML file with [freeway] and [learner] settings")
    parser.add_argument("--against", type=Path, default=None,
                        help="an experiment's results folder at the same seeds, for its own reading (claims.json)")
    parser.add_argument("--variants", default="", help=f"comma-separated, of {', '.join(VARIANTS)}: the trained "
                                                       "policy with options taken away, from the same start")
    args = parser.parse_args()
    variants = tuple(listed(args.variants))
    if any(v not in VARIANTS for v in variants):
        parser.error(f"--variants: each of {', '.join(VARIANTS)}")
    drivers = listed(args.drivers)
    check_tables(parser, drivers)
    densities = listed(args.densities)
    seeds = range(args.seed, args.seed + args.runs)
    jobs = [(k, d, s, args.cycles, args.window, args.plan, args.config, variants)
            for d in densities for k in drivers for s in seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(one_seed, *zip(*jobs)))
    experiment = from_seed_start(args.against)
    print(f"seeds {seeds.start}-{seeds.stop - 1}, {args.cycles} cycles, the last {args.window} measured; window reward "
          "per cycle, mean (min / median / max); fixed policies from the trained run's state at the window's start")
    extra = "".join(f" trained, {v} |" for v in variants)
    print(f"| density | driver | trained | first | random |{extra} trained beats both, same start | from the seed's start |")
    print("|---|---|---|---|---|" + "---|" * len(variants) + "---|---|")
    total = [0, 0, 0]
    for density in densities:
        for driver in drivers:
            rows = [r for r in runs if (r["density"], r["driver"]) == (density, driver)]
            (won, tied), theirs = beats(rows), experiment.get((density, driver))
            total[0] += won
            total[1] += len(rows)
            total[2] += theirs or 0
            cells = " | ".join(spread_text([r[p] for r in rows]) for p in ("trained", *POLICIES, *variants))
            print(f"| {density} | {driver} | {cells} | {won} of {len(rows)}{f' ({tied} tied)' if tied else ''} | {'-' if theirs is None else theirs} |")
    print(f"cells: {total[0]} of {total[1]} from the same start" + (f", {total[2]} from the seed's start" if experiment else ""))


if __name__ == "__main__":
    main()
