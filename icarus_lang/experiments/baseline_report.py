"""The report of SHARSHA against DQN and PPO: per-learner runs.csv, one table, the learning curves' figure.

Each learner's runs go to ``<out>/<learner>/runs.csv`` in an experiment's
columns (``summary.runs_csv``), so the outside checkers (claims.py,
separability.py) read a flat agent's runs as they read the skill's;
``baselines.csv`` holds every run with the baseline's own measures.
"""

from __future__ import annotations

import csv
import io
import statistics
from collections import defaultdict
from pathlib import Path

from ..models import write_atomically
from .summary import runs_csv

BASELINE_FIELDS = ("learner", "hyperparameters", "density", "driver", "seed", "cycles", "window", "window_reward",
                   "reward_mean", "collisions_training", "collisions_window", "cycles_to_90", "seconds_per_1000")


def label(result: dict) -> str:
    """The learner as the table and the figure name it: sharsha, or dqn/ppo with its hyperparameter set."""
    job = result["job"]
    if job["learner"] == "sharsha":  # with a --config, its settings' file stem
        return f"sharsha-{Path(job['config']).stem}" if job.get("config") else "sharsha"
    return f"{job['learner']}-{job['hyperparameters']}"


def baselines_csv(results: list[dict]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, BASELINE_FIELDS, extrasaction="ignore")
    writer.writeheader()
    for r in results:
        writer.writerow({**r["job"], **{k: r[k] for k in BASELINE_FIELDS if k in r},
                         "seconds_per_1000": round(r["seconds_per_1000"], 3)})
    return out.getvalue()


def _spread(values: list[float], digits: int) -> str:
    """Mean (min to max) of the seeds' values."""
    mean = statistics.fmean(values)
    if len(values) == 1:
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ({min(values):.{digits}f} to {max(values):.{digits}f})"


def table(results: list[dict]) -> str:
    """A markdown table: per density, driver and learner, the means over seeds (min to max)."""
    groups: dict = defaultdict(list)
    for r in results:
        groups[(r["job"]["density"], r["job"]["driver"], label(r))].append(r)
    lines = ["| density | driver | learner | seeds | reward/cycle, final window | collisions, training "
             "| collisions, final window | cycles to 90% | s per 1,000 cycles |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (density, driver, learner), runs in sorted(groups.items(), key=_order):
        lines.append(f"| {density} | {driver} | {learner} | {len(runs)} "
                     f"| {_spread([r['window_reward'] for r in runs], 3)} "
                     f"| {_spread([r['collisions_training'] for r in runs], 0)} "
                     f"| {_spread([r['collisions_window'] for r in runs], 0)} "
                     f"| {_spread([r['cycles_to_90'] for r in runs], 0)} "
                     f"| {_spread([r['seconds_per_1000'] for r in runs], 2)} |")
    return "\n".join(lines) + "\n"


def _order(item):
    from .protocol import PAPER_DRIVERS

    (density, driver, learner), _ = item
    rank = PAPER_DRIVERS.index(driver) if driver in PAPER_DRIVERS else len(PAPER_DRIVERS)
    return density, rank, driver, learner


def figure(results: list[dict], path: Path, density: str) -> None:
    """Reward per cycle of each block of cycles, per learner (mean over seeds, the band their range), one panel
    per driver, at ``density``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    runs = [r for r in results if r["job"]["density"] == density]
    drivers = sorted({r["job"]["driver"] for r in runs}, key=lambda d: _order(((density, d, ""), None)))
    columns = min(3, len(drivers)) or 1
    rows = -(-len(drivers) // columns) or 1
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.2 * rows), squeeze=False)
    for ax, driver in zip(axes.flat, drivers):
        by_learner: dict = defaultdict(list)
        for r in runs:
            if r["job"]["driver"] == driver:
                by_learner[label(r)].append(r)
        for learner in sorted(by_learner):
            group = by_learner[learner]
            length = min(len(r["curve"]) for r in group)
            curves = np.array([r["curve"][:length] for r in group])
            x = (np.arange(length) + 1) * group[0]["block"] / 1000
            ax.plot(x, curves.mean(axis=0), label=f"{learner} ({len(group)})")
            if len(group) > 1:
                ax.fill_between(x, curves.min(axis=0), curves.max(axis=0), alpha=0.2)
        ax.set_title(driver)
        ax.set_xlabel("thousand cycles")
        ax.set_ylabel("reward per cycle")
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(drivers):]:
        ax.set_visible(False)
    fig.suptitle(f"SHARSHA with the skill against flat DQN and PPO, {density} density")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    write_atomically(path, buffer.getvalue())


def write_report(results: list[dict], out: Path) -> list[Path]:
    """Every file of the report into ``out``; the paths written."""
    written = []
    by_learner: dict = defaultdict(list)
    for r in results:
        by_learner[label(r)].append(r)
    for learner, runs in sorted(by_learner.items()):
        path = out / learner / "runs.csv"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomically(path, runs_csv(runs))
        written.append(path)
    for name, text in (("baselines.csv", baselines_csv(results)), ("table.md", table(results))):
        write_atomically(out / name, text)
        written.append(out / name)
    for density in sorted({r["job"]["density"] for r in results}):
        path = out / f"curves-{density}.png"
        figure(results, path, density)
        written.append(path)
    return written
