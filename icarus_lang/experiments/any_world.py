"""``icarus experiment`` in any world: a skill trained on several reward tables, several seeds each.

A user's world (``--world module:factory``) or a Gymnasium env (``--env ID
--binding FILE``) has no behaviour metrics of its own, so a run measures
what every world has (:class:`~icarus_lang.agent.Tally`): each action's
share of the window's cycles, each reward feature's mean, reward per cycle
and per episode. Each run is an :class:`~icarus_lang.agent.Agent` trained
``cycles`` cycles (a ``GymAgent`` on an env), the world built in the worker
from its spec with the run's seed (never pickled from the parent). The
fixed policies of ``policies.py`` (first applicable option, uniformly
random, prefer-K) act on the same skill and seeds, and since the reward is
linear in the features, one fixed run serves every table. Runs are saved
as ``runs/<name>.json`` when they end, and reused by a rerun while their
job and inputs are unchanged, as the freeway experiment does (``runner.py``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import json
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import IcarusError
from ..heap import settled
from ..sequential import total
from .policies import window_reward
from .runner import Outcome, code_inputs, recording, run_local, split_saved


@dataclass(frozen=True)
class WorldJob:
    """One run: a trained table (``reward``) or a fixed policy (``policy``) in a world, with a seed."""

    plan: str  #: the skill's plan file
    world: str  #: module:factory or file.py:factory ("" for an env)
    env: str  #: a Gymnasium env id ("" for a world of the user's)
    binding: str  #: the env's binding file ("" for a world of the user's)
    driver: str  #: the reward table's file stem, or policy-NAME for a fixed policy
    reward: str  #: the reward table file ("" for a fixed policy, or a binding's own reward)
    seed: int  #: fixes the world (its factory's seed=, or the env's first reset) and the learner's exploration
    cycles: int  #: the run's length
    window: int  #: measured over the last this many cycles
    config: str = ""  #: TOML file with a [learner] table ("" for SHARSHA's defaults)
    policy: str = ""  #: the fixed policy acting instead of a learner; "" for a trained run

    @property
    def name(self) -> str:
        return f"{self.driver}-seed{self.seed}"

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def world_jobs(plan: str, world: str, env: str, binding: str, rewards: list[str], runs: int, cycles: int,
               window: int, seed: int = 0, config: str = "", policies: tuple[str, ...] = ()) -> list[WorldJob]:
    """Every run of the experiment: each table ``runs`` times (seeds ``seed`` ..), then each fixed policy
    on the same seeds. Tables are named by file stem, which must differ; "" is an env's binding's own
    reward (its [reward] table, or the env's reward), named by the binding's stem."""
    stems = [Path(r or binding).stem for r in rewards]
    twice = sorted({s for s in stems if stems.count(s) > 1})
    if twice:
        raise IcarusError(f"two reward tables are named {twice[0]} (the file's stem names a table's runs): rename one")
    base = dict(plan=plan, world=world, env=env, binding=binding, cycles=cycles, window=min(window, cycles),
                config=config)
    jobs = [WorldJob(driver=stem, reward=r, seed=seed + k, **base) for stem, r in zip(stems, rewards)
            for k in range(runs)]
    jobs += [WorldJob(driver=f"policy-{p}", reward="", seed=seed + k, policy=p, **base) for p in policies
             for k in range(runs)]
    return jobs


def build_world(job: WorldJob):
    """The run's world, built here from its spec."""
    if job.env:
        from ..envs import GymWorld

        return GymWorld(job.env, job.binding, seed=job.seed)
    from ..world_loader import load_world

    return load_world(job.world, job.seed)


class EpisodeFeatures:
    """Each reward feature's sum over every episode begun and ended while recording (as Tally's returns):
    any table's episode returns follow from them."""

    def __init__(self, features):
        self.features, self.episodes, self._sums = tuple(features), [], None

    def record(self, step) -> None:
        if self._sums is not None:
            for name in self.features:
                self._sums[name] += step.features[name]
        if step.episode_over:
            if self._sums is not None:
                self.episodes.append(self._sums)
            self._sums = dict.fromkeys(self.features, 0.0)


def returns(weights: dict[str, float], episodes: list[dict[str, float]]) -> list[float]:
    return [total(w * sums[f] for f, w in weights.items()) for sums in episodes]


def run_world_job(job: WorldJob, root: str = ".") -> dict:
    """Train (or act with a fixed policy) one run; its Tally over the window and the feature sums."""
    from ..agent import Agent, Tally
    from ..rewards import load_reward, reward_table
    from .policies import chooser

    read = inputs(job, root)  # before the run: a file edited meanwhile must not pass as this one
    started = time.perf_counter()
    world = build_world(job)
    if job.policy:
        agent = Agent(job.plan, world, chooser=chooser(job.policy, job.seed))
        reward = None
    else:
        if job.reward:
            reward = load_reward(job.reward, world.reward_features)
        else:
            reward = reward_table(world.default_reward, world.reward_features, f"{job.env} reward", file=job.binding)
        kind = Agent
        if job.env:
            from ..envs import GymAgent as kind
        agent = kind(job.plan, world, reward=reward, learner=_learner(job), seed=job.seed)
    tally, episodes = Tally(world.reward_features), EpisodeFeatures(world.reward_features)
    with settled():
        for cycle in range(job.cycles):
            step = agent.step()
            if cycle >= job.cycles - job.window:
                tally.record(step)
                episodes.record(step)
    summary = tally.summary()
    means = {name: summary[f"mean:{name}"] for name in world.reward_features}
    result = {"job": job.to_json(), "inputs": read, "metrics": summary, "feature_means": means,
              "episode_features": episodes.episodes, "seconds": time.perf_counter() - started}
    if reward is not None:
        result.update(weights=dict(reward.weights), window_reward=window_reward(reward.weights, means))
    return result


def _learner(job: WorldJob):
    from ..settings import load_settings

    return load_settings(job.config or None, ("learner",)).learner


def inputs(job: WorldJob, root: str = ".") -> dict[str, str]:
    """The SHA-256 of what a run reads (plan, table, config, binding, the world's module), of the learner
    settings in force, the package's version and the learner's rules' version: a saved run is reused only
    while they are unchanged."""
    from ..config import as_json
    from ..models import file_sha256

    files = {"plan": job.plan, "reward": job.reward, "config": job.config, "binding": job.binding,
             "world": _module_file(job.world)}
    found = {name: file_sha256(Path(root) / path) for name, path in files.items() if path}
    text = json.dumps(as_json(_learner(job)), sort_keys=True)
    found["settings"] = hashlib.sha256(text.encode()).hexdigest()
    return {**found, **code_inputs()}


def _module_file(spec: str) -> str:
    """The file a ``module:factory`` spec runs ("" if none is found: then only its name is compared)."""
    where = spec.rpartition(":")[0]
    if not where:
        return ""
    if where.endswith(".py") or "/" in where:
        return where
    try:
        found = importlib.util.find_spec(where)
    except (ImportError, ValueError):
        return ""
    return found.origin if found is not None and found.origin and found.origin.endswith(".py") else ""


def run_world_jobs(jobs: list[WorldJob], out: Path, root: str = ".", workers: int | None = None,
                   on_done=None) -> Outcome:
    """Every job not yet saved under ``out``, on a local process pool; all results in the jobs' order."""
    def path_of(job):
        return result_path(out, job)

    outcome, pending = split_saved(jobs, path_of, lambda job: inputs(job, root))
    if pending:
        run_local(pending, root, workers, recording(outcome, path_of, on_done), run_world_job)
    order = {job.name: i for i, job in enumerate(jobs)}
    outcome.results.sort(key=lambda r: order.get(WorldJob(**r["job"]).name, len(order)))
    return outcome


def result_path(out: Path, job: WorldJob) -> Path:
    return out / "runs" / f"{job.name}.json"
