"""The paper's qualitative findings, checked against an experiment's summary and runs.

Each claim is stated as the paper makes it and evaluated on the means
across runs; where a driver it needs was not run, or a metric was never
measured (no car ever ahead), it is "not measured". The claims themselves
are never changed to fit the results. With the runs, each claim also says
whether the claimed side's 95% interval separates from the runner-up's,
and gives a sign test paired by seed (every driver's run k has seed k).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..sequential import total
from .evidence import Runs, bootstrap_ratio, separated, sign_test, spearman
from .protocol import PAPER_DRIVERS

PROFILE = ("speed_deviation", "following_distance", "lane_changes", "speed_changes", "cutoffs")
LABEL = {"speed_deviation": "deviation from target speed", "following_distance": "following distance",
         "lane_changes": "lane changes", "speed_changes": "speed changes", "cutoffs": "cutoffs"}
SHAPE_RHO = 0.8  # every metric's rank agreement at least this: "virtually identical" (as the outside checker reads it)
PAPER_SHIFTS = 2  # "only two shifts in relative order, for the maximum number of lane changes and minimum ..."

__all__ = ["Claim", "evaluate", "spearman", "PROFILE", "LABEL"]


@dataclass(frozen=True)
class Claim:
    section: str
    statement: str
    holds: bool | None  # None: not measured
    evidence: str
    separated: bool | None = None  # the 95% intervals of the claimed side and its runner-up do not overlap
    paired: dict | None = None  # sign test by seed: wins, losses, ties of the claimed side, two-sided p
    figures: dict | None = None  # its numbers for tools that read claims.json (road rage: ratio, bootstrap interval)


def _mean(cell: dict | None, metric: str) -> float | None:
    if not cell or metric not in cell:
        return None
    return cell[metric]["mean"]


def _fmt(cell: dict, metric: str) -> str:
    c = cell[metric]
    ci = f" ± {c['ci95']:.3g}" if c.get("ci95") is not None else ""
    return f"{c['mean']:.3g}{ci}"


def _extreme(table: dict, runs: Runs, metric: str, driver: str, highest: bool, section: str,
             statement: str, density: str = "low") -> Claim:
    # The paper ranks its six drivers: with some of them missing, "the most" is not the paper's claim, and
    # another table run beside them is not one of its drivers.
    # A driver run that never measured the metric (no car ever ahead) is left out of the ranking.
    missing = [d for d in PAPER_DRIVERS if not table.get(d)]
    if missing:
        return Claim(section, statement, None, f"not measured: the paper ranks its six drivers, and "
                     f"{', '.join(missing)} {'was' if len(missing) == 1 else 'were'} not run at {density} density")
    present = {d: table[d] for d in PAPER_DRIVERS if _mean(table[d], metric) is not None}
    if driver not in present or len(present) < 2:
        return Claim(section, statement, None, f"{driver} or the other drivers never measured {LABEL[metric]}")
    ranked = sorted(present, key=lambda d: present[d][metric]["mean"], reverse=highest)
    best = present[ranked[0]][metric]["mean"]
    # A tie at the extreme holds (nobody has fewer), whichever order the drivers were listed in.
    holds = present[driver][metric]["mean"] == best
    tied = [d for d in ranked if d != driver and present[d][metric]["mean"] == best]
    shown = ", ".join(f"{d} {_fmt(present[d], metric)}" for d in ranked)
    note = f" (tied with {', '.join(tied)})" if holds and tied else ""
    rival = next(d for d in ranked if d != driver)  # the runner-up if it holds, the winner if not
    better = (lambda a, b: a > b) if highest else (lambda a, b: a < b)
    paired = sign_test(runs.pairs("paper", density, driver, metric, rival, metric), better, rival)
    return Claim(section, statement, holds, f"{'highest' if highest else 'lowest'} first: {shown}{note}",
                 separated(present[driver][metric], present[rival][metric]), paired)


def evaluate(summary: dict, total_collisions: int | None = None, runs: list[dict] | None = None) -> list[Claim]:
    """The claims of section 3, from the summary; ``runs`` (the trained runs) add the paired sign tests."""
    paper = summary.get("paper", {})
    low, high = paper.get("low", {}), paper.get("high", {})
    seeds = Runs(runs or [])
    s32, s33, s34, s35 = "3.2", "3.3", "3.4", "3.5"
    extremes = [
        ("speed_deviation", "airport", False, "The airport driver has the lowest deviation from target speed"),
        ("speed_deviation", "safe", True, "The safe driver has the highest deviation from target speed"),
        ("following_distance", "safe", True, "The safe driver has the longest following distance"),
        ("following_distance", "goldfish", False, "The goldfish driver has the shortest following distance"),
        ("lane_changes", "airport", True, "The airport driver makes the most lane changes"),
        ("lane_changes", "goldfish", False, "The goldfish driver makes the fewest lane changes"),
        ("cutoffs", "goldfish", False, "The goldfish driver performs the fewest cutoffs"),
        ("cutoffs", "reckless", True, "The reckless teenager performs the most cutoffs"),
    ]
    return [
        *(_extreme(low, seeds, metric, driver, highest, s32, text) for metric, driver, highest, text in extremes),
        _lanes(low.get("crowd-lover"), seeds, "crowd-lover", "lane_center", s33,
               "The crowd lover evolves a slight preference for the middle lane", strong=False),
        _lanes(low.get("crowd-hater"), seeds, "crowd-hater", "lane_right", s33,
               "The crowd hater evolves a strong preference for the right lane", strong=True),
        *_densities(low, high, seeds, s34),
        _collisions(total_collisions),
        _road_rage(summary.get("road-rage", {}), seeds, s35),
    ]


def _lanes(cell: dict | None, runs: Runs, driver: str, lane: str, section: str, statement: str,
           strong: bool) -> Claim:
    if not cell or lane not in cell:
        return Claim(section, statement, None, "the driver was not run")
    shares = {name: cell[name]["mean"] for name in ("lane_left", "lane_center", "lane_right")}
    favourite = max(shares, key=shares.get)
    holds = favourite == lane and (shares[lane] >= 0.5 if strong else True)
    rule = "its most used lane, with at least half the time" if strong else "its most used lane"
    shown = ", ".join(f"{k[5:]} {v:.2f}" for k, v in shares.items())
    rival = max((n for n in shares if n != lane), key=shares.get)
    paired = sign_test(runs.pairs("paper", "low", driver, lane, driver, rival), lambda a, b: a > b,
                       f"the {rival[5:]} lane")
    return Claim(section, statement, holds, f"time per lane: {shown} (holds if {lane[5:]} is {rule})",
                 separated(cell[lane], cell[rival]), paired)


def _extreme_drivers(table: dict, drivers: list[str], metric: str) -> tuple[set[str], set[str]]:
    values = {d: table[d][metric]["mean"] for d in drivers}
    top, bottom = max(values.values()), min(values.values())
    return {d for d, v in values.items() if v == top}, {d for d, v in values.items() if v == bottom}


DIRECTIONS = (  # section 3.4's shifts from low to high density: metric, whether it rises, the claim
    ("speed_deviation", True, "At high density it is harder to keep the target speed"),
    ("following_distance", False, "At high density following distances shrink"),
    ("lane_changes", False, "At high density there are fewer lane changes"),
    ("speed_changes", True, "At high density there are more speed changes"))


def _densities(low: dict, high: dict, runs: Runs, section: str) -> list[Claim]:
    drivers = [d for d in low if d in high]
    statement = ("The behaviour profiles keep their shape from low to high density (each metric's driver "
                 "ordering preserved)")
    if len(drivers) < 3:  # each claim listed, unmeasured, so that a report counts the paper's 17 whatever was run
        missing = [name for name, table in (("low", low), ("high", high)) if not table]
        why = (f"section 3.4 compares low and high density, and no {' or '.join(missing)}-density runs were made"
               if missing else "fewer than three drivers were run at both densities")
        return [Claim(section, text, None, why) for text in (statement, *(text for _, _, text in DIRECTIONS))]
    measured = [m for m in PROFILE if all(_mean(low[d], m) is not None and _mean(high[d], m) is not None
                                          for d in drivers)]
    missing = [LABEL[m] for m in PROFILE if m not in measured]
    if not measured:
        return [Claim(section, statement, None, "no metric was measured for every driver at both densities")]
    rhos = {m: spearman([low[d][m]["mean"] for d in drivers], [high[d][m]["mean"] for d in drivers])
            for m in measured}
    shifts = []
    for m in measured:
        (lo_top, lo_bottom), (hi_top, hi_bottom) = _extreme_drivers(low, drivers, m), _extreme_drivers(high, drivers, m)
        shifts += [f"most {LABEL[m]}"] if not lo_top & hi_top else []
        shifts += [f"fewest {LABEL[m]}"] if not lo_bottom & hi_bottom else []
    evidence = (f"Spearman rank agreement of the {len(drivers)} drivers, low vs high: "
                + ", ".join(f"{LABEL[m]} {r:+.2f}" for m, r in rhos.items())
                + f" (holds if every one is at least {SHAPE_RHO:+.2f}); the extreme driver changes "
                f"{len(shifts)} times{': ' + ', '.join(shifts) if shifts else ''} (the paper: {PAPER_SHIFTS})"
                + (f"; not measured: {', '.join(missing)}" if missing else ""))
    out = [Claim(section, statement, all(r >= SHAPE_RHO for r in rhos.values()), evidence)]
    for metric, higher, text in DIRECTIONS:
        out.append(_direction(low, high, runs, drivers, metric, higher, section, text))
    return out


def _direction(low: dict, high: dict, runs: Runs, drivers: list[str], metric: str, higher: bool, section: str,
               statement: str) -> Claim:
    both = [d for d in drivers if _mean(low[d], metric) is not None and _mean(high[d], metric) is not None]
    if not both:
        return Claim(section, statement, None, f"{LABEL[metric]} was not measured at both densities")
    a = total(low[d][metric]["mean"] for d in both) / len(both)
    b = total(high[d][metric]["mean"] for d in both) / len(both)
    better = (lambda h, lo: h > lo) if higher else (lambda h, lo: h < lo)
    # The paper says these "generally" happen: of the drivers, not of their mean, which a driver's hundreds of
    # lane changes would decide alone (counts differ across drivers by orders of magnitude).
    shifted = sum(better(high[d][metric]["mean"], low[d][metric]["mean"]) for d in both)
    # Per seed, the mean over the drivers at each density: a paired sample of densities.
    per_seed = runs.driver_means("paper", "low", "high", both, metric)
    paired = sign_test(per_seed, better, "low density")
    apart = runs.separated_means(per_seed)
    return Claim(section, statement, 2 * shifted > len(both),
                 f"{shifted} of {len(both)} drivers (holds if more than half); mean over drivers: low {a:.3g}, "
                 f"high {b:.3g}", apart, paired)


def _collisions(total: int | None) -> Claim:
    statement = "No driver causes a collision: the skill keeps every driver safe whatever its reward"
    if total is None:
        return Claim("3.2", statement, None, "no runs")
    return Claim("3.2", statement, total == 0, f"{total} collisions over all runs")


def _road_rage(study: dict, runs: Runs, section: str) -> Claim:
    statement = "The road-rage driver performs at least ten times the cutoffs of the reckless teenager (modified skill)"
    density, table = next(iter(study.items()), ("low", {}))
    rage, reckless = _mean(table.get("road-rage"), "cutoffs"), _mean(table.get("reckless"), "cutoffs")
    if rage is None or reckless is None:
        return Claim(section, statement, None, "the section 3.5 runs were not made")
    ratio = rage / reckless if reckless else float("inf") if rage else 0.0
    pairs = runs.pairs("road-rage", density, "road-rage", "cutoffs", "reckless", "cutoffs")
    interval = bootstrap_ratio([a for a, _ in pairs.values()], [b for _, b in pairs.values()])
    shown = f" (bootstrap 95% {interval[0]:.3g}-{interval[1]:.3g})" if interval else ""
    return Claim(section, statement, ratio >= 10,
                 f"cutoffs: road rage {_fmt(table['road-rage'], 'cutoffs')}, reckless {_fmt(table['reckless'], 'cutoffs')}; "
                 f"ratio {ratio:.3g}{shown}",
                 separated(table["road-rage"]["cutoffs"], table["reckless"]["cutoffs"]),
                 sign_test(pairs, lambda a, b: a > b, "reckless"),
                 {"ratio": _number(ratio), "interval": [_number(v) for v in interval] if interval else None})


def _number(value: float) -> float | str:
    """A float as strict JSON holds it: an infinite ratio (no cutoff by the reckless teenager) as "inf"."""
    return value if math.isfinite(value) else str(value)
