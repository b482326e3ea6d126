"""The policy a user gets: each trained driver's final model driven frozen from the seed's start, against fixed policies.

The experiment's policy-quality check (``claims.md``) measures a trained
driver over the last 20,000 cycles of its own training run, where the
first 12,000 cycles explored: where exploration left the car (its lane,
the traffic around it) is where the window starts. A fixed policy's window
starts where its own choices led. This benchmark also drives each trained
run's final model as ``icarus run --model`` does (greedy, learning off,
normalisation frozen) on a fresh world of the same seed for the same
cycles, and measures the same window, so that the trained policy and the
fixed ones are compared like for like: each drives the seed from its start.

``--keep-best K`` also reads the runs in groups of K consecutive seeds, as keeping the better of K runs by the
reward of its training window would: the first of each group, the best and the worst, each counted both ways (its
training window, and its final model frozen), with the driver named from one run's behaviour both ways.

Run:  python benchmarks/frozen_policy.py [--drivers airport,safe] [--densities low] [--seed 4000] [--runs 5]
          [--cycles 32000] [--window 20000] [--workers 2] [--out FOLDER] [--config learner.toml] [--keep-best K]
Runs are saved under --out (a temporary folder by default); rerunning with the same --out reuses them.
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from policy_quality import protocol_from, protocol_parser  # noqa: E402

from icarus_lang.experiments.policies import spread_text, window_reward  # noqa: E402
from icarus_lang.experiments.protocol import Job  # noqa: E402
from icarus_lang.experiments.runner import feature_means, run_job, write_json  # noqa: E402


def run(job: Job) -> dict:
    """A fixed policy's run as the experiment makes it; a trained run, then its final model driven frozen."""
    if job.policy:
        return run_job(job, str(ROOT))
    training, trained, setup = train(job)
    model = training.model()
    # The seed's traffic from its start, as the fixed policies see it.
    evaluated, frozen_metrics = drive_frozen(job, setup, model, job.seed)
    # The same training to the window's start, then learning off: the window of the values reached then.
    stopped = new_training(job, setup)
    halted = feature_means(halting(stopped, job.cycles - job.window), job.cycles, job.window)
    weights = dict(setup.reward.weights)
    return {"job": job.to_json(), "weights": weights, "trained": window_reward(weights, trained),
            "frozen": window_reward(weights, evaluated), "halted": window_reward(weights, halted),
            "trained_metrics": training.drive.metrics.summary(), "frozen_metrics": frozen_metrics,
            "halted_metrics": stopped.drive.metrics.summary(), "feature_means": trained,
            "frozen_feature_means": evaluated, "halted_feature_means": halted}


class Setup(NamedTuple):
    """What a job's training and its frozen drives are built from."""

    settings: object  # the freeway's settings (FreewaySettings)
    learner: object  # SHARSHA's settings
    reward: object  # the reward table


def new_training(job: Job, setup: Setup):
    from icarus_lang.freeway.train import Training

    return Training(ROOT / job.plan, reward=setup.reward, freeway=setup.settings, learner=setup.learner,
                    seed=job.seed, cycles=job.cycles, window=job.window, diagnostics=None)


def setup_of(job: Job) -> Setup:
    """The job's freeway and learner settings, as the experiment's runs take them, and its reward table."""
    from icarus_lang.experiments.runner import job_settings
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.rewards import load_reward

    settings, learner = job_settings(job, str(ROOT))
    return Setup(settings, learner, load_reward(ROOT / job.reward, FEATURES))


def train(job: Job):
    """(the job's training, run to its end; its features' means over the window; its Setup)."""
    setup = setup_of(job)
    training = new_training(job, setup)
    return training, feature_means(training.drive.step, job.cycles, job.window), setup


def drive_frozen(job: Job, setup: Setup, model, seed: int) -> tuple[dict, dict]:
    """``model`` driven greedy with learning off, as ``icarus run --model`` drives it, from the start of ``seed``'s
    traffic for the job's cycles: (its features' means over the window, its behaviour metrics)."""
    from icarus_lang import load
    from icarus_lang.freeway.run import Drive
    from icarus_lang.freeway.train import evaluation_learner
    from icarus_lang.freeway.world import FreewayWorld

    world = FreewayWorld(setup.settings, seed)
    frozen = Drive(load(ROOT / job.plan, world.vocabulary), world, record_from=job.cycles - job.window,
                   learner=evaluation_learner(model, world, seed))
    return feature_means(frozen.step, job.cycles, job.window), frozen.metrics.summary()


def halting(training, at: int):
    """``training``'s step, which turns learning off (greedy, values and statistics left as they are) at cycle ``at``."""
    def step():
        if training.cycle == at:
            learner = training.learner
            learner.finite()  # every trace folded into its weights: with learning off, values are the weights
            learner.settings = learner.settings.frozen()
        return training.step()
    return step



