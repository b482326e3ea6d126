"""Seed variance: how much of the spread across runs of one reward table is the world's, how much the learner's?

Each run of the experiments uses one seed for the world's traffic and that seed + 7919
(``icarus_lang/agent.py``, EXPLORATION_SEED) for the learner's exploration. This benchmark crosses
W world seeds with E exploration seeds per driver and density (the paper's protocol by default:
32,000 cycles, metrics over the last 20,000) and splits each metric's variance across the W x E
runs by a two-way ANOVA without replication: the share of the total sum of squares explained by
the world seed, by the exploration seed, and the residual (their interaction and everything else).
Counts (lane changes, cutoffs) are analysed as log1p, as the reliability section reads them. The
road-rage driver drives section 3.5's modified skill (plans/drive-flexible.icarus), the others the
paper's (plans/drive.icarus).

Per run it also counts the real choices the learner met (a choice point with two or more options
applicable; the diagnostics' ``met``) over the whole run and in the window, and how often a lane
change was one of them, so that traffic seeds offering no choice show.

Run:  python benchmarks/seed_variance.py [--drivers airport,crowd-lover] [--densities low,high]
          [--world-seed 1000] [--worlds 4] [--explore-seed 1000] [--explorations 4]
          [--cycles 32000] [--window 20000] [--config learner.toml] [--workers 2]
          [--out results/seed-variance]
Exploration seed e seeds the learner's stream with e + 7919, so the cell (w, e) with w == e is
the experiment's run at seed w. Each run is saved under --out as JSON (reused on a rerun with the
same --out); ``--json FILE`` writes the table's numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from run_options import listed  # noqa: E402

DRIVERS = ("airport", "safe", "goldfish", "reckless", "crowd-lover", "crowd-hater", "road-rage")
PLANS = {"road-rage": "plans/drive-flexible.icarus"}  # section 3.5's modified skill; the others drive plans/drive.icarus
METRICS = ("lane_changes", "cutoffs", "speed_deviation", "window_reward")
LOGGED = {"lane_changes", "cutoffs"}  # counts: their variance is read on log1p, as reliability.py does
LANE_CHANGES = ("move-left", "move-right")


def run(driver: str, density: str, world_seed: int, explore_seed: int, cycles: int, window: int,
        config: str) -> dict:
    """Train one driver with the world seeded by ``world_seed`` and exploration by ``explore_seed`` + 7919."""
    import random

    from icarus_lang.agent import EXPLORATION_SEED
    from icarus_lang.experiments.policies import window_reward
    from icarus_lang.experiments.runner import feature_means
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.run import parse_density
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward
    from icarus_lang.settings import load_settings

    settings = load_settings(ROOT / config if config else None)
    reward = load_reward(ROOT / "rewards" / f"{driver}.toml", FEATURES)
    training = Training(ROOT / PLANS.get(driver, "plans/drive.icarus"), reward=reward, seed=world_seed, cycles=cycles,
                        window=window, freeway=settings.freeway_at(parse_density(density)),
                        learner=settings.learner)
    # The learner's stream only: nothing has drawn from it yet when the Training is built.
    training.learner.random = random.Random(explore_seed + EXPLORATION_SEED)
    means = feature_means(training.step, cycles, window)
    metrics = training.drive.metrics.summary()
    choices: dict[str, dict[str, int]] = {}
    for row in training.report().choices:
        entry = choices.setdefault(row.period, {"met": 0, "lane_change_applicable": 0})
        # ``met`` repeats on each option's row of a point: count it once per point.
        entry.setdefault("points", {})[row.choice_point] = row.met
        if row.option.rsplit(":", 1)[-1] in LANE_CHANGES:
            entry["lane_change_applicable"] += row.applicable
    for entry in choices.values():
        entry["met"] = sum(entry.pop("points").values())
    return {"driver": driver, "density": density, "world": world_seed, "explore": explore_seed,
            "lane_changes": metrics["lane_changes"], "cutoffs": metrics["cutoffs"],
            "speed_deviation": metrics["speed_deviation"], "window_reward": window_reward(reward.weights, means),
            "collisions": metrics["collisions"], "choices": choices, "metrics": metrics}


def _run_saved(args: tuple) -> dict:
    path, job = args
    if path.exists():
        return json.loads(path.read_text())
    result = run(*job)
    from icarus_lang.models import write_atomically

    write_atomically(path, json.dumps(result))
    return result


def anova_shares(grid: list[list[float]]) -> dict[str, float]:
    """Two-way ANOVA without replication on a W x E grid: the shares of the total sum of squares
    explained by the rows (world seeds), the columns (exploration seeds) and the residual; with the
    F tests' p-values (scipy.stats.f) for rows and columns."""
    from scipy import stats

    w, e = len(grid), len(grid[0])
    grand = statistics.fmean(v for row in grid for v in row)
    rows = [statistics.fmean(row) for row in grid]
    cols = [statistics.fmean(grid[i][j] for i in range(w)) for j in range(e)]
    total = sum((v - grand) ** 2 for row in grid for v in row)
    ss_rows = e * sum((m - grand) ** 2 for m in rows)
    ss_cols = w * sum((m - grand) ** 2 for m in cols)
    ss_res = max(total - ss_rows - ss_cols, 0.0)
    if total == 0:
        return {"world": math.nan, "explore": math.nan, "residual": math.nan, "p_world": math.nan,
                "p_explore": math.nan, "total_sd": 0.0}
    df_res = (w - 1) * (e - 1)
    ms_res = ss_res / df_res if df_res else math.nan

    def p(ss: float, df: int) -> float:
        if not ms_res or math.isnan(ms_res):
            return 0.0 if ss > 0 else math.nan
        return float(stats.f.sf((ss / df) / ms_res, df, df_res))

    return {"world": ss_rows / total, "explore": ss_cols / total, "residual": ss_res / total,
            "p_world": p(ss_rows, w - 1), "p_explore": p(ss_cols, e - 1),
            "total_sd": math.sqrt(total / (w * e - 1))}


