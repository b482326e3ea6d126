"""An experiment in any world (``any_world_report.py``) as rich tables, for the CLI to print."""

from __future__ import annotations

from rich.console import Group
from rich.table import Table
from rich.text import Text

from .any_world_report import WorldReport
from .tables import fixed_policy_table


def _g(value) -> str:
    # Whole numbers from 1,000 on, floats too (a median of two counts): 1,000 and -2,001, not 1e+03 and -2e+03.
    if isinstance(value, int) or (isinstance(value, float) and 1000 <= abs(value) < 1e15):
        return f"{value:,.0f}"
    return "-" if value is None else f"{value:.3g}"


def _range(found: dict) -> str:
    """median (min-max), as the freeway's summary shows a spread over runs."""
    if not found.get("n"):
        return "-"
    if found["min"] == found["max"]:
        return _g(found["median"])
    return f"{_g(found['median'])} ({_g(found['min'])} to {_g(found['max'])})"


def reward_table(report: WorldReport, window: int) -> Table:
    table = Table(title=f"reward per cycle over the last {window:,} cycles, and per episode, over runs",
                  title_justify="default")
    for column in ("reward table", "runs", "reward: min", "median", "max", "return per episode: median (min to max)"):
        table.add_column(column, justify="left" if column == "reward table" else "right")
    for driver in report.drivers:
        r = report.reward[driver]
        table.add_row(driver, str(r["n"]), _g(r["min"]), _g(r["median"]), _g(r["max"]),
                      _range(report.returns[driver]))
    return table


def behaviour_table(report: WorldReport, window: int) -> Table:
    """Each Tally metric per table (and fixed policy): median (min to max) over runs."""
    columns = [*report.drivers, *report.policies]
    table = Table(title=f"behaviour over the last {window:,} cycles: median (min to max) over runs",
                  title_justify="default")
    table.add_column("metric")
    for name in columns:
        table.add_column(name, justify="right")
    metrics = list(dict.fromkeys(k for d in columns for k in report.behaviour[d]))
    for metric in metrics:
        cells = [_range(report.behaviour[d].get(metric, {})) for d in columns]
        if any(c != "-" for c in cells):  # a world without episodes has no episode:* sums
            table.add_row(metric, *cells)
    return table


def quality_table(report: WorldReport) -> Table:
    return fixed_policy_table(report.quality, "policy quality: each table's own reward per cycle over the window, "
                              "trained against fixed policies on the same seeds", {"reward table": "driver"})


def episode_quality_table(report: WorldReport) -> Table:
    """In an episodic world the return per episode, which tells policies apart where a constant cost per
    step makes every policy's reward per cycle the same (MountainCar's -1 a step)."""
    table = fixed_policy_table(report.episode_quality, "policy quality per episode: each table's own mean return "
                               "per episode ended in the window, trained against fixed policies on the same seeds",
                               {"reward table": "driver"})
    if report.no_episode:  # a run that balanced through the whole window has no return to compare
        table.caption = "left out, with no episode begun and ended in the window: " + ", ".join(
            f"{n} run{'s' * (n > 1)} of {name}" for name, n in report.no_episode.items())
        table.caption_justify = "default"
    return table


def identification_table(report: WorldReport) -> Group | None:
    ident = report.identification
    if ident is None:
        return None
    names = list(ident["confusion"])
    # The title and the caption as lines of their own: a table's own would wrap to its few columns.
    title = Text(f"reward table identified from one run: {ident['accuracy']:.0%} ({ident['hits']}/{ident['runs']}, "
                 f"chance {ident['chance']:.0%}); rows: true, columns: guessed", style="table.title")
    caption = Text("nearest centroid, leave one out, over action shares and feature means", style="table.caption")
    table = Table()
    table.add_column("reward table")
    for name in names:
        table.add_column(name, justify="right")
    for truth in names:
        table.add_row(truth, *(str(ident["confusion"][truth][g]) for g in names))
    return Group(title, table, caption)


def world_tables(report: WorldReport, window: int) -> list[Table | Group]:
    tables = [reward_table(report, window), behaviour_table(report, window)]
    if report.quality:
        tables.append(quality_table(report))
    if report.episode_quality:
        tables.append(episode_quality_table(report))
    elif report.no_episode:  # episodes ended in some runs, but in none of a trained run's
        tables.append(Text("policy quality per episode: not measured, as no trained run began and ended an episode "
                           "in the window", style="table.title"))
    found = identification_table(report)
    return tables + ([found] if found is not None else [])
