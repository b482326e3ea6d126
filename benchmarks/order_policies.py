"""What the skill allows: the best fixed option order of each choice point, per reward table.

A fixed policy's behaviour does not depend on the reward table, and the reward is linear in the
world's reward features, so one run of each policy serves every table (icarus_lang/experiments/
policies.py). This drives every distinct *order policy* (at each choice point, the first applicable
option in a fixed order of its options) on the experiment's skill, traffic and seeds, and reports
per table and density:

- the best order policy (one order for every seed, the best by its mean window reward) and what
  it earns, against a trained experiment's runs on the same seeds (``--trained DIR``);
- whether the tables' best orders differ: where two tables have the same best order, a policy
  that is best for one behaves exactly as the best for the other, so no reading of behaviour
  can tell them apart; the single-run identification over the best orders' runs says how far
  the best fixed behaviours the skill allows are apart (the method of the experiment report).

Two orders are the same policy when they agree up to the first option that applied every time
its choice point was met (those after it are never reached); a probe run of the random policy
(``--probe`` cycles, every seed) finds those options and the choice points ever met with two or
more applicable options. Runs are saved in --out (rerunning reuses them).

The best of many orders on the seeds it is measured on is an optimistic figure (it is chosen by
those seeds' luck too); ``--choose-on`` takes the runs of an earlier call at other seeds and
shows each table's best order there, driven on these seeds: an order chosen without them.

``--claims DIR`` writes the best (or chosen) orders' runs as an experiment's runs.csv, one driver per
table, and the paper's claims on them: which claims drivers that each take their table's best order meet.

Run:  python benchmarks/order_policies.py --densities low --seed 4000 --runs 5 --trained results/x
          [--plan plans/drive.icarus] [--drivers airport,safe] [--cycles 32000] [--window 20000]
          [--workers 2] [--out results/order-policies]
          [--choose-on results/order-policies/low-4000-5-32000.json [--only-chosen]] [--claims DIR]
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from run_options import add_run_options, check_tables, checked_densities, listed  # noqa: E402

from icarus_lang.experiments.policies import RandomChooser, spread_text, window_reward  # noqa: E402
from icarus_lang.experiments.protocol import PAPER_DRIVERS  # noqa: E402
from icarus_lang.experiments.reliability import identification  # noqa: E402
from icarus_lang.experiments.runner import feature_means, write_json  # noqa: E402
from icarus_lang.experiments.summary import window_rewards  # noqa: E402


class OrderChooser:
    """At each choice point, the first applicable option in that point's order (source order elsewhere)."""

    def __init__(self, orders: dict[str, tuple[int, ...]]):
        self.orders = orders

    def _position(self, candidate) -> int:
        order = self.orders.get(candidate.site.point.plan)
        index = candidate.site.index
        return order.index(index) if order is not None and index in order else len(order or ()) + index

    def choose(self, point, frame, candidates):
        return min(candidates, key=self._position)

    def rank(self, point, frame, candidates):
        return sorted(candidates, key=self._position)


class ProbeChooser(RandomChooser):
    """The random policy, counting per choice point how often it was met and each option applied."""

    def __init__(self, seed: int):
        super().__init__(seed)
        self.met: dict[str, int] = {}
        self.applied: dict[str, dict[int, int]] = {}

    def choose(self, point, frame, candidates):
        self.met[point.plan] = self.met.get(point.plan, 0) + 1
        applied = self.applied.setdefault(point.plan, {})
        for c in candidates:
            applied[c.site.index] = applied.get(c.site.index, 0) + 1
        return super().choose(point, frame, candidates)


def _drive(plan: str, density: str, seed: int, chooser, record_from: int):
    from icarus_lang import load
    from icarus_lang.experiments.worlds import build_world
    from icarus_lang.freeway.run import Drive, parse_density
    from icarus_lang.settings import load_settings

    settings = load_settings(None).freeway_at(parse_density(density))
    world = build_world("freeway", settings, seed)  # as a trained run of the seed builds it
    return Drive(load(ROOT / plan, world.vocabulary), world, chooser=chooser, record_from=record_from)


