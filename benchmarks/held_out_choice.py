"""Can the better of K runs give a better model if the choice and the judgement are kept apart?

Each trained run's final model is driven frozen (greedy, learning off, as ``icarus run --model`` drives it) twice:
from its own seed's start, the drive a choice among runs may look at, and from a held-out seed's (its seed +
``--held-out``), the drive it is judged on, against the fixed policies driven on that held-out seed. In groups of
K consecutive seeds per driver and density it then keeps the first run, the run whose training window earned most,
the run whose frozen drive at its own seed earned most, and that drive's worst, and reads each kept model's
held-out drive: the cells beating both fixed policies, the drivers doing so in 9 groups of 10, and one run's driver
named from its held-out behaviour.

Run:  python benchmarks/held_out_choice.py [--drivers ...] [--densities low,high] [--seed 10500] [--runs 20]
          [--keep-best 2] [--held-out 1000] [--workers 2] [--out FOLDER] [--config learner.toml]
Runs are saved under --out (a temporary folder by default); rerunning with the same --out reuses them.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from best_of_runs import kept_in_groups, uneven  # noqa: E402
from frozen_policy import drive_frozen, run_saving, train  # noqa: E402
from policy_quality import protocol_from, protocol_parser  # noqa: E402

from icarus_lang.experiments.policies import window_reward  # noqa: E402
from icarus_lang.experiments.protocol import Job  # noqa: E402
from icarus_lang.experiments.runner import run_job  # noqa: E402

# How a group's run is kept: by nothing (the first), by its training window's reward, by its frozen drive's at its
# own seed (best and worst). None of them looks at the held-out drive it is judged on.
CHOICES = (("first", "first", "trained"), ("best by its training window", "best", "trained"),
           ("best by its frozen drive", "best", "own"), ("worst by its frozen drive", "worst", "own"))


def run(job: Job, held_out: int = 1000) -> dict:
    """A fixed policy's run as the experiment makes it; a trained run, then its final model driven frozen from its
    own seed's start and from the held-out seed's."""
    if job.policy:
        return run_job(job, str(ROOT))
    training, trained, setup = train(job)
    return judged(job, setup, training, trained, held_out)


def judged(job: Job, setup, training, trained: dict, held_out: int, **more) -> dict:
    """A finished training's result (``trained``: its features' means over the window; ``more``: what else to
    record), its final model driven frozen from its own seed's start and from the held-out seed's."""
    model = training.model()
    weights = dict(setup.reward.weights)
    result = {"job": job.to_json(), "weights": weights, **more, "held_out_seed": job.seed + held_out,
              "trained": window_reward(weights, trained), "trained_metrics": training.drive.metrics.summary()}
    for kind, seed in (("own", job.seed), ("held_out", job.seed + held_out)):
        means, result[f"{kind}_metrics"] = drive_frozen(job, setup, model, seed)
        result[kind] = window_reward(weights, means)
    return result


def read(results: list[dict], group_size: int) -> str:
    """The table: for each way of keeping a group's run, its held-out drive's cells and drivers named."""
    from icarus_lang.experiments.reliability import identification

    fixed = {(r["job"]["density"], r["job"]["policy"], r["job"]["seed"]): r["feature_means"]
             for r in results if r["job"].get("policy")}
    trained = [r for r in results if not r["job"].get("policy")]
    problem = uneven(trained, group_size)
    if problem:
        raise SystemExit(f"--keep-best {group_size}: {problem}")
    policies = sorted({policy for _, policy, _ in fixed})
    lines = [f"| of {group_size}, kept | held-out drive: cells beating both | drivers at 9 of 10 "
             "| one run names its driver |", "|---|---|---|---|"]
    for name, reading, by in CHOICES:
        wins = nine = groups = 0
        named = []
        cells = kept_in_groups(trained, group_size, reading, reward=by)
        for (_, density, _), choices in cells.items():
            mine = 0
            groups = len(choices)
            for group, chosen in choices:
                others = [window_reward(chosen["weights"], fixed[(density, p, chosen["held_out_seed"])])
                          for p in policies]
                mine += chosen["held_out"] > max(others)
                shown = copy.deepcopy(chosen)
                shown["job"]["seed"], shown["metrics"] = group[0], chosen["held_out_metrics"]
                named.append(shown)
            wins += mine
            nine += mine >= 0.9 * groups
        found = identification(named)
        lines.append(f"| {name} | {wins} of {groups * len(cells)} | {nine} of {len(cells)} | "
                     + " / ".join(f"{d} {f['accuracy']:.0%}" for d, f in sorted(found.items(), reverse=True)) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = protocol_parser(__doc__.splitlines()[0])
    parser.add_argument("--keep-best", type=int, default=2, metavar="K", help="the seeds of a group (default 2)")
    parser.add_argument("--held-out", type=int, default=1000, metavar="OFFSET",
                        help="each model is judged on seed + OFFSET's traffic (default 1000)")
    args = parser.parse_args()
    if not 1 <= args.keep_best <= args.runs:
        parser.error(f"--keep-best {args.keep_best}: give 1 to --runs ({args.runs})")
    if args.held_out < args.runs:
        parser.error(f"--held-out {args.held_out}: the held-out seeds would overlap the trained ones")
    protocol = protocol_from(args, ("first", "random"))
    jobs = [j for j in protocol.jobs() if not j.policy]
    jobs += [dataclasses.replace(j, seed=j.seed + args.held_out) for j in protocol.jobs() if j.policy]
    # A trained run saved with another offset was judged on other traffic.
    results, made, seconds = run_saving(jobs, args.out, functools.partial(run, held_out=args.held_out), args.workers,
                                        lambda saved: saved["job"].get("policy") or
                                        (saved.get("held_out_seed") == saved["job"]["seed"] + args.held_out
                                         and not saved.get("restarts")))  # varied_traffic.py's runs look alike
    print(f"seeds {args.seed}-{args.seed + args.runs - 1}, judged at {args.seed + args.held_out}-"
          f"{args.seed + args.runs - 1 + args.held_out}; {made} runs made in {seconds:.0f} s")
    print(read(results, args.keep_best))


if __name__ == "__main__":
    main()
