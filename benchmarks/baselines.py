"""The skill against flat deep RL: SHARSHA with plans/drive.icarus, DQN and PPO on the same freeway and rewards.

Trains every (learner, driver, density, seed) run, one at a time, saving each
to <out>/runs/<learner>/<density>/<driver>/seed<N>-<cycles>.json as it ends (a rerun
skips the runs saved, SHARSHA's while its learner settings are the same), then
writes <out>/<learner>/runs.csv (an experiment's columns, which the outside
checkers claims.py and separability.py read: `claims.py <out>/dqn-default`),
<out>/baselines.csv, <out>/table.md and <out>/curves-<density>.png.
DQN and PPO need the [baselines] extra.

    python benchmarks/baselines.py --densities low --seeds 3000-3002             # docs/baselines.md's table
    python benchmarks/baselines.py --cycles 320000 --densities low,high           # 10x the paper's budget
    python benchmarks/baselines.py --cycles 400 --window 200 --drivers safe       # a smoke test, seconds
    python benchmarks/baselines.py --learners sharsha --config benchmarks/learner-variants/previous-default.toml
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from run_options import check_tables, listed  # benchmarks/, the script's folder, is on the path

from icarus_lang.errors import IcarusError
from icarus_lang.experiments.baseline_report import write_report
from icarus_lang.experiments.baselines import FLAT, LEARNERS, BaselineJob, ExtraMissing, flat_modules, run
from icarus_lang.experiments.protocol import PAPER_DRIVERS
from icarus_lang.models import write_atomically
from icarus_lang.settings import load_settings

ROOT = Path(__file__).resolve().parent.parent


def seeds(text: str) -> list[int]:
    """``3000-3002`` or ``1,5,9``."""
    if "-" in text:
        first, last = text.split("-", 1)
        return list(range(int(first), int(last) + 1))
    return [int(part) for part in text.split(",")]


def jobs(args) -> list[BaselineJob]:
    # Seed by seed: an interrupted run has every driver at the seeds done, not some drivers at all seeds.
    made = []
    for seed in args.seeds:
        for density in args.densities:
            for driver in args.drivers:
                for learner in args.learners:
                    for hyper in (args.hyperparameters if learner in FLAT else ["default"]):
                        made.append(BaselineJob(learner, driver, density, seed, args.cycles, args.window, hyper,
                                                plan=args.plan, block=args.block, config=args.config))
    return made


def parse(argv: list[str] | None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--learners", default=",".join(LEARNERS), help="comma-separated: " + ", ".join(LEARNERS))
    parser.add_argument("--drivers", default=",".join(PAPER_DRIVERS), help="reward tables by file stem in rewards/")
    parser.add_argument("--densities", default="low,high", help="comma-separated: low, high or cars per mile per lane")
    parser.add_argument("--seeds", type=seeds, default=seeds("3000-3002"), help="FIRST-LAST or a comma-separated list")
    parser.add_argument("--cycles", type=int, default=32_000, help="training cycles per run (the paper's 32,000)")
    parser.add_argument("--window", type=int, default=20_000, help="metrics over the last this many cycles (the paper's)")
    parser.add_argument("--block", type=int, default=1_000, help="cycles per point of the learning curve")
    parser.add_argument("--hyperparameters", default="default", help="the flat learners': default, tuned or both")
    parser.add_argument("--plan", default="plans/drive.icarus",
                        help="SHARSHA's skill (the road-rage driver's is plans/drive-flexible.icarus, paper 3.5)")
    parser.add_argument("--config", default="", help="a TOML file's [learner] settings for SHARSHA (default: the defaults)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "baselines", help="results folder")
    parser.add_argument("--report-only", action="store_true", help="only write the report from the runs saved")
    args = parser.parse_args(argv)
    args.learners, args.drivers, args.densities = listed(args.learners), listed(args.drivers), listed(args.densities)
    args.hyperparameters = ["default", "tuned"] if args.hyperparameters == "both" else listed(args.hyperparameters)
    for learner in args.learners:
        if learner not in LEARNERS:
            parser.error(f"--learners: {learner!r} is none of {', '.join(LEARNERS)}")
    for hyper in args.hyperparameters:
        if hyper not in ("default", "tuned"):
            parser.error(f"--hyperparameters: {hyper!r} is none of default, tuned, both")
    check_tables(parser, args.drivers)
    if not (ROOT / args.plan).is_file():
        parser.error(f"--plan: no file {args.plan}")
    if args.config:
        try:
            load_settings(ROOT / args.config, ("learner",))
        except IcarusError as error:
            parser.error(f"--config: {error}")
    if args.cycles < 1 or not 0 < args.window or args.block < 1:
        parser.error("--cycles, --window and --block must be positive")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    if not args.report_only and any(learner in FLAT for learner in args.learners):
        try:
            flat_modules()
        except ExtraMissing as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
    todo = jobs(args)
    results = []
    for number, job in enumerate(todo, 1):
        saved = args.out / "runs" / f"{job.name}-{job.cycles}.json"
        if saved.is_file():
            found = json.loads(saved.read_text())
            # A run is saved by its training; one measured over another window or block measured something else,
            # and SHARSHA's runs saved with other learner settings (another default, an edited --config) are stale.
            measured = (found["job"].get("window"), found.get("block")) == (min(job.window, job.cycles), job.block)
            if measured and (found.get("learner_settings") == job.learner_settings(ROOT) or args.report_only):
                results.append(found)
                continue
        if args.report_only:
            continue
        started = time.perf_counter()

        def progress(cycle, job=job, started=started):
            if cycle % (8 * job.block) == 0:
                print(f"  {job.name}: {cycle}/{job.cycles} cycles, {time.perf_counter() - started:.0f} s",
                      file=sys.stderr, flush=True)

        result = run(job, ROOT, progress)
        saved.parent.mkdir(parents=True, exist_ok=True)
        write_atomically(saved, json.dumps(result))
        results.append(result)
        print(f"[{number}/{len(todo)}] {job.name}: reward/cycle {result['window_reward']:.3f} over the last "
              f"{job.window}, {result['collisions_training']} collisions in training, {result['seconds']:.0f} s",
              file=sys.stderr, flush=True)
    if not results:
        others = sorted(path.name for path in (args.out / "runs").glob("*.json")) if (args.out / "runs").is_dir() else []
        made = (f"; {args.out / 'runs'} holds {len(others)} other run{'s' * (len(others) != 1)} (learners, drivers, "
                f"seeds, --cycles, --window or --block), e.g. {others[0]}" if others else "")
        print(f"error: no runs saved to report for these learners, drivers, seeds, --cycles {args.cycles}, "
              f"--window {args.window} and --block {args.block}{made}", file=sys.stderr)
        return 1
    for path in write_report(results, args.out):
        print(f"wrote {path}", file=sys.stderr)
    print((args.out / "table.md").read_text(), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
