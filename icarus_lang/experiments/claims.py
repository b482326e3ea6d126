"""The paper's qualitative findings, checked against an experiment's summary.

Each claim is stated as the paper makes it and evaluated on the means
across runs; where a driver it needs was not run, it is "not measured".
The claims themselves are never changed to fit the results.
"""

from __future__ import annotations

from dataclasses import dataclass

PROFILE = ("speed_deviation", "following_distance", "lane_changes", "speed_changes", "cutoffs")
LABEL = {"speed_deviation": "deviation from target speed", "following_distance": "following distance",
         "lane_changes": "lane changes", "speed_changes": "speed changes", "cutoffs": "cutoffs"}


@dataclass(frozen=True)
class Claim:
    section: str
    statement: str
    holds: bool | None  # None: not measured
    evidence: str


def _mean(cell: dict | None, metric: str) -> float | None:
    if not cell or metric not in cell:
        return None
    return cell[metric]["mean"]


def _fmt(cell: dict, metric: str) -> str:
    c = cell[metric]
    ci = f" ± {c['ci95']:.3g}" if c.get("ci95") is not None else ""
    return f"{c['mean']:.3g}{ci}"


def _extreme(table: dict, metric: str, driver: str, highest: bool, section: str, statement: str) -> Claim:
    present = {d: cells for d, cells in table.items() if _mean(cells, metric) is not None}
    if driver not in present or len(present) < 2:
        return Claim(section, statement, None, f"{driver} or the other drivers were not run")
    ranked = sorted(present, key=lambda d: present[d][metric]["mean"], reverse=highest)
    best = present[ranked[0]][metric]["mean"]
    # A tie at the extreme holds (nobody has fewer), whichever order the drivers were listed in.
    holds = present[driver][metric]["mean"] == best
    tied = [d for d in ranked if d != driver and present[d][metric]["mean"] == best]
    shown = ", ".join(f"{d} {_fmt(present[d], metric)}" for d in ranked)
    note = f" (tied with {', '.join(tied)})" if holds and tied else ""
    return Claim(section, statement, holds, f"{'highest' if highest else 'lowest'} first: {shown}{note}")


def spearman(a: list[float], b: list[float]) -> float:
    """Spearman's rank correlation, ties given their average rank."""
    def ranks(values):
        order = sorted(range(len(values)), key=values.__getitem__)
        out = [0.0] * len(values)
        i = 0
        while i < len(order):
            j = i
            while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
                j += 1
            for k in range(i, j + 1):
                out[order[k]] = (i + j) / 2 + 1
            i = j + 1
        return out
    ra, rb = ranks(a), ranks(b)
    n = len(a)
    ma, mb = sum(ra) / n, sum(rb) / n
    cov = sum((x - ma) * (y - mb) for x, y in zip(ra, rb))
    va = sum((x - ma) ** 2 for x in ra) ** 0.5
    vb = sum((y - mb) ** 2 for y in rb) ** 0.5
    return cov / (va * vb) if va and vb else 0.0


def evaluate(summary: dict, total_collisions: int | None = None) -> list[Claim]:
    paper = summary.get("paper", {})
    low, high = paper.get("low", {}), paper.get("high", {})
    s32, s33, s34, s35 = "3.2", "3.3", "3.4", "3.5"
    claims = [
        _extreme(low, "speed_deviation", "airport", False, s32, "The airport driver has the lowest deviation from target speed"),
        _extreme(low, "speed_deviation", "safe", True, s32, "The safe driver has the highest deviation from target speed"),
        _extreme(low, "following_distance", "safe", True, s32, "The safe driver has the longest following distance"),
        _extreme(low, "following_distance", "goldfish", False, s32, "The goldfish driver has the shortest following distance"),
        _extreme(low, "lane_changes", "airport", True, s32, "The airport driver makes the most lane changes"),
        _extreme(low, "lane_changes", "goldfish", False, s32, "The goldfish driver makes the fewest lane changes"),
        _extreme(low, "cutoffs", "goldfish", False, s32, "The goldfish driver performs the fewest cutoffs"),
        _extreme(low, "cutoffs", "reckless", True, s32, "The reckless teenager performs the most cutoffs"),
        _lanes(low.get("crowd-lover"), "lane_center", s33,
               "The crowd lover evolves a slight preference for the middle lane", strong=False),
        _lanes(low.get("crowd-hater"), "lane_right", s33,
               "The crowd hater evolves a strong preference for the right lane", strong=True),
        *_densities(low, high, s34),
        _collisions(total_collisions),
        _road_rage(summary.get("road-rage", {}), s35),
    ]
    return claims


