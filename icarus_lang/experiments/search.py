"""Reward search (paper 3.5): find reward weights that produce a target behaviour.

The search space is a range per reward feature; the target is a weighted
sum of behaviour metrics to maximise (e.g. cutoffs up, following distance
down). Optuna's TPE sampler proposes weight tables; each is trained like
any experiment run (in parallel, resumable, one result file per run), and
the best table is written as a reward TOML beside its measured metrics.

A table can make the behaviour asked for without being what its trained
driver prefers: the learner may miss the table's optimum and drive that way
by its mistakes. ``must_beat`` lists fixed policies (policies.py) that a
table's trained runs must out-earn on the table's own reward, over the same
seeds: their runs are made once, and any table's reward for them follows
from their mean features. Tables that fall short are constraints violated
for Optuna's TPE (``Trial.set_constraint``), and the best table is the best of
those that do not.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..config import as_json, read_toml
from ..errors import ConfigError, IcarusError
from ..freeway.features import FEATURES, METRICS
from ..learning.settings import SharshaSettings
from ..models import file_sha256
from ..sequential import total
from .policies import check_policy, window_reward
from .protocol import Job
from .runner import ray_session, run_jobs, write_json, write_text
from .summary import mean_ci


@dataclass(frozen=True)
class Space:
    """What to search and what for."""

    name: str
    weights: dict[str, tuple[float, float]]  # feature -> (low, high)
    objective: dict[str, float]  # metric -> coefficient; the score, maximised, is sum(coefficient * mean)
    plan: str = "plans/drive-flexible.icarus"
    density: str = "low"
    baseline: str = ""  # a reward table to evaluate first, to beat (e.g. rewards/road-rage.toml)
    must_beat: tuple[str, ...] = ()  # fixed policies the trained runs must out-earn on the table's own reward
    extra: dict = field(default_factory=dict)


def load_space(path: str | Path) -> Space:
    file = str(path)
    data = read_toml(path).get("search")
    if not isinstance(data, dict):
        raise ConfigError(file, "search", "missing: add a [search] table with [search.weights] and [search.objective]")
    known = {"name", "plan", "density", "baseline", "weights", "objective", "must_beat"}
    for key in data:
        if key not in known:
            raise ConfigError(file, f"search.{key}", f"unknown key; expected {', '.join(sorted(known))}")
    weights = {}
    for feature, bounds in (data.get("weights") or {}).items():
        if feature not in FEATURES:
            raise ConfigError(file, f"search.weights.{feature}", f"unknown reward feature; the features are {', '.join(sorted(FEATURES))}")
        if (not isinstance(bounds, list) or len(bounds) != 2 or not all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in bounds)
                or bounds[0] >= bounds[1]):
            raise ConfigError(file, f"search.weights.{feature}", "expected [low, high] with low < high")
        weights[feature] = (float(bounds[0]), float(bounds[1]))
    if not weights:
        raise ConfigError(file, "search.weights", "expected at least one feature = [low, high]")
    objective = {}
    for metric, coefficient in (data.get("objective") or {}).items():
        if metric not in METRICS or metric == "cycles":
            raise ConfigError(file, f"search.objective.{metric}", f"unknown metric; the metrics are {', '.join(m for m in METRICS if m != 'cycles')}")
        if isinstance(coefficient, bool) or not isinstance(coefficient, (int, float)):
            raise ConfigError(file, f"search.objective.{metric}", "expected a number (positive: more is better)")
        objective[metric] = float(coefficient)
    if not objective:
        raise ConfigError(file, "search.objective", "expected at least one metric = coefficient")
    must_beat = data.get("must_beat", [])
    if not isinstance(must_beat, list) or not all(isinstance(p, str) for p in must_beat):
        raise ConfigError(file, "search.must_beat", 'expected a list of fixed policies, e.g. ["first", "random"]')
    for policy in must_beat:
        check_policy(policy, file, "search.must_beat")
    if len(set(must_beat)) < len(must_beat):
        raise ConfigError(file, "search.must_beat", "expected each fixed policy once")
    return Space(str(data.get("name", Path(path).stem)), weights, objective, str(data.get("plan", Space.plan)),
                 str(data.get("density", "low")), str(data.get("baseline", "")), tuple(must_beat))


def score(space: Space, results: list[dict]) -> float:
    """The objective: sum of coefficient times the metric's mean over the trial's runs."""
    found = 0.0
    for metric, coefficient in space.objective.items():
        values = [r["metrics"][metric] for r in results if r["metrics"].get(metric) is not None]
        found += coefficient * (mean_ci(values)[0] if values else 0.0)
    return found


def reward_toml(name: str, description: str, weights: dict[str, float], note: str = "") -> str:
    lines = [f"# {line}" for line in note.splitlines()] + [
        f"name = {json.dumps(name)}", f"description = {json.dumps(description)}", "", "[weights]"]
    lines += [f"{feature} = {weight!r}" for feature, weight in weights.items()]
    return "\n".join(lines) + "\n"


def require_optuna():
    """The optuna module, or an IcarusError saying how to install the extra it comes with."""
    try:
        import optuna
    except ImportError:
        raise IcarusError("reward search needs Optuna: pip install 'icarus-lang[search]'") from None
    return optuna


def run_search(space: Space, out: Path, trials: int, runs: int, cycles: int, window: int, seed: int,
               workers: int | None, backend: str = "local", address: str | None = None,
               on_trial: Callable[[int, dict, float, bool], None] | None = None) -> dict:
    """Run the search; return {"best": row, "baseline": row or None, "trials": count, "must_beat": [...],
    "feasible": count or None} (also written to out/best.json; ``feasible`` is None without ``must_beat``).

    ``on_trial(number, weights, score, feasible)`` is told of each trial as it ends (feasible: it out-earned
    the ``must_beat`` policies, or there are none)."""
    optuna = require_optuna()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out.mkdir(parents=True, exist_ok=True)
    storage = f"sqlite:///{(out / 'study.db').resolve()}"
    # One folder, one study: a study resumed with another space, plan file, protocol or learner
    # would mix its trials with the old ones (and overwrite their tables and best.toml).
    others = [name for name in optuna.study.get_all_study_names(storage) if name != space.name]
    if others:
        raise IcarusError(f"{out} holds the study {others[0]!r}, not {space.name!r}; "
                          "use another --out, or delete that folder to start again")
    study = optuna.create_study(study_name=space.name, storage=storage, load_if_exists=True, direction="maximize")
    setup = {"weights": {f: list(b) for f, b in space.weights.items()}, "objective": space.objective,
             "plan": space.plan, "plan_sha256": file_sha256(space.plan), "density": space.density,
             "runs": runs, "cycles": cycles, "window": window, "seed": seed,
             "learner": as_json(SharshaSettings()), "version": __version__}
    if space.must_beat:  # only then: a study made before must_beat existed resumes
        setup["must_beat"] = list(space.must_beat)
    if not study.trials:
        study.set_user_attr("setup", setup)
    elif study.user_attrs.get("setup") != setup:
        before = study.user_attrs.get("setup") or {}
        changed = sorted(k for k in setup.keys() | before.keys() if before.get(k) != setup.get(k))
        raise IcarusError(f"{out} holds a study of a different search (changed: {', '.join(changed)}); "
                          "use another --out, or delete that folder to start again")
    from optuna.trial import TrialState

    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study.tell(trial.number, state=TrialState.FAIL)  # left by a killed search: its proposal is made again
    complete = lambda: len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))  # noqa: E731
    if space.baseline and not complete() and not study.get_trials(deepcopy=False, states=(TrialState.WAITING,)):
        baseline = read_toml(space.baseline).get("weights", {})
        study.enqueue_trial({f: min(max(float(baseline.get(f, 0.0)), lo), hi) for f, (lo, hi) in space.weights.items()})
    with _backend(backend, address) as cpus:
        fixed = _fixed_runs(space, out, runs, cycles, window, seed, workers, backend, address)
        batch = max(1, workers or cpus)
        while complete() < trials:
            _batch(study, space, out, min(batch, trials - complete()), runs, cycles, window, seed, workers, backend,
                   address, on_trial, fixed)
    return _write_outcome(space, study, out)


def _fixed_runs(space: Space, out: Path, runs: int, cycles: int, window: int, seed: int, workers: int | None,
               backend: str, address: str | None) -> dict[str, list[dict]]:
    """Each ``must_beat`` policy's runs on the trials' skill, density and seeds: policy -> feature means per run."""
    jobs = [Job("search", space.plan, "", f"policy-{policy}", space.density, seed + k, cycles, window, policy=policy)
            for policy in space.must_beat for k in range(runs)]
    if not jobs:
        return {}
    outcome = run_jobs(jobs, out, ".", workers, backend, address)
    if outcome.failures:
        raise IcarusError(f"a fixed-policy run failed: {outcome.failures[0].error}")
    return {policy: [r["feature_means"] for r in outcome.results if r["job"].get("policy") == policy]
            for policy in space.must_beat}


def shortfall(weights: dict[str, float], results: list[dict], fixed: dict[str, list[dict]]) -> tuple[float, dict]:
    """How far the trained runs' mean window reward falls below the best fixed policy's on the same table
    (< 0: they out-earn every one), and each policy's mean reward under the table."""
    trained = total(r["window_reward"] for r in results) / len(results)
    earned = {policy: total(window_reward(weights, means) for means in runs) / len(runs) for policy, runs in fixed.items()}
    return max(earned.values()) - trained, {"trained": trained, **earned}


