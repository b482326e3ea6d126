"""Does the reward table, not the seed, decide the behaviour? The reliability section of the report.

- Single-run driver identification per density: leave-one-out nearest centroid over the drivers, from
  one run's behaviour metrics (z-scored over the density's runs; counts as log1p; a run that never had
  a car ahead counts at the sensor's 500 ft), with its confusion matrix. The same method as the outside
  checker /work/shared/tools/separability.py, so that the two agree.
- Per driver and metric, the spread across runs: min, median, max, interquartile mean and CV.
- Per metric, one-way ANOVA's F: the between-driver mean square over the within-driver mean square.
"""

from __future__ import annotations

import math
import statistics

import numpy as np
from scipy import stats

from .evidence import iqm

METRICS = ("speed_deviation", "following_distance", "lane_changes", "speed_changes", "cutoffs",
           "lane_left", "lane_center", "lane_right")
COUNTS = {"lane_changes", "speed_changes", "cutoffs"}
NO_CAR_AHEAD_FT = 500.0  # the sensor range: what a run that never saw a car ahead is counted at


def _feature(metrics: dict, name: str) -> float:
    value = metrics.get(name)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return NO_CAR_AHEAD_FT if name == "following_distance" else 0.0
    return math.log1p(value) if name in COUNTS else float(value)


def _paper_runs(results: list[dict]) -> dict[str, list[dict]]:
    by_density: dict[str, list[dict]] = {}
    for r in results:
        if r["job"]["study"] == "paper":
            by_density.setdefault(str(r["job"]["density"]), []).append(r)
    return by_density


def identification(results: list[dict]) -> dict[str, dict]:
    """Per density: accuracy, hits, runs, chance and the confusion matrix {true driver: {guessed: runs}}.

    A density with one run has no other to guess from, and is left out."""
    out = {}
    for density, runs in _paper_runs(results).items():
        if len(runs) < 2:
            continue
        drivers = [r["job"]["driver"] for r in runs]
        out[density] = nearest_centroid(drivers, [[_feature(r["metrics"], m) for m in METRICS] for r in runs])
    return out


def nearest_centroid(drivers: list[str], rows: list[list[float]]) -> dict:
    """Leave-one-out nearest centroid of each run's row (z-scored over the runs) among the drivers':
    accuracy, hits, runs, chance and the confusion matrix {true driver: {guessed: runs}}."""
    x = np.array(rows, dtype=float)
    sd = x.std(axis=0)
    z = (x - x.mean(axis=0)) / np.where(sd > 0, sd, 1.0)
    names = list(dict.fromkeys(drivers))
    confusion = {d: dict.fromkeys(names, 0) for d in names}
    for i, truth in enumerate(drivers):
        others = [j for j in range(len(drivers)) if j != i]
        # Candidates in order of first appearance, the first nearest winning a tie, as separability.py does.
        candidates = list(dict.fromkeys(drivers[j] for j in others))
        distances = [((z[i] - z[[j for j in others if drivers[j] == d]].mean(axis=0)) ** 2).sum()
                     for d in candidates]
        confusion[truth][candidates[int(np.argmin(distances))]] += 1
    hits = sum(confusion[d][d] for d in names)
    return {"accuracy": hits / len(drivers), "hits": hits, "runs": len(drivers), "chance": 1 / len(names),
            "confusion": confusion}


def spread(results: list[dict]) -> dict[str, dict[str, dict[str, dict]]]:
    """{density: {driver: {metric: min, median, max, iqm, mean, cv, n}}} over the paper study's runs.

    CV is the sample standard deviation over the mean (None where the mean is 0 or there is one run);
    runs without a value (no car ever ahead) are left out and counted in ``missing``.
    """
    out: dict = {}
    for density, runs in _paper_runs(results).items():
        for driver in dict.fromkeys(r["job"]["driver"] for r in runs):
            mine = [r["metrics"] for r in runs if r["job"]["driver"] == driver]
            for metric in METRICS:
                values = sorted(float(m[metric]) for m in mine if m.get(metric) is not None)
                if not values:
                    cell = {"n": 0, "missing": len(mine)}
                else:
                    mean = statistics.fmean(values)
                    sd = statistics.stdev(values) if len(values) > 1 else None
                    cell = {"n": len(values), "missing": len(mine) - len(values), "min": values[0],
                            "median": statistics.median(values), "max": values[-1], "iqm": iqm(values),
                            "mean": mean, "cv": sd / mean if sd is not None and mean else None}
                out.setdefault(density, {}).setdefault(driver, {})[metric] = cell
    return out