def decompose(results: list[dict], worlds: list[int], explores: list[int]) -> list[dict]:
    """Per driver, density and metric: the ANOVA shares and the raw spread (min/median/max)."""
    cells = {(r["driver"], r["density"], r["world"], r["explore"]): r for r in results}
    rows = []
    for driver, density in dict.fromkeys((r["driver"], r["density"]) for r in results):
        for metric in METRICS:
            raw = [[cells[driver, density, w, e][metric] for e in explores] for w in worlds]
            grid = [[math.log1p(v) if metric in LOGGED else v for v in row] for row in raw]
            flat = [v for row in raw for v in row]
            rows.append({"driver": driver, "density": density, "metric": metric, **anova_shares(grid),
                         "min": min(flat), "median": statistics.median(flat), "max": max(flat)})
    return rows


def choice_table(results: list[dict], worlds: list[int], explores: list[int]) -> list[dict]:
    """Per density and world seed: the real choices met in the window and the lane changes among the
    options applicable there, median over drivers and exploration seeds (and the minimum)."""
    out = []
    for density in dict.fromkeys(r["density"] for r in results):
        for w in worlds:
            runs = [r for r in results if r["density"] == density and r["world"] == w]
            met = [r["choices"].get("window", {}).get("met", 0) for r in runs]
            lanes = [r["choices"].get("window", {}).get("lane_change_applicable", 0) for r in runs]
            train_lanes = [r["choices"].get("training", {}).get("lane_change_applicable", 0) for r in runs]
            out.append({"density": density, "world": w, "met_median": statistics.median(met), "met_min": min(met),
                        "lane_options_median": statistics.median(lanes), "lane_options_min": min(lanes),
                        "lane_options_training_median": statistics.median(train_lanes)})
    return out


def _format(value: float) -> str:
    return "-" if isinstance(value, float) and math.isnan(value) else f"{value:.3g}"


def render(rows: list[dict], choices: list[dict]) -> str:
    lines = ["density  driver        metric           world  explore  residual  p(world) p(explore)  min/median/max"]
    for r in rows:
        lines.append(f"{r['density']:<8} {r['driver']:<13} {r['metric']:<16} {_format(r['world']):>5}  "
                     f"{_format(r['explore']):>7}  {_format(r['residual']):>8}  {_format(r['p_world']):>8} "
                     f"{_format(r['p_explore']):>10}  {_format(r['min'])}/{_format(r['median'])}/{_format(r['max'])}")
    summary: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        summary.setdefault((r["density"], r["metric"]), []).append(r)
    lines += ["", "median share over drivers (where the metric varied):",
              "density  metric           world  explore  residual"]
    for (density, metric), group in summary.items():
        varied = [g for g in group if not math.isnan(g["world"])]
        if varied:
            med = {k: statistics.median(g[k] for g in varied) for k in ("world", "explore", "residual")}
            lines.append(f"{density:<8} {metric:<16} {med['world']:>5.2f}  {med['explore']:>7.2f}  "
                         f"{med['residual']:>8.2f}")
    lines += ["", "real choices met in the window per world seed (median / min over drivers and exploration seeds),",
              "and how many lane-change options applied at them (move-left and move-right counted apart; window, and the whole run's median):"]
    for c in choices:
        lines.append(f"{c['density']:<5} world {c['world']}: choices {c['met_median']:.0f} / {c['met_min']}, "
                     f"lane-change options applicable {c['lane_options_median']:.0f} / {c['lane_options_min']} "
                     f"(run {c['lane_options_training_median']:.0f})")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drivers", default=",".join(DRIVERS))
    parser.add_argument("--densities", default="low")
    parser.add_argument("--world-seed", type=int, default=1000, help="the first world seed")
    parser.add_argument("--worlds", type=int, default=4)
    parser.add_argument("--explore-seed", type=int, default=1000, help="the first exploration seed (+ 7919)")
    parser.add_argument("--explorations", type=int, default=4)
    parser.add_argument("--cycles", type=int, default=32_000)
    parser.add_argument("--window", type=int, default=20_000)
    parser.add_argument("--config", default="", help="TOML file with [learner] and [freeway] settings")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="results/seed-variance", help="folder for the runs")
    parser.add_argument("--json", default="", help="also write the decomposition here")
    args = parser.parse_args()
    drivers = listed(args.drivers)
    densities = listed(args.densities)
    worlds = list(range(args.world_seed, args.world_seed + args.worlds))
    explores = list(range(args.explore_seed, args.explore_seed + args.explorations))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tag = Path(args.config).stem if args.config else "default"
    jobs = [(out / f"{tag}-{density}-{driver}-w{w}-e{e}-c{args.cycles}.json",
             (driver, density, w, e, args.cycles, args.window, args.config))
            for density in densities for driver in drivers for w in worlds for e in explores]
    started = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_run_saved, jobs))
    rows, choices = decompose(results, worlds, explores), choice_table(results, worlds, explores)
    print(f"{len(results)} runs ({args.cycles:,} cycles, window {args.window:,}), world seeds {worlds[0]}-{worlds[-1]}, "
          f"exploration seeds {explores[0]}-{explores[-1]} (+7919), {time.perf_counter() - started:.0f} s; "
          f"collisions {sum(r['collisions'] for r in results)}")
    print(render(rows, choices))
    if args.json:
        from icarus_lang.models import write_atomically

        write_atomically(Path(args.json), json.dumps({"decomposition": rows, "choices": choices}, indent=1))


if __name__ == "__main__":
    main()
