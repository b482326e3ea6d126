"""Summaries across runs: means and 95% confidence intervals per driver, density and metric."""

from __future__ import annotations

import csv
import io
import math
from collections import defaultdict

from scipy import stats

from ..sequential import total

METRIC_ORDER = ("speed_deviation", "following_distance", "lane_changes", "speed_changes", "cutoffs",
                "collisions", "passed", "lane_left", "lane_center", "lane_right")

SHARES = ("lane_left", "lane_center", "lane_right")  # fractions of time: their intervals are kept inside [0, 1]


def t95(df: int) -> float:
    """The two-sided 95% quantile of Student's t with ``df`` degrees of freedom."""
    return float(stats.t.ppf(0.975, df))


def mean_ci(values: list[float]) -> tuple[float, float, int]:
    """Mean, half-width of its 95% confidence interval (t distribution), number of values."""
    n = len(values)
    if n == 0:
        return math.nan, math.nan, 0
    mean = total(values) / n
    if n == 1:
        return mean, math.nan, 1
    sd = math.sqrt(total((v - mean) ** 2 for v in values) / (n - 1))
    return mean, t95(n - 1) * sd / math.sqrt(n), n


def interval(name: str, mean: float, half: float) -> tuple[float | None, float | None]:
    """The 95% interval's ends; a fraction's clipped to [0, 1], where a t-interval may otherwise reach."""
    if math.isnan(half):
        return None, None
    lo, hi = mean - half, mean + half
    return (max(lo, 0.0), min(hi, 1.0)) if name in SHARES else (lo, hi)


def summarise(results: list[dict]) -> dict:
    """{study: {density: {driver: {metric: {"mean", "ci95", "n"}}}}} over the runs' metrics."""
    groups: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(lambda: defaultdict(list))))
    for result in results:
        job = result["job"]
        metrics = dict(result["metrics"])
        metrics["reward_mean"] = result.get("reward_mean")
        metrics["window_reward"] = result.get("window_reward")
        for name, value in metrics.items():
            if value is not None and name != "cycles":
                groups[job["study"]][str(job["density"])][job["driver"]][name].append(float(value))
    summary: dict = {}
    for study, densities in groups.items():
        for density, drivers in densities.items():
            for driver, metrics in drivers.items():
                for name, values in metrics.items():
                    mean, ci, n = mean_ci(values)
                    lo, hi = interval(name, mean, ci)
                    summary.setdefault(study, {}).setdefault(density, {}).setdefault(driver, {})[name] = {
                        "mean": mean, "ci95": None if math.isnan(ci) else ci, "lo": lo, "hi": hi, "n": n}
    return summary


def runs_csv(results: list[dict]) -> str:
    """One row per run: its job and every metric. ``cycles`` is the run's length; ``window`` the cycles measured."""
    out = io.StringIO()
    fields = ["study", "density", "driver", "seed", "cycles", "window", *METRIC_ORDER, "reward_mean",
              "window_reward", "seconds"]
    writer = csv.DictWriter(out, fields, extrasaction="ignore")
    writer.writeheader()
    for r in results:
        measured = {k: v for k, v in r["metrics"].items() if k != "cycles"}  # the window's length, not the run's
        writer.writerow({**measured, **{k: r["job"][k] for k in ("study", "density", "driver", "seed", "cycles", "window")},
                         "reward_mean": r.get("reward_mean"), "window_reward": r.get("window_reward"),
                         "seconds": round(r["seconds"], 3)})
    return out.getvalue()


def window_rewards(path, study: str = "paper") -> dict[tuple[str, str, int], float]:
    """From a ``runs.csv`` that ``runs_csv`` wrote: {(density, driver, seed): mean reward per cycle over the
    window} for one study's runs with a reward recorded."""
    with open(path, newline="") as f:
        return {(r["density"], r["driver"], int(r["seed"])): float(r["window_reward"])
                for r in csv.DictReader(f) if r["study"] == study and r["window_reward"] not in ("", None)}


def policies_csv(results: list[dict]) -> str:
    """One row per fixed-policy run: its job, metrics and (``mean:FEATURE``) each reward feature's mean over the
    window."""
    from ..freeway.features import FEATURES

    out = io.StringIO()
    fields = ["study", "density", "policy", "seed", "cycles", "window", *METRIC_ORDER, *(f"mean:{f}" for f in FEATURES),
              "seconds"]
    writer = csv.DictWriter(out, fields, extrasaction="ignore")
    writer.writeheader()
    for r in results:
        measured = {k: v for k, v in r["metrics"].items() if k != "cycles"}
        writer.writerow({**measured, **{f"mean:{f}": v for f, v in r.get("feature_means", {}).items()},
                         **{k: r["job"][k] for k in ("study", "density", "policy", "seed", "cycles", "window")},
                         "seconds": round(r["seconds"], 3)})
    return out.getvalue()


def summary_csv(summary: dict) -> str:
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(["study", "density", "driver", "metric", "mean", "ci95", "lo", "hi", "n"])
    for study, densities in summary.items():
        for density, drivers in densities.items():
            for driver, metrics in drivers.items():
                for name, cell in metrics.items():
                    writer.writerow([study, density, driver, name, cell["mean"], cell["ci95"], cell.get("lo"),
                                     cell.get("hi"), cell["n"]])
    return out.getvalue()
