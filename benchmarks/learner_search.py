"""A joint search over SHARSHA's settings at design seeds: does any combination make the reward decide the behaviour?

Earlier measurements changed one learner setting at a time (docs/learning.md,
issue 10). This searches them together. Each trial trains the paper's six
drivers with one sampled [learner] table at --runs seeds from --seed, at
both densities (the paper's protocol: 32,000 cycles, the last 20,000
measured), and is scored by issue 10's criteria: the share of
driver-density-seed cells in which the trained policy earns more of its own
reward than both fixed policies, plus single-run driver identification
(the experiment report's method), averaged over the densities; each is in
[0, 1], the score is their sum. The fixed policies do not depend on the
learner, so they are driven once. Optuna's TPE proposes the settings; trial
0 is the default learner. The study is kept in --out/study.db, so a rerun
with the same --out continues it.

    python benchmarks/learner_search.py --trials 40 --seed 4000 --runs 5 --out results/learner-search
    python benchmarks/learner_search.py --score results/learner-search/configs/trial-7.toml --seed 1100 --runs 5

--score scores given config files (and the default learner) at the seeds, without searching: to check
the best trials at seeds the search did not see. Needs Optuna for searching: pip install 'icarus-lang[search]'.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from icarus_lang.experiments.policies import quality  # noqa: E402
from icarus_lang.experiments.protocol import ProtocolSettings  # noqa: E402
from icarus_lang.experiments.reliability import identification  # noqa: E402
from icarus_lang.experiments.report import split  # noqa: E402
from icarus_lang.experiments.runner import run_jobs  # noqa: E402

GAMMAS = (0.95, 0.98, 0.99, 0.995, 0.999)
BINS = {"linear": "", "three": "[-1, 0, 1]", "five": "[-2, -1, 0, 1, 2]"}


def sampled_config(trial) -> str:
    """A [learner] table from Optuna's proposal: every setting that the one-at-a-time measurements varied."""
    alpha = trial.suggest_float("alpha", 0.02, 0.3, log=True)
    lines = ["[learner]",
             f"gamma = {trial.suggest_categorical('gamma', GAMMAS)}",
             f"lam = {trial.suggest_float('lam', 0.5, 0.99):.4f}",
             f"alpha = {{ start = {alpha:.5f}, end = {alpha / 10:.6f}, cycles = 32000 }}",
             f"epsilon = {{ start = {trial.suggest_float('epsilon', 0.05, 0.4):.4f}, end = 0.0, "
             f"cycles = {trial.suggest_int('epsilon_cycles', 4000, 12000, step=2000)} }}",
             f"reward_centering = {trial.suggest_float('reward_centering', 1e-4, 1e-2, log=True):.6f}",
             f"state_features = {str(trial.suggest_categorical('state_features', (False, True))).lower()}",
             f'traces = "{trial.suggest_categorical("traces", ("accumulating", "replacing"))}"',
             f'exploring_pick = "{trial.suggest_categorical("exploring_pick", ("uniform", "least-tried"))}"']
    bins = BINS[trial.suggest_categorical("feature_bins", tuple(BINS))]
    if bins:
        lines.append(f"feature_bins = {bins}")
    return "\n".join(lines) + "\n"


DEFAULT_TRIAL = {"alpha": 0.03, "gamma": 0.99, "lam": 0.8, "epsilon": 0.2, "epsilon_cycles": 12000,
                 "reward_centering": 0.001, "state_features": True, "traces": "accumulating",
                 "exploring_pick": "uniform", "feature_bins": "linear"}