def probe(plan: str, density: str, seed: int, cycles: int) -> dict:
    """Choice points met with two or more applicable options, and each one's options by times applied."""
    chooser = ProbeChooser(seed)
    drive = _drive(plan, density, seed, chooser, 0)
    for _ in range(cycles):
        drive.step()
    options = {name: len(point.options) for name, point in drive.interpreter.choice_points.items()}
    return {"met": chooser.met, "applied": chooser.applied, "options": options}


def distinct_orders(probes: list[dict]) -> list[dict[str, tuple[int, ...]]]:
    """Every order policy, one per class of orders that choose alike (see the module's docstring)."""
    per_point = {}
    for name in sorted({p for pr in probes for p in pr["met"]}):
        options = probes[0]["options"][name]
        always = {i for i in range(options)
                  if all(pr["applied"].get(name, {}).get(i, 0) == pr["met"].get(name, 0) for pr in probes)}
        prefixes = set()
        for order in itertools.permutations(range(options)):
            cut = next((k for k, i in enumerate(order) if i in always), len(order) - 1)
            prefixes.add(order[:cut + 1])
        per_point[name] = sorted(prefixes)
    names = list(per_point)
    return [dict(zip(names, combo)) for combo in itertools.product(*(per_point[n] for n in names))]


def label(order: dict[str, tuple[int, ...]]) -> str:
    return " ".join(f"{name}:{','.join(map(str, o))}" for name, o in order.items())


def parse_label(text: str) -> dict[str, tuple[int, ...]]:
    return {name: tuple(int(i) for i in o.split(",")) for name, o in (part.split(":") for part in text.split())}


def driver_orders(parser, texts: list[str], drivers=None) -> dict[str, str]:
    """``--order DRIVER=LABEL`` options as {driver: label}; a usage error for one that is malformed, names no
    reward table, or (given ``drivers``) names a driver not among them."""
    orders = {}
    for text in texts:
        driver, equals, text_label = text.partition("=")
        try:
            parse_label(text_label)
        except ValueError:
            equals = ""
        if not equals:
            parser.error(f"--order {text!r}: expected DRIVER=PLAN:i,j,... (option indices), e.g. "
                         "airport=Avoid-trouble-ahead:2,3,0,1")
        if drivers is not None and driver not in drivers:
            parser.error(f"--order {text!r}: {driver} is not one of --drivers")
        check_tables(parser, [driver])
        orders[driver] = text_label
    return orders


def same_policy(text: str, orders: list[dict[str, tuple[int, ...]]]) -> str | None:
    """The label, among ``orders``, of the policy another seed set's order label names: a choice point it
    does not name keeps source order, and an order is cut where the enumerated ones are."""
    named = parse_label(text)

    def full(name: str, options: int) -> tuple[int, ...]:  # as OrderChooser ranks: the unnamed after, in source order
        order = named.get(name, ())
        return order + tuple(i for i in range(options) if i not in order)

    for candidate in orders:
        if all(full(name, len(o) + max(o) + 1)[:len(o)] == o for name, o in candidate.items()):
            return label(candidate)
    return None


def best_orders(runs: list[dict], tables: dict[str, dict]) -> dict[str, str]:
    """Each table's best order (by its mean window reward) among saved ``runs``; {} without runs."""
    if not runs:
        return {}
    picks = {}
    for driver, weights in tables.items():
        rewards: dict[str, list[float]] = {}
        for run in runs:
            rewards.setdefault(run["order"], []).append(window_reward(weights, run["feature_means"]))
        picks[driver] = max(rewards, key=lambda o: statistics.fmean(rewards[o]))
    return picks