def sampler(seed: int, finished: int):
    """The sampler for the proposal after ``finished`` completed trials.

    Seeded from the search's seed and that count, not once per process: a
    resumed search then makes the proposals an uninterrupted one makes
    (Optuna's TPE seeds its random stream once, so a new process would
    repeat the first proposals), and a trial lost to a kill is proposed again.
    """
    import numpy as np
    import optuna

    state = np.random.SeedSequence([seed & 0xFFFFFFFF, finished]).generate_state(1)[0]
    return optuna.samplers.TPESampler(seed=int(state))


@contextmanager
def _backend(backend: str, address: str | None):
    """One Ray session for the whole search (not one per batch); yields the CPUs trials can use at once."""
    if backend == "ray":
        with ray_session(address) as cpus:
            yield cpus
    else:
        yield os.cpu_count() or 1


def _batch(study, space: Space, out: Path, size: int, runs: int, cycles: int, window: int, seed: int,
           workers: int | None, backend: str, address: str | None, on_trial, fixed: dict[str, list[dict]]) -> None:
    """Ask ``size`` trials, train their runs together, tell their scores (or their failure)."""
    from optuna.trial import TrialState

    done = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
    asked, jobs, by_trial = [], [], {}
    try:
        for index in range(size):
            study.sampler = sampler(seed, done + index)
            trial = study.ask()
            asked.append(trial)
            weights = {f: trial.suggest_float(f, lo, hi) for f, (lo, hi) in space.weights.items()}
            table = out / "tables" / f"trial-{trial.number:04d}.toml"
            write_text(table, reward_toml(f"{space.name} trial {trial.number}", "proposed by the reward search", weights))
            trial_jobs = [Job("search", space.plan, str(table), f"trial-{trial.number:04d}", space.density, seed + k,
                              cycles, window) for k in range(runs)]
            jobs += trial_jobs
            by_trial[trial.number] = (trial, weights, trial_jobs)
        outcome = run_jobs(jobs, out, ".", workers, backend, address)
        if outcome.failures:
            raise IcarusError(f"a search run failed: {outcome.failures[0].error}")
    except BaseException:  # Ctrl-C or a failed run: these trials are proposed again on resume
        for trial in asked:
            study.tell(trial, state=TrialState.FAIL)
        raise
    for number, (trial, weights, trial_jobs) in by_trial.items():
        results = [r for r in outcome.results if Job.from_json(r["job"]) in trial_jobs]
        value = score(space, results)
        trial.set_user_attr("metrics", _means(results))
        if fixed:
            short, rewards = shortfall(weights, results, fixed)
            trial.set_user_attr("shortfall", short)
            # A tie is no win (as in the experiment's policy check), but Optuna counts <= 0 feasible.
            trial.set_constraint("shortfall", short if short < 0 else max(short, 1e-12))
            trial.set_user_attr("rewards", rewards)
        study.tell(trial, value)
        if on_trial:
            on_trial(number, weights, value, _feasible(trial))