def _lanes(cell: dict | None, lane: str, section: str, statement: str, strong: bool) -> Claim:
    if not cell or lane not in cell:
        return Claim(section, statement, None, "the driver was not run")
    shares = {name: cell[name]["mean"] for name in ("lane_left", "lane_center", "lane_right")}
    favourite = max(shares, key=shares.get)
    holds = favourite == lane and (shares[lane] >= 0.5 if strong else True)
    rule = "its most used lane, with at least half the time" if strong else "its most used lane"
    shown = ", ".join(f"{k[5:]} {v:.2f}" for k, v in shares.items())
    return Claim(section, statement, holds, f"time per lane: {shown} (holds if {lane[5:]} is {rule})")


def _densities(low: dict, high: dict, section: str) -> list[Claim]:
    drivers = [d for d in low if d in high]
    statement = "The behaviour profiles keep their shape from low to high density (driver orderings preserved)"
    if len(drivers) < 3:
        return [Claim(section, statement, None, "fewer than three drivers were run at both densities")]
    rhos = {m: spearman([low[d][m]["mean"] for d in drivers], [high[d][m]["mean"] for d in drivers])
            for m in PROFILE if all(m in low[d] and m in high[d] for d in drivers)}
    mean_rho = sum(rhos.values()) / len(rhos)
    out = [Claim(section, statement, mean_rho >= 0.7,
                 f"Spearman rank agreement of the {len(drivers)} drivers, low vs high: "
                 + ", ".join(f"{LABEL[m]} {r:+.2f}" for m, r in rhos.items())
                 + f"; mean {mean_rho:+.2f} (holds if at least +0.70)")]
    for metric, higher, statement in (
            ("speed_deviation", True, "At high density it is harder to keep the target speed"),
            ("following_distance", False, "At high density following distances shrink"),
            ("lane_changes", False, "At high density there are fewer lane changes"),
            ("speed_changes", True, "At high density there are more speed changes")):
        a = sum(low[d][metric]["mean"] for d in drivers) / len(drivers)
        b = sum(high[d][metric]["mean"] for d in drivers) / len(drivers)
        out.append(Claim(section, statement, (b > a) if higher else (b < a),
                         f"mean over drivers: low {a:.3g}, high {b:.3g}"))
    return out


def _collisions(total: int | None) -> Claim:
    statement = "No driver causes a collision: the skill keeps every driver safe whatever its reward"
    if total is None:
        return Claim("3.2", statement, None, "no runs")
    return Claim("3.2", statement, total == 0, f"{total} collisions over all runs")


def _road_rage(study: dict, section: str) -> Claim:
    statement = "The road-rage driver performs at least ten times the cutoffs of the reckless teenager (modified skill)"
    table = next(iter(study.values()), {})
    rage, reckless = _mean(table.get("road-rage"), "cutoffs"), _mean(table.get("reckless"), "cutoffs")
    if rage is None or reckless is None:
        return Claim(section, statement, None, "the section 3.5 runs were not made")
    ratio = rage / reckless if reckless else float("inf") if rage else 0.0
    return Claim(section, statement, ratio >= 10,
                 f"cutoffs: road rage {_fmt(table['road-rage'], 'cutoffs')}, reckless {_fmt(table['reckless'], 'cutoffs')}; "
                 f"ratio {ratio:.3g}")