def run_order(task) -> dict:
    plan, density, seed, order, cycles, window = task
    drive = _drive(plan, density, seed, OrderChooser(order), cycles - window)
    means = feature_means(drive.step, cycles, window)
    return {"order": label(order), "density": density, "seed": seed, "feature_means": means,
            "metrics": drive.metrics.summary()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_options(parser, densities="low,high", workers=None)
    parser.add_argument("--probe", type=int, default=8_000, help="cycles of the random policy that find the choices")
    parser.add_argument("--trained", type=Path, default=None, help="an experiment's folder, to compare its runs.csv")
    parser.add_argument("--choose-on", type=Path, nargs="*", default=(),
                        help="files of runs an earlier call saved (other seeds; DENSITY-*.json, used for that density): "
                             "also show each table's best order there, driven on these seeds, chosen without them")
    parser.add_argument("--only-chosen", action="store_true",
                        help="with --choose-on: drive only the orders chosen there, not every order")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "order-policies")
    parser.add_argument("--claims", type=Path, default=None,
                        help="a folder for the best (or chosen) orders' runs as an experiment's runs.csv, one driver "
                             "per table, and the paper's claims evaluated on them (claims.json)")
    args = parser.parse_args()

    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.rewards import load_reward

    drivers, densities = listed(args.drivers), checked_densities(parser, args.densities)
    check_tables(parser, drivers)
    check_claims_folder(parser, args.claims, args.trained)
    if args.choose_on:
        given = {path.name.split("-", 1)[0] for path in args.choose_on}
        if args.only_chosen or args.claims:  # otherwise a density without a file shows only its own best orders
            for density in densities:
                if density not in given:
                    parser.error(f"--choose-on: no file of {density}-density runs (DENSITY-*.json) among those given")
    tables = {d: load_reward(ROOT / "rewards" / f"{d}.toml", FEATURES).weights for d in drivers}
    seeds = range(args.seed, args.seed + args.runs)
    trained = window_rewards(args.trained / "runs.csv") if args.trained else {}
    claimed = []  # the runs of each table's best (or chosen) order, as an experiment's runs
    for density in densities:
        probes = [probe(args.plan, density, s, args.probe) for s in seeds]
        orders = distinct_orders(probes)
        chosen_runs = [r for path in args.choose_on if path.name.startswith(f"{density}-")
                       for r in json.loads(path.read_text())]
        picks = best_orders(chosen_runs, tables)
        if args.only_chosen:
            found = {same_policy(pick, orders) for pick in picks.values()}
            orders = [parse_label(text) for text in sorted(found - {None})]
        cache = args.out / f"{density}-{args.seed}-{args.runs}-{args.cycles}.json"
        runs = json.loads(cache.read_text()) if cache.exists() else []
        done = {(r["order"], r["seed"]) for r in runs}
        tasks = [(args.plan, density, s, o, args.cycles, args.window) for o in orders for s in seeds
                 if (label(o), s) not in done]
        print(f"{density}: {len(orders)} order policies x {len(seeds)} seeds, {len(tasks)} to run", file=sys.stderr)
        with ProcessPoolExecutor(args.workers) as pool:
            for i, result in enumerate(pool.map(run_order, tasks, chunksize=4), 1):
                runs.append(result)
                if i % 50 == 0 or i == len(tasks):
                    write_json(cache, runs)
                    print(f"  {i}/{len(tasks)}", file=sys.stderr)
        by_order: dict[str, dict[int, dict]] = {}
        for r in runs:
            by_order.setdefault(r["order"], {})[r["seed"]] = r
        complete = {o: rs for o, rs in by_order.items() if all(s in rs for s in seeds)}
        print(f"\n{density} density, seeds {seeds[0]}-{seeds[-1]}: {len(complete)} order policies")
        print("| driver | best order policy | its reward (min / median / max) | trained | trained better in |"
              + (" chosen on --choose-on | its reward here | trained better in |" if chosen_runs else ""))
        print("|---|---|---|---|---|" + ("---|---|---|" if chosen_runs else ""))
        best_runs = []
        for driver, weights in tables.items():
            rewards = {o: [window_reward(weights, rs[s]["feature_means"]) for s in seeds] for o, rs in complete.items()}
            best = max(rewards, key=lambda o: statistics.fmean(rewards[o]))
            r = rewards[best]
            spread = spread_text(r)
            mine = [trained.get((density, driver, s)) for s in seeds]
            if all(m is not None for m in mine):
                won = sum(m > b for m, b in zip(mine, r))
                versus = f"{statistics.fmean(mine):.3g} | {won}/{len(mine)}"
            else:
                versus = "- | -"
            chosen, here = "", None
            if chosen_runs:
                pick = picks[driver]
                here = same_policy(pick, [parse_label(o) for o in complete])
                if here is None:
                    chosen = f" {pick} | not among these seeds' orders | - |"
                else:
                    c = rewards[here]
                    won = "-" if any(m is None for m in mine) else f"{sum(m > b for m, b in zip(mine, c))}/{len(c)}"
                    chosen = f" {pick} | {statistics.fmean(c):.3g} ({min(c):.3g} / {max(c):.3g}) | {won} |"
            print(f"| {driver} | {best} | {spread} | {versus} |{chosen}")
            shown = here if chosen_runs else best  # chosen on other seeds, if given: no luck of these seeds in it
            if shown is not None:
                best_runs += [{"job": {"study": "paper", "driver": driver, "density": density, "seed": s,
                                       "cycles": args.cycles, "window": args.window},
                               "metrics": complete[shown][s]["metrics"], "seconds": 0.0,
                               "window_reward": window_reward(weights, complete[shown][s]["feature_means"])}
                              for s in seeds]
        found = identification(best_runs).get(density)
        if found:
            print(f"\nsingle-run identification over the {'chosen' if chosen_runs else 'best'} order policies' runs: "
                  f"{found['accuracy']:.0%} ({found['hits']}/{found['runs']})")
        claimed += best_runs
    if args.claims:
        write_claims(args.claims, claimed)


