"""The statistics behind each claim: intervals, rank agreement, sign tests paired by seed, bootstrap ratios.

scipy.stats does the statistics. rliable (the RL community's library for few-run comparisons) was
tried first and left out: its newest release (1.2.0) pins arch < 8, and arch 7.2, the newest such,
fails on import with pandas 3 (``deprecate_kwarg() missing 1 required positional argument``), so it
does not install cleanly beside a current numpy and pandas. Its stratified bootstrap is, for one task,
the plain bootstrap over runs that ``scipy.stats.bootstrap`` gives; its interquartile mean is
``scipy.stats.trim_mean(x, 0.25)``; its probability of improvement is the Mann-Whitney U statistic
over the product of the sample sizes.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import stats

from ..sequential import total
from .summary import interval, mean_ci

BOOTSTRAP_SEED = 0  # fixed, so that the same runs give the same report, byte for byte
RESAMPLES = 10_000


def spearman(a: list[float], b: list[float]) -> float:
    """Spearman's rank correlation, ties given their average rank; 0 where either side is constant."""
    if len(set(a)) < 2 or len(set(b)) < 2:
        return 0.0
    return float(stats.spearmanr(a, b).statistic)


class Runs:
    """Per-run values by study, density, driver and seed, for the comparisons paired by seed."""

    def __init__(self, results: list[dict]):
        self.cells: dict[tuple, dict[int, dict]] = {}
        for r in results:
            job = r["job"]
            self.cells.setdefault((job["study"], str(job["density"]), job["driver"]), {})[job["seed"]] = r["metrics"]

    def values(self, study: str, density: str, driver: str, metric: str) -> dict[int, float]:
        runs = self.cells.get((study, density, driver), {})
        return {seed: float(m[metric]) for seed, m in runs.items() if m.get(metric) is not None}

    def pairs(self, study: str, density: str, a: str, metric_a: str, b: str, metric_b: str
              ) -> dict[int, tuple[float, float]]:
        """{seed: (a's metric_a, b's metric_b)} over the seeds both have a value for."""
        va, vb = self.values(study, density, a, metric_a), self.values(study, density, b, metric_b)
        return {seed: (va[seed], vb[seed]) for seed in sorted(va.keys() & vb.keys())}

    def driver_means(self, study: str, first: str, second: str, drivers: list[str], metric: str
                     ) -> dict[int, tuple[float, float]]:
        """{seed: (the drivers' mean at ``second``, their mean at ``first``)} over seeds every driver has."""
        tables = [self.values(study, density, d, metric) for density in (second, first) for d in drivers]
        seeds = sorted(set.intersection(*(set(t) for t in tables))) if tables else []
        n = len(drivers)
        return {s: (total(t[s] for t in tables[:n]) / n, total(t[s] for t in tables[n:]) / n) for s in seeds}

    @staticmethod
    def separated_means(pairs: dict[int, tuple[float, float]]) -> bool | None:
        """Whether the t-intervals of the two sides of ``pairs`` do not overlap (None under two seeds)."""
        if len(pairs) < 2:
            return None
        cells = []
        for side in (0, 1):
            mean, half, _ = mean_ci([p[side] for p in pairs.values()])
            cells.append({"mean": mean, "ci95": half})
        return separated(*cells)


def separated(a: dict, b: dict) -> bool | None:
    """Whether two summary cells' 95% intervals do not overlap; None where either has no interval."""
    ends = []
    for cell in (a, b):
        lo, hi = cell.get("lo"), cell.get("hi")
        if lo is None or hi is None:
            if cell.get("ci95") is None or math.isnan(cell["ci95"]):
                return None
            lo, hi = cell["mean"] - cell["ci95"], cell["mean"] + cell["ci95"]
        ends.append((lo, hi))
    (alo, ahi), (blo, bhi) = ends
    return ahi < blo or bhi < alo


def sign_test(pairs: dict[int, tuple[float, float]], better: Callable[[float, float], bool], against: str
              ) -> dict | None:
    """Seeds in which the claimed side (first of each pair) is better, worse or tied; exact two-sided p."""
    if not pairs:
        return None
    wins = sum(better(a, b) for a, b in pairs.values())
    ties = sum(a == b for a, b in pairs.values())
    losses = len(pairs) - wins - ties
    p = float(stats.binomtest(wins, wins + losses, 0.5).pvalue) if wins + losses else 1.0
    return {"against": against, "wins": wins, "losses": losses, "ties": ties, "p": p}


def bootstrap_ratio(a: list[float], b: list[float]) -> tuple[float, float] | None:
    """Percentile bootstrap 95% interval of mean(a) / mean(b), resampling seeds (a[k], b[k] share seed k)."""
    if len(a) < 2 or len(a) != len(b):
        return None

    def ratio(x, y, axis=-1):
        num, den = np.mean(x, axis=axis), np.mean(y, axis=axis)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.where(num > 0, np.inf, 0.0))

    found = stats.bootstrap((np.asarray(a, float), np.asarray(b, float)), ratio, paired=True, vectorized=True,
                            n_resamples=RESAMPLES, confidence_level=0.95, method="percentile",
                            rng=np.random.default_rng(BOOTSTRAP_SEED))
    lo, hi = float(found.confidence_interval.low), float(found.confidence_interval.high)
    return None if math.isnan(lo) or math.isnan(hi) else (lo, hi)


def iqm(values: list[float]) -> float:
    """The interquartile mean: the mean of the middle half (rliable's robust aggregate)."""
    return float(stats.trim_mean(values, 0.25))


def improvement(a: list[float], b: list[float]) -> float:
    """P(X > Y) + P(X = Y) / 2 for a run X of ``a`` and Y of ``b`` (rliable's probability of improvement)."""
    return float(stats.mannwhitneyu(a, b).statistic) / (len(a) * len(b))


__all__ = ["Runs", "bootstrap_ratio", "improvement", "interval", "iqm", "separated", "sign_test", "spearman"]
