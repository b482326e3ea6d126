"""The better of K runs, kept by its own window reward, read from an experiment: in each group of K consecutive
seeds, per driver and density, the run with the highest reward per cycle over its training window, against the
group's first run (the protocol with K times fewer seeds) and its worst.

Each reading is written as an experiment's folder (runs.csv, runs.json, claims.json: the paper's claims, policy
quality, reliability) under --out, one per reading, which ``benchmarks/criteria.py`` and the outside readers
(``claims.py``, ``separability.py``) read as they read an experiment's. A kept run goes on under its group's first
seed, so that drivers stay paired by group; its policy quality is against the fixed policies of its own seed. The
policy-quality cells of the runs kept by their window reward are read from that same window, so they flatter the
choice; identification and the claims are not what the runs were chosen by, but are read from that window too.
``frozen_policy.py --keep-best K`` reads the same choice from the final models driven frozen from the seed's start.

Run:  python benchmarks/best_of_runs.py RESULTS --keep-best 2 [--out FOLDER] [--markdown]
      (RESULTS: icarus experiment --runs N, N a multiple of K, with its fixed policies)
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from criteria import criteria, line  # noqa: E402

from icarus_lang.experiments.claims import evaluate  # noqa: E402
from icarus_lang.experiments.policies import quality  # noqa: E402
from icarus_lang.experiments.reliability import reliability  # noqa: E402
from icarus_lang.experiments.report import split  # noqa: E402
from icarus_lang.experiments.runner import write_json  # noqa: E402
from icarus_lang.experiments.summary import runs_csv, summarise  # noqa: E402
from icarus_lang.models import write_atomically  # noqa: E402

READINGS = ("first", "best", "worst")


def groups_of(seeds: list[int], group_size: int) -> list[list[int]]:
    """Consecutive groups of ``group_size`` seeds; a last group short of ``group_size`` is left out."""
    seeds = sorted(seeds)
    return [seeds[i:i + group_size] for i in range(0, len(seeds) - group_size + 1, group_size)]


def uneven(trained: list[dict], group_size: int) -> str | None:
    """Why the trained runs cannot be read in groups of ``group_size`` seeds (cells at different seeds would pair
    other seeds than the rest), or None; a warning on stderr if the last seeds make no whole group."""
    seeds = {r["job"]["seed"] for r in trained}
    cells: dict[tuple, set] = {}
    for r in trained:
        cells.setdefault((r["job"]["study"], str(r["job"]["density"]), r["job"]["driver"]), set()).add(r["job"]["seed"])
    short = [" ".join(cell) for cell, theirs in cells.items() if theirs != seeds]
    if short:
        return f"{', '.join(short)} lack runs at some of the seeds the others have"
    if len(seeds) % group_size:
        print(f"warning: {len(seeds)} seeds are not groups of {group_size}: the last {len(seeds) % group_size} are left out",
              file=sys.stderr)
    return None


def pick(runs: list[dict], reading: str, reward: str = "window_reward") -> dict:
    """The first run, or the one with the highest (lowest) ``reward`` (its training window's reward per cycle);
    a tie keeps the earlier seed."""
    if reading == "first":
        return runs[0]
    sign = 1 if reading == "best" else -1
    return max(runs, key=lambda r: (sign * r[reward], -r["job"]["seed"]))


def kept_in_groups(trained: list[dict], group_size: int, reading: str,
                   reward: str = "window_reward") -> dict[tuple, list[tuple[list[int], dict]]]:
    """{(study, density, driver): [(a group of ``group_size`` consecutive seeds, the run ``pick`` keeps of it)]},
    the cells in order."""
    cells: dict[tuple, dict[int, dict]] = {}
    for r in trained:
        job = r["job"]
        cells.setdefault((job.get("study", "paper"), job["density"], job["driver"]), {})[job["seed"]] = r
    return {cell: [(group, pick([by_seed[s] for s in group], reading, reward))
                   for group in groups_of(list(by_seed), group_size)]
            for cell, by_seed in sorted(cells.items())}


def relabelled(run: dict, seed: int) -> dict:
    moved = copy.deepcopy(run)
    moved["job"]["seed"] = seed
    return moved


def kept_runs(trained: list[dict], fixed: list[dict], group_size: int, reading: str) -> tuple[list[dict], list[dict]]:
    """(the runs kept, each under its group's first seed; their policy-quality rows, against their own seeds)."""
    fixed_at: dict[tuple, list[dict]] = {}
    for r in fixed:
        fixed_at.setdefault((r["job"]["study"], r["job"]["density"], r["job"]["seed"]), []).append(r)
    kept, rows = [], []
    for (study, density, _), choices in kept_in_groups(trained, group_size, reading).items():
        mine, theirs = [], []
        for group, chosen in choices:
            mine.append(relabelled(chosen, group[0]))
            theirs += [relabelled(r, group[0]) for r in fixed_at.get((study, density, chosen["job"]["seed"]), [])]
        kept += mine
        rows += quality(mine, theirs)
    return kept, rows


def write_reading(folder: Path, kept: list[dict], rows: list[dict]) -> dict:
    """The reading as an experiment's folder; returns its criteria."""
    folder.mkdir(parents=True, exist_ok=True)
    write_atomically(folder / "runs.csv", runs_csv(kept))
    write_json(folder / "runs.json", kept)
    claims = evaluate(summarise(kept), sum(int(r["metrics"]["collisions"]) for r in kept), kept)
    report = {"claims": [claim.__dict__ for claim in claims], "policy_quality": rows,
              "reliability": reliability(kept)}
    write_json(folder / "claims.json", report)
    return criteria(json.loads(json.dumps(report)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", type=Path, help="an icarus experiment's folder (its runs.json and policies.json)")
    parser.add_argument("--keep-best", type=int, default=2, metavar="K", help="the seeds of a group (default 2)")
    parser.add_argument("--out", type=Path, default=None,
                        help="where the readings go, one folder each (default: a temporary folder)")
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    args = parser.parse_args()
    if args.keep_best < 1:
        parser.error("--keep-best must be at least 1")
    results = []
    for name in ("runs.json", "policies.json"):
        path = args.results / name
        if not path.exists():
            parser.error(f"{path}: not found (an icarus experiment's folder, with its fixed policies, is needed)")
        results += json.loads(path.read_text(encoding="utf-8"))
    trained, fixed = split(results)
    seeds = {r["job"]["seed"] for r in trained}
    if len(seeds) < args.keep_best:
        parser.error(f"--keep-best {args.keep_best}: {args.results} has runs at {len(seeds)} seeds")
    problem = uneven(trained, args.keep_best)
    if problem:
        parser.error(f"{args.results}: {problem}")
    out = args.out or Path(tempfile.mkdtemp(prefix="best-of-runs-"))
    if args.markdown:
        print("| reading | paper cells beating both | drivers at >= 9 of 10 | one run names its driver, low / high "
              "| claims (separate intervals) | road rage / reckless | collisions | cells, a tie counting "
              "| drivers at >= 9 of 10, a tie counting |\n|---|---|---|---|---|---|---|---|---|")
    for reading in READINGS:
        folder = out / f"{reading}-of-{args.keep_best}"
        found = write_reading(folder, *kept_runs(trained, fixed, args.keep_best, reading))
        print(line(f"{reading} of {args.keep_best}", found, args.markdown))
    print(f"\nthe readings' folders (runs.csv for claims.py and separability.py) are in {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