def check_claims_folder(parser: argparse.ArgumentParser, folder: Path | None, trained: Path | None) -> None:
    """A usage error, before any run, for a --claims folder that cannot be written or holds an experiment."""
    if folder is None:
        return
    if folder.exists() and not folder.is_dir():
        parser.error(f"--claims {folder}: not a folder")
    if (folder / "protocol.json").exists() or (trained is not None and folder.resolve() == trained.resolve()):
        parser.error(f"--claims {folder}: an experiment's folder; its runs.csv would be replaced: give another")


def write_claims(folder: Path, runs: list[dict]) -> None:
    """The runs as an experiment's runs.csv (what the outside readers read) and the paper's claims on them."""
    from icarus_lang.experiments.claims import evaluate
    from icarus_lang.experiments.summary import runs_csv, summarise
    from icarus_lang.models import write_atomically

    folder.mkdir(parents=True, exist_ok=True)
    for density in sorted({r["job"]["density"] for r in runs}):
        there = {r["job"]["driver"] for r in runs if r["job"]["density"] == density}
        missing = [d for d in PAPER_DRIVERS if d not in there]
        if missing:  # a pick from --choose-on that is no policy of these seeds: the claims ranking it go unmeasured
            print(f"warning: no runs of {', '.join(missing)} at {density} density: the claims that rank the "
                  "paper's six drivers there are not measured", file=sys.stderr)
    write_atomically(folder / "runs.csv", runs_csv(runs))
    claims = evaluate(summarise(runs), sum(int(r["metrics"]["collisions"]) for r in runs), runs)
    write_json(folder / "claims.json", {"claims": [claim.__dict__ for claim in claims]})
    print(f"\nthe paper's claims on these orders' runs ({folder}/runs.csv):")
    print("| § | claim | result | evidence |\n|---|---|---|---|")
    for c in claims:
        result = "not measured" if c.holds is None else "holds" if c.holds else "does not hold"
        print(f"| {c.section} | {c.statement} | {result} | {c.evidence} |")


if __name__ == "__main__":
    main()
