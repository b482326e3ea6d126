"""Does a model trained in several traffic streams drive more like its reward on traffic it never met?

A trained run meets one seed's traffic, and where its exploration left the car is where it spends the rest
(docs/learning.md, "The lane, not the traffic, is what a seed's runs differ by"); its final model, driven frozen on
another seed's traffic, names its driver less often than its training window does ("The better of two runs").
Here the exploration phase is split into ``--restarts`` + 1 equal parts, and at each part's end the car is put into
a fresh world of another traffic seed (seed + 100,000 k, k = 1 .. restarts: a new start lane and new traffic), the
learner going on as it was (its traces carried over the jump, as over any transition); the window is trained and
measured in the last world. Each final model is then driven frozen (greedy, learning off, as ``icarus run --model``
drives it) from its own seed's start and from a held-out seed's (seed + ``--held-out``), each against the fixed
policies driven on that seed: cells beating both, and one run's driver named from its behaviour. ``--restarts 0``
is the protocol's training.

Run:  python benchmarks/varied_traffic.py [--restarts 3] [--explore CYCLES] [--held-out 1000] [--drivers ...]
          [--densities low,high] [--seed 1100] [--runs 10] [--workers 2] [--out FOLDER] [--config learner.toml]
Runs are saved under --out (a temporary folder by default); rerunning with the same --out reuses them.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from frozen_policy import new_training, run_saving, setup_of  # noqa: E402
from held_out_choice import judged  # noqa: E402
from policy_quality import protocol_from, protocol_parser  # noqa: E402

from icarus_lang.experiments.policies import window_reward  # noqa: E402
from icarus_lang.experiments.protocol import Job  # noqa: E402
from icarus_lang.experiments.runner import exploration_end, feature_means, run_job  # noqa: E402
from icarus_lang.settings import load_settings  # noqa: E402

JUMP = 100_000  # the k-th jump's traffic seed is the run's seed + k JUMP: far from every seed reported


def jumps(seed: int, restarts: int, explore: int) -> dict[int, int]:
    """{cycle: traffic seed} of the jumps: the exploration's ``explore`` cycles in ``restarts`` + 1 equal parts."""
    return {explore * k // (restarts + 1): seed + k * JUMP for k in range(1, restarts + 1)}


def jumping(training, schedule: dict[int, int], settings):
    """``training``'s step, which first puts the car into a fresh world of the scheduled seed at each jump's cycle."""
    from icarus_lang.freeway.world import FreewayWorld

    def step():
        seed = schedule.get(training.cycle)
        if seed is not None:
            # The interpreter keeps only sequences' positions, and plans/drive.icarus has none.
            training.world.restore(FreewayWorld(settings, seed).state())
            training.drive.features = training.world.feature_values()  # what the next stack's state features read
        return training.step()
    return step


def run(job: Job, restarts: int = 3, explore: int = 12_000, held_out: int = 1000) -> dict:
    """A fixed policy's run as the experiment makes it; a trained run with its jumps, then its final model driven
    frozen from its own seed's start and from the held-out seed's."""
    if job.policy:
        return run_job(job, str(ROOT))
    setup = setup_of(job)
    training = new_training(job, setup)
    schedule = jumps(job.seed, restarts, explore)
    trained = feature_means(jumping(training, schedule, setup.settings), job.cycles, job.window)
    return judged(job, setup, training, trained, held_out, restarts=restarts, explore=explore,
                  jumps={str(c): s for c, s in schedule.items()})


def read(results: list[dict]) -> str:
    """One row per reading (the training window; the model frozen at its own seed and at the held-out one): cells
    beating both fixed policies on the drive's own traffic (none for a window trained after jumps, whose traffic
    no fixed policy drove), drivers doing so in 9 seeds of 10, and one run's driver named."""
    from icarus_lang.experiments.reliability import identification

    fixed = {(r["job"]["density"], r["job"]["policy"], r["job"]["seed"]): r["feature_means"]
             for r in results if r["job"].get("policy")}
    trained = [r for r in results if not r["job"].get("policy")]
    policies = sorted({policy for _, policy, _ in fixed})
    cells: dict[tuple, list[dict]] = {}
    for r in trained:
        cells.setdefault((r["job"]["density"], r["job"]["driver"]), []).append(r)
    lines = ["| reading | cells beating both | drivers at 9 of 10 | one run names its driver |", "|---|---|---|---|"]
    for name, kind, seed_of in (("training window", "trained", lambda r: r["job"]["seed"]),
                                ("frozen, own seed", "own", lambda r: r["job"]["seed"]),
                                ("frozen, held-out seed", "held_out", lambda r: r["held_out_seed"])):
        paired = kind != "trained" or not any(r.get("restarts") for r in trained)
        wins = nine = 0
        for (density, _), runs in cells.items():
            mine = sum(r[kind] > max(window_reward(r["weights"], fixed[(density, p, seed_of(r))]) for p in policies)
                       for r in runs) if paired else 0
            wins += mine
            nine += mine >= 0.9 * len(runs)
        found = identification([{**r, "metrics": r[f"{kind}_metrics"]} for r in trained])
        named = " / ".join(f"{d} {f['accuracy']:.0%}" for d, f in sorted(found.items(), reverse=True))
        counted = f"{wins} of {len(trained)} | {nine} of {len(cells)}" if paired else "- | -"
        lines.append(f"| {name} | {counted} | {named} |")
    return "\n".join(lines)


def main() -> None:
    parser = protocol_parser(__doc__.splitlines()[0])
    parser.add_argument("--restarts", type=int, default=3, metavar="N",
                        help="fresh traffic this many times during exploration (default 3; 0: the protocol's training)")
    parser.add_argument("--explore", type=int, default=None, metavar="CYCLES",
                        help="the cycles the jumps share out (default: where the learner's epsilon reaches 0, "
                             "12,000 for the default learner)")
    parser.add_argument("--held-out", type=int, default=1000, metavar="OFFSET",
                        help="each model is judged on seed + OFFSET's traffic (default 1000)")
    args = parser.parse_args()
    if args.explore is None:
        args.explore = exploration_end(load_settings(args.config or None).learner)  # as the runs read --config
        if args.explore is None:
            parser.error("the learner's exploration does not end at a cycle (epsilon-greedy, linear, to 0): "
                         "give --explore")
    if args.restarts < 0 or not args.restarts < args.explore <= args.cycles - args.window:
        parser.error("give --restarts 0 or more, and --explore more cycles than restarts and within the cycles "
                     "before the window")
    if args.held_out < args.runs:
        parser.error(f"--held-out {args.held_out}: the held-out seeds would overlap the trained ones")
    protocol = protocol_from(args, ("first", "random"))
    jobs = protocol.jobs()
    jobs += [dataclasses.replace(j, seed=j.seed + args.held_out) for j in jobs if j.policy]
    made_by = functools.partial(run, restarts=args.restarts, explore=args.explore, held_out=args.held_out)
    # held_out_choice.py's runs look alike but have no restarts: with 0 asked for, they are the same runs.
    results, made, seconds = run_saving(jobs, args.out, made_by, args.workers, lambda saved: saved["job"].get("policy") or (
        (saved.get("restarts", 0), saved.get("explore", args.explore), saved.get("held_out_seed", 0) - saved["job"]["seed"])
        == (args.restarts, args.explore, args.held_out)))
    print(f"seeds {args.seed}-{args.seed + args.runs - 1}, {args.restarts} restarts in the first {args.explore:,} "
          f"cycles, judged at +{args.held_out}; {made} runs made in {seconds:.0f} s")
    print(read(results))


if __name__ == "__main__":
    main()