def variance_ratio(results: list[dict]) -> dict[str, dict[str, dict]]:
    """{density: {metric: {"f", "p"}}}: the between-driver over the within-driver mean square (ANOVA's F).

    On the scale identification uses (counts as log1p, no car ahead at 500 ft). F is None where every
    driver's runs are constant (no within-driver variance).
    """
    out: dict = {}
    for density, runs in _paper_runs(results).items():
        drivers = list(dict.fromkeys(r["job"]["driver"] for r in runs))
        for metric in METRICS:
            groups = [[_feature(r["metrics"], metric) for r in runs if r["job"]["driver"] == d] for d in drivers]
            within = sum(((np.array(g) - np.mean(g)) ** 2).sum() for g in groups)
            if len(groups) < 2 or within == 0 or sum(len(g) for g in groups) <= len(groups):
                out.setdefault(density, {})[metric] = {"f": None, "p": None}
                continue
            found = stats.f_oneway(*groups)
            out.setdefault(density, {})[metric] = {"f": float(found.statistic), "p": float(found.pvalue)}
    return out


def alike(results: list[dict]) -> dict[str, list[int]]:
    """Per density, the seeds at which the runs of every driver of that density behaved identically (every
    behaviour metric equal): no reward table changed what the skill did there, as where the world offers no
    choice, so no run of that seed can be told by its driver but by chance. Densities of one driver are not read."""
    out: dict[str, list[int]] = {}
    for density, runs in _paper_runs(results).items():
        drivers = {r["job"]["driver"] for r in runs}
        by_seed: dict[int, list[dict]] = {}
        for r in runs:
            by_seed.setdefault(r["job"]["seed"], []).append(r)
        same = [seed for seed, group in sorted(by_seed.items())
                if len(drivers) > 1 and {r["job"]["driver"] for r in group} == drivers
                and len({repr(sorted(r["metrics"].items())) for r in group}) == 1]
        if same:
            out[density] = same
    return out


def reliability(results: list[dict]) -> dict:
    """The reliability section of claims.json."""
    return {"identification": identification(results), "alike": alike(results), "spread": spread(results),
            "variance_ratio": variance_ratio(results)}


def alike_sentence(section: dict) -> str:
    """What the report says of the seeds at which every driver behaved alike ("" if none)."""
    found = section.get("alike") or {}
    if not found:
        return ""
    where = "; ".join(f"{density} density seed{'s' * (len(seeds) > 1)} {', '.join(map(str, seeds))}"
                      for density, seeds in found.items())
    return (f"Every driver's run behaved identically at {where} (every behaviour metric equal): no reward table "
            "changed what the skill did there, as where the world offers no choice, and its runs are named only by "
            "chance.")


def _g(value) -> str:
    return "-" if value is None else f"{value:.3g}"


def reliability_markdown(section: dict) -> list[str]:
    """The reliability section of claims.md."""
    lines = ["## Reliability: does the reward, not the seed, decide the behaviour?", ""]
    found = section["identification"]
    if not found:
        return [*lines, "Not measured: no runs of the paper's study.", ""]
    lines += ["Driver identified from one run's behaviour (leave-one-out nearest centroid over the drivers; "
              "metrics z-scored, counts as log1p, no car ahead counted at 500 ft):", ""]
    for density, ident in found.items():
        lines.append(f"- {density} density: {ident['accuracy']:.0%} ({ident['hits']}/{ident['runs']}; "
                     f"chance {ident['chance']:.0%})")
    if alike_sentence(section):
        lines += ["", alike_sentence(section)]
    for density, ident in found.items():
        names = list(ident["confusion"])
        lines += ["", f"Confusion at {density} density (rows: the driver that made the run; columns: the guess):", "",
                  "| driver | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        lines += [f"| {d} | " + " | ".join(str(ident["confusion"][d][g]) for g in names) + " |" for d in names]
    ratios = section["variance_ratio"]
    lines += ["", "Between-driver over within-driver variance per metric (one-way ANOVA F; "
              "large: the reward decides, near 1: the seed does):", "",
              "| density | " + " | ".join(METRICS) + " |", "|---|" + "---|" * len(METRICS)]
    lines += [f"| {density} | " + " | ".join(_g(ratios[density][m]["f"]) for m in METRICS) + " |"
              for density in ratios]
    lines += ["", "Spread across runs: min / median / max (CV):", "",
              "| density | driver | " + " | ".join(METRICS) + " |", "|---|---|" + "---|" * len(METRICS)]
    for density, drivers in section["spread"].items():
        for driver, cells in drivers.items():
            shown = [f"{_g(c.get('min'))} / {_g(c.get('median'))} / {_g(c.get('max'))} ({_g(c.get('cv'))})"
                     if c["n"] else "not measured" for c in (cells[m] for m in METRICS)]
            lines.append(f"| {density} | {driver} | " + " | ".join(shown) + " |")
    return [*lines, ""]