def _feasible(trial) -> bool:
    """The trial out-earned the ``must_beat`` policies (a tie is no win), or the space has none."""
    return trial.user_attrs.get("shortfall", -1.0) < 0


def _row(trial) -> dict:
    row = {"trial": trial.number, "score": trial.value, "weights": trial.params,
           "metrics": trial.user_attrs.get("metrics", {})}
    if "shortfall" in trial.user_attrs:
        row.update(shortfall=trial.user_attrs["shortfall"], rewards=trial.user_attrs["rewards"])
    return row


def _means(results: list[dict]) -> dict[str, float | None]:
    names = [m for m in METRICS if m != "cycles"]
    out = {}
    for name in names:
        values = [r["metrics"][name] for r in results if r["metrics"].get(name) is not None]
        out[name] = mean_ci(values)[0] if values else None
    return out


def _write_outcome(space: Space, study, out: Path) -> dict:
    finished = [t for t in study.trials if t.state.is_finished() and t.value is not None]
    feasible = [t for t in finished if _feasible(t)]
    # None out-earns the fixed policies: the one closest to doing so, said to fall short.
    best = max(feasible, key=lambda t: t.value) if feasible else min(finished, key=lambda t: t.user_attrs["shortfall"])
    rows = [_row(t) for t in finished]
    write_json(out / "trials.json", rows)
    baseline = rows[0] if space.baseline and rows else None  # enqueued first, and again if it was lost to a kill
    note = (f"Found by icarus search ({len(rows)} trials) for: "
            + ", ".join(f"{c:+g} x {m}" for m, c in space.objective.items())
            + f"\nscore {best.value:.4g}; metrics: "
            + ", ".join(f"{k} {v:.3g}" for k, v in best.user_attrs.get("metrics", {}).items() if v is not None))
    if space.must_beat:
        rewards = best.user_attrs["rewards"]
        note += ("\nreward per cycle: " + ", ".join(f"{k} {v:.3g}" for k, v in rewards.items())
                 + ("" if feasible else f"\nno trial's trained runs out-earned {', '.join(space.must_beat)}: "
                    "this one came closest"))
    write_text(out / "best.toml", reward_toml(f"{space.name} (searched)", "the best reward table the search found",
                                              dict(best.params), note))
    result = {"best": _row(best), "baseline": baseline, "trials": len(rows), "must_beat": list(space.must_beat),
              "feasible": len(feasible) if space.must_beat else None}
    write_json(out / "best.json", result)
    return result