def report(results: list[dict], policies: tuple[str, ...]) -> str:
    fixed = {(r["job"]["density"], r["job"]["policy"], r["job"]["seed"]): r["feature_means"]
             for r in results if r["job"].get("policy")}
    lines = ["| density | driver | trained, its training window | beats both | learning off from the window's start "
             "| beats both | frozen, from the seed's start | beats both | " + " | ".join(policies)
             + " | frozen lane changes (median) |", "|" + "---|" * (9 + len(policies))]
    cells = {}
    for r in results:
        if r["job"].get("policy"):
            continue
        j = r["job"]
        cells.setdefault((j["density"], j["driver"]), []).append(r)
    for (density, driver), runs in cells.items():
        rows = {"trained": [], "halted": [], "frozen": []}
        wins = dict.fromkeys(rows, 0)
        by_policy = {p: [] for p in policies}
        for r in runs:
            seed = r["job"]["seed"]
            others = [window_reward(r["weights"], fixed[(density, p, seed)]) for p in policies]
            for p, value in zip(policies, others):
                by_policy[p].append(value)
            for kind in rows:
                rows[kind].append(r[kind])
                wins[kind] += r[kind] > max(others)
        n = len(runs)
        changes = statistics.median(r["frozen_metrics"]["lane_changes"] for r in runs)
        lines.append(f"| {density} | {driver} | "
                     + "".join(f"{spread_text(rows[kind])} | {wins[kind]}/{n} | " for kind in rows)
                     + " | ".join(spread_text(by_policy[p]) for p in policies) + f" | {changes:g} |")
    return "\n".join(lines)


def kept(results: list[dict], group_size: int) -> str:
    """The first, the best and the worst of each group of ``group_size`` seeds by the training window's reward: the cells
    beating both fixed policies and the drivers doing so in 9 groups of 10, and one run's driver named, read from the
    training window and from the final model frozen."""
    import copy

    from best_of_runs import READINGS, kept_in_groups, uneven

    from icarus_lang.experiments.reliability import identification

    problem = uneven([{**r, "job": {"study": "paper", **r["job"]}} for r in results if not r["job"].get("policy")],
                     group_size)
    if problem:
        raise SystemExit(f"--keep-best {group_size}: {problem}")
    fixed = {(r["job"]["density"], r["job"]["policy"], r["job"]["seed"]): r["feature_means"]
             for r in results if r["job"].get("policy")}
    trained = [r for r in results if not r["job"].get("policy")]
    policies = sorted({policy for _, policy, _ in fixed})
    lines = [f"| of {group_size} | cells beating both, training window | drivers at 9 of 10 | frozen | drivers at 9 of 10 "
             "| one run names its driver, training window | frozen |", "|" + "---|" * 7]
    for reading in READINGS:
        wins = {"trained": 0, "frozen": 0}
        nine = dict.fromkeys(wins, 0)
        runs = {"trained_metrics": [], "frozen_metrics": []}
        groups = 0
        cells = kept_in_groups(trained, group_size, reading, reward="trained")
        for (_, density, _), choices in cells.items():
            mine = dict.fromkeys(wins, 0)
            groups = len(choices)
            for group, chosen in choices:
                seed = chosen["job"]["seed"]
                others = [window_reward(chosen["weights"], fixed[(density, p, seed)]) for p in policies]
                for kind in mine:
                    mine[kind] += chosen[kind] > max(others)
                for kind in runs:
                    shown = copy.deepcopy(chosen)
                    shown["job"]["seed"], shown["metrics"] = group[0], chosen[kind]
                    runs[kind].append(shown)
            for kind in mine:
                wins[kind] += mine[kind]
                nine[kind] += mine[kind] >= 0.9 * groups
        named = {kind: " / ".join(f"{density} {found['accuracy']:.0%}"
                                  for density, found in sorted(identification(found_runs).items(), reverse=True))
                 for kind, found_runs in runs.items()}
        lines.append(f"| {reading} | {wins['trained']} of {groups * len(cells)} | {nine['trained']} of {len(cells)} | "
                     f"{wins['frozen']} of {groups * len(cells)} | {nine['frozen']} of {len(cells)} | "
                     f"{named['trained_metrics']} | {named['frozen_metrics']} |")
    return "\n".join(lines)


def run_saving(jobs: list[Job], out: str | None, run, workers: int | None, fits=lambda saved: True):
    """``run(job)`` for every job whose result is not saved under ``out`` (a temporary folder if None) for exactly
    that job (and ``fits``), each saved as it ends: (every result, how many were made, their seconds)."""
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(out) if out else Path(scratch)
        results, pending = [], []
        for job in jobs:
            path = folder / f"{job.name}.json"
            saved = json.loads(path.read_text()) if path.exists() else None
            if saved and saved["job"] == job.to_json() and fits(saved):
                results.append(saved)
            else:
                pending.append(job)
        started = time.perf_counter()
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for job, result in zip(pending, pool.map(run, pending)):
                write_json(folder / f"{job.name}.json", result)
                results.append(result)
        return results, len(pending), time.perf_counter() - started


def main() -> None:
    parser = protocol_parser(__doc__.splitlines()[0])
    parser.add_argument("--keep-best", type=int, default=None, metavar="K",
                        help="also read the runs in groups of K consecutive seeds, the best of each kept by the reward "
                             "of its training window")
    args = parser.parse_args()
    if args.keep_best is not None and not 1 <= args.keep_best <= args.runs:
        parser.error(f"--keep-best {args.keep_best}: give 1 to --runs ({args.runs})")
    policies = ("first", "random")
    protocol = protocol_from(args, policies)
    results, made, seconds = run_saving(protocol.jobs(), args.out, run, args.workers)
    print(f"window reward per cycle (mean (min / median / max) over seeds {args.seed}-{args.seed + args.runs - 1}): "
          f"the last {args.window:,} of {args.cycles:,} cycles; {made} runs made in {seconds:.0f} s")
    print(report(results, policies))
    if args.keep_best:
        print(f"\nthe runs in groups of {args.keep_best} seeds, each group's run kept by its training window's reward:")
        print(kept(results, args.keep_best))


if __name__ == "__main__":
    main()