class Scorer:
    """Trains the six drivers with a config at the seeds and scores the runs against fixed policies driven once."""

    def __init__(self, seed: int, runs: int, out: Path, workers: int | None):
        self.protocol = ProtocolSettings().with_options(seed=seed, runs=runs, road_rage=False, fixed_policies=True)
        self.out, self.workers = out, workers
        fixed = run_jobs(self.protocol.policy_jobs(), out / "fixed", str(ROOT), workers)
        if fixed.failures:
            sys.exit(f"a fixed-policy run failed: {fixed.failures[0].error}")
        self.fixed = fixed.results

    def score(self, name: str, config: str) -> dict:
        protocol = self.protocol.with_options(config=config, fixed_policies=False)
        outcome = run_jobs(protocol.jobs(), self.out / name, str(ROOT), self.workers)
        if outcome.failures:  # a setting that diverges scores nothing
            return {"score": 0.0, "failed": str(outcome.failures[0].error)}
        trained, _ = split(outcome.results)
        rows = quality(trained, self.fixed)
        cells = sum(r["seeds"] for r in rows)
        won = sum(r["beats_all"] for r in rows)
        ids = {density: found["accuracy"] for density, found in identification(trained).items()}
        beats = {f"{r['density']} {r['driver']}": r["beats_all"] for r in rows}
        return {"score": won / cells + statistics.fmean(ids.values()), "won": won, "cells": cells,
                "identified": ids, "beats": beats}


def line(name: str, found: dict) -> str:
    if "failed" in found:
        return f"{name:<12} failed: {found['failed']}"
    ids = " / ".join(f"{found['identified'][d]:.0%}" for d in sorted(found["identified"], key=("low", "high").index))
    beats = " ".join(str(v) for v in found["beats"].values())
    return f"{name:<12} score {found['score']:.3f}  cells {found['won']}/{found['cells']}  identified {ids}  ({beats})"


def search(scorer: Scorer, trials: int, out: Path) -> None:
    try:
        import optuna
    except ImportError:
        sys.exit("the search needs Optuna: pip install 'icarus-lang[search]'")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(study_name="learner", storage=f"sqlite:///{(out / 'study.db').resolve()}",
                                load_if_exists=True, direction="maximize", sampler=optuna.samplers.TPESampler(seed=0))
    if not study.trials:
        study.enqueue_trial(DEFAULT_TRIAL)
    configs = out / "configs"
    configs.mkdir(parents=True, exist_ok=True)

    def objective(trial) -> float:
        config = configs / f"trial-{trial.number}.toml"
        config.write_text(sampled_config(trial), encoding="utf-8")
        started = time.perf_counter()
        found = scorer.score(f"trial-{trial.number}", str(config))
        for key in ("won", "cells", "identified"):
            if key in found:
                trial.set_user_attr(key, found[key])
        print(f"{line(f'trial {trial.number}', found)}  {time.perf_counter() - started:.0f} s", flush=True)
        return found["score"]

    done = len([t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE])
    study.optimize(objective, n_trials=max(0, trials - done))
    ranked = sorted((t for t in study.trials if t.value is not None), key=lambda t: -t.value)
    print(f"best trials (config files in {configs}):")
    for t in ranked[:5]:
        print(f"  trial {t.number}: score {t.value:.3f}, cells {t.user_attrs.get('won')}/{t.user_attrs.get('cells')}, "
              f"identified {t.user_attrs.get('identified')}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=40, help="trials in all, the default learner's included")
    parser.add_argument("--seed", type=int, default=4000, help="the first design seed")
    parser.add_argument("--runs", type=int, default=5, help="seeds per driver and density")
    parser.add_argument("--out", default="results/learner-search", help="folder for the study, configs and runs")
    parser.add_argument("--workers", type=int, default=None, help="local processes (default: every core)")
    parser.add_argument("--score", nargs="+", metavar="CONFIG", help="score these config files (and the default) "
                        "at the seeds instead of searching")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scorer = Scorer(args.seed, args.runs, out, args.workers)
    print(f"seeds {args.seed}-{args.seed + args.runs - 1}, both densities; beats both fixed policies, per cell: "
          "low then high, airport safe goldfish reckless crowd-lover crowd-hater", flush=True)
    if args.score:
        for name, config in [("default", ""), *((Path(c).stem, c) for c in args.score)]:
            print(line(name, scorer.score(f"scored-{name}", config)), flush=True)
    else:
        search(scorer, args.trials, out)


if __name__ == "__main__":
    main()
