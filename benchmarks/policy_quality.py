"""Policy quality: does each trained driver earn more of its own reward than fixed policies do?

Trains the chosen drivers (the paper's protocol by default: 32,000 cycles, reward over the last
20,000) and drives the fixed policies (first applicable option, uniformly random, and any prefer-K)
on the same skill, traffic and seeds; prints, per driver and density, the trained policy's mean
reward per cycle over the window (min / median / max over seeds) against each fixed policy's, and
in how many seeds (paired) the trained policy beats every fixed one.

Run:  python benchmarks/policy_quality.py [--drivers crowd-lover,airport] [--densities low]
          [--seed 100] [--runs 5] [--cycles 32000] [--window 20000] [--policies first,random,prefer-2]
          [--workers 2] [--out results/policy-quality] [--config learner.toml]
The runs are saved under --out (a temporary folder by default); rerunning with the same --out reuses them.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from run_options import add_run_options, listed  # noqa: E402

from icarus_lang.experiments.policies import cell, quality  # noqa: E402
from icarus_lang.experiments.protocol import ProtocolSettings  # noqa: E402
from icarus_lang.experiments.report import split  # noqa: E402
from icarus_lang.experiments.runner import run_jobs  # noqa: E402


def names(text: str) -> tuple[str, ...]:
    return tuple(listed(text))


def table(rows: list[dict]) -> str:
    policies = sorted({p for r in rows for p in r["fixed"]})
    header = ["density", "driver", "trained mean (min/median/max)", *policies, "beats all"]
    lines = [header]
    for r in rows:
        t = r["trained"]
        lines.append([r["density"], r["driver"], f"{t['mean']:.3g} ({t['min']:.3g}/{t['median']:.3g}/{t['max']:.3g})",
                      *(cell(r, p) + ")" if p in r["fixed"] else "-" for p in policies),
                      "-" if r["beats_all"] is None else f"{r['beats_all']}/{r['seeds']}"])
    widths = [max(len(line[i]) for line in lines) for i in range(len(header))]
    return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(line, widths)).rstrip() for line in lines)


def protocol_parser(description: str) -> argparse.ArgumentParser:
    """The options that say which runs to make: drivers, densities, seeds, cycles, window, workers, out, config."""
    parser = add_run_options(argparse.ArgumentParser(description=description), densities="low,high", workers=None,
                             plan=False)
    parser.add_argument("--out", default=None, help="folder for the runs (default: a temporary one)")
    parser.add_argument("--config", default="", help="TOML file with [learner] (and [freeway]) settings, e.g. a variant")
    return parser


def protocol_from(args: argparse.Namespace, policies: tuple[str, ...]) -> ProtocolSettings:
    """The runs ``protocol_parser``'s options ask for, the fixed ``policies`` among them."""
    return ProtocolSettings().with_options(drivers=names(args.drivers), densities=names(args.densities),
                                           seed=args.seed, runs=args.runs, cycles=args.cycles, window=args.window,
                                           road_rage=False, policies=policies, fixed_policies=True,
                                           config=args.config)


def main() -> None:
    parser = protocol_parser(__doc__.splitlines()[0])
    parser.add_argument("--policies", default="first,random", help="fixed policies: first, random, prefer-K")
    args = parser.parse_args()
    protocol = protocol_from(args, names(args.policies))
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(args.out) if args.out else Path(scratch)
        started = time.perf_counter()
        outcome = run_jobs(protocol.jobs(), out, str(ROOT), args.workers)
        seconds = time.perf_counter() - started
    if outcome.failures:
        sys.exit(f"{len(outcome.failures)} runs failed; the first: {outcome.failures[0].error}")
    trained, fixed = split(outcome.results)
    print(f"mean reward per cycle over the last {protocol.window:,} of {protocol.cycles:,} cycles, seeds "
          f"{protocol.seed}-{protocol.seed + protocol.runs - 1}; {outcome.ran} runs made, {outcome.reused} reused "
          f"in {seconds:.0f} s")
    print(table(quality(trained, fixed)))


if __name__ == "__main__":
    main()
