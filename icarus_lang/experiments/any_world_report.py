"""What an experiment in any world found (``any_world.py``): per reward table, its reward, its behaviour,
its quality against fixed policies, and whether one run tells the tables apart; ``runs.csv`` and
``summary.json`` written atomically. Nothing here prints: the CLI renders the report
(``world_tables.py``)."""

from __future__ import annotations

import csv
import io
import statistics
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from ..models import write_atomically
from .any_world import returns
from .policies import quality, window_reward
from .reliability import nearest_centroid
from .runner import write_json

STUDY = "world"  # what policies.quality groups runs by, beside the driver: one group here


@dataclass
class WorldReport:
    drivers: list[str]  #: the reward tables' names (file stems), in the order given
    policies: list[str]  #: the fixed policies' driver names (policy-NAME)
    reward: dict[str, dict] = field(default_factory=dict)  #: table -> spread of its window reward over runs
    returns: dict[str, dict] = field(default_factory=dict)  #: table -> spread of its runs' mean episode return
    behaviour: dict[str, dict[str, dict]] = field(default_factory=dict)  #: driver -> metric -> spread over runs
    quality: list[dict] = field(default_factory=list)  #: policies.quality's rows, one per table
    #: the same over each run's mean return per episode, where episodes ended in the window
    episode_quality: list[dict] = field(default_factory=list)
    #: table or fixed policy -> its runs with no episode begun and ended in the window (left out of episode_quality)
    no_episode: dict[str, int] = field(default_factory=dict)
    identification: dict | None = None  #: reliability.nearest_centroid over the trained runs (2+ tables)

    def to_json(self) -> dict:
        return {"drivers": self.drivers, "policies": self.policies, "reward": self.reward, "returns": self.returns,
                "behaviour": self.behaviour, "quality": self.quality,
                "episode_quality": self.episode_quality,
                "no_episode": self.no_episode, "identification": self.identification}


def spread(values: list[float]) -> dict:
    """min, median, max and mean of the values present (None left out and counted in ``missing``)."""
    present = [v for v in values if v is not None]
    if not present:
        return {"n": 0, "missing": len(values)}
    return {"n": len(present), "missing": len(values) - len(present), "min": min(present),
            "median": statistics.median(present), "max": max(present), "mean": statistics.fmean(present)}


def _mean_return(weights: dict, result: dict) -> float | None:
    found = returns(weights, result.get("episode_features", []))
    return statistics.fmean(found) if found else None


def measured(result: dict) -> dict:
    """A run's Tally metrics and, per reward feature, its mean sum per episode (``episode:NAME``; in a
    Gymnasium env ``episode:reward`` is the env's own episode return)."""
    episodes = result.get("episode_features", [])
    sums = {f"episode:{name}": statistics.fmean(e[name] for e in episodes) if episodes else None
            for name in result["feature_means"]}
    return {**result["metrics"], **sums}


def world_report(results: list[dict]) -> WorldReport:
    results = [{**r, "metrics": measured(r)} for r in results]
    by_driver: dict[str, list[dict]] = {}
    for r in results:
        by_driver.setdefault(r["job"]["driver"], []).append(r)
    trained = [r for r in results if not r["job"]["policy"]]
    fixed = [r for r in results if r["job"]["policy"]]
    drivers = list(dict.fromkeys(r["job"]["driver"] for r in trained))
    report = WorldReport(drivers, list(dict.fromkeys(r["job"]["driver"] for r in fixed)))
    for driver in drivers:
        runs = by_driver[driver]
        report.reward[driver] = spread([r["window_reward"] for r in runs])
        report.returns[driver] = spread([_mean_return(r["weights"], r) for r in runs])
    groups = ("action:", "mean:", "episode:")  # counts and rewards first, then each group by name
    keys = sorted(dict.fromkeys(k for r in results for k in r["metrics"]),
                  key=lambda k: next((i + 1, k) for i, g in enumerate(groups) if k.startswith(g))
                  if k.startswith(groups) else (0, ""))
    for driver, runs in by_driver.items():  # an action never taken is a share of 0, not a missing value
        report.behaviour[driver] = {k: spread([r["metrics"].get(k, 0.0 if k.startswith("action:") else None)
                                              for r in runs]) for k in keys}
    grouped = lambda rs: [{**r, "job": {**r["job"], "study": STUDY, "density": ""}} for r in rs]  # noqa: E731
    report.quality = quality(grouped(trained), grouped(fixed))
    if any(r.get("episode_features") for r in results):
        report.episode_quality = quality(grouped(trained), grouped(fixed), measure=_mean_return)
        report.no_episode = dict(Counter(r["job"]["driver"] for r in results if not r.get("episode_features")))
    if len(drivers) > 1:
        keys = sorted({k for r in trained for k in r["metrics"] if k.startswith(("action:", "mean:"))})
        report.identification = nearest_centroid([r["job"]["driver"] for r in trained],
                                                 [[r["metrics"].get(k) or 0.0 for k in keys] for r in trained])
    return report


def runs_csv(results: list[dict]) -> str:
    """One row per run: its job, its own window reward, every table's window reward and return from
    the run's features (a fixed policy's under each table), and every metric of :func:`measured`."""
    results = [{**r, "metrics": measured(r)} for r in results]
    tables = {r["job"]["driver"]: r["weights"] for r in results if "weights" in r}
    metrics = sorted({k for r in results for k in r["metrics"]} - {"cycles"})  # the window, a column already
    columns = ["driver", "policy", "seed", "cycles", "window", "window_reward",
               *(f"{kind}:{t}" for t in tables for kind in ("reward", "return")), *metrics, "seconds"]
    out = io.StringIO()
    writer = csv.DictWriter(out, columns, lineterminator="\n")
    writer.writeheader()
    for r in results:
        job = r["job"]
        row = {"driver": job["driver"], "policy": job["policy"], "seed": job["seed"], "cycles": job["cycles"],
               "window": job["window"], "window_reward": r.get("window_reward", ""), "seconds": r["seconds"]}
        for t, weights in tables.items():
            row[f"reward:{t}"] = window_reward(weights, r["feature_means"])
            found = _mean_return(weights, r)
            row[f"return:{t}"] = "" if found is None else found
        row.update({k: "" if r["metrics"].get(k) is None else r["metrics"][k] for k in metrics})
        writer.writerow(row)
    return out.getvalue()


def write_world_report(results: list[dict], out: Path) -> WorldReport:
    report = world_report(results)
    write_atomically(out / "runs.csv", runs_csv(results))
    write_json(out / "summary.json", report.to_json())
    return report
