"""The experiment report's sections as rich tables, for the CLI to print (nothing here prints)."""

from __future__ import annotations

import statistics

from rich.table import Table
from rich.text import Text

from .policies import cell, tied
from .reliability import METRICS
from .report import Report, paired_text


def _g(value) -> str:
    return "-" if value is None else f"{value:.3g}"


def median_cv(drivers: dict, metric: str) -> float | None:
    """The median over drivers of a metric's coefficient of variation across runs (drivers without one left out)."""
    found = [cells[metric]["cv"] for cells in drivers.values() if cells[metric].get("cv") is not None]
    return statistics.median(found) if found else None


def claims_table(report: Report) -> Table:
    table = Table(title="the paper's claims", title_justify="default")
    for column in ("§", "claim", "result", "evidence", "intervals apart", "paired by seed"):
        table.add_column(column, style="dim" if column in ("evidence", "paired by seed") else None)
    for c in report.claims:
        verdict = Text("not measured", style="dim") if c.holds is None else \
            Text("holds", style="bold green") if c.holds else Text("does not hold", style="bold red")
        apart = "-" if c.separated is None else "yes" if c.separated else "no"
        table.add_row(c.section, c.statement, verdict, c.evidence, apart, paired_text(c))
    return table


def quality_table(report: Report) -> Table:
    """Trained against fixed policies: mean reward per cycle over the window, wins paired by seed."""
    return fixed_policy_table(report.quality, "policy quality: the trained policy's own reward per cycle over the "
                              "window, against fixed policies on the same seeds",
                              {"study": "study", "density": "density", "driver": "driver"})


def fixed_policy_table(rows: list[dict], title: str, leading: dict[str, str]) -> Table:
    """Rows of ``policies.quality``: the trained mean (min/median/max), each fixed policy's cell, the wins;
    ``leading`` names the columns before them (column title: the row's key)."""
    table = Table(title=title, title_justify="default")
    names = sorted({p for r in rows for p in r["fixed"]})
    for column in (*leading, "trained mean (min/median/max)", *names, "beats all"):
        table.add_column(column, justify="left" if column in leading else "right")
    for r in rows:
        t = r["trained"]
        cells = [cell(r, p) + ")" if p in r["fixed"] else "-" for p in names]
        beats = "-" if r["beats_all"] is None else f"{r['beats_all']}/{r['seeds']}{tied(r)}"
        table.add_row(*(r[key] for key in leading.values()),
                      f"{t['mean']:.3g} ({t['min']:.3g}/{t['median']:.3g}/{t['max']:.3g})", *cells, beats)
    return table


def reliability_tables(report: Report) -> list[Table]:
    """Identification with its confusion matrices, and the between/within variance ratio per metric."""
    section = report.reliability
    found = section.get("identification", {})
    if not found:
        return []
    out = []
    for density, ident in found.items():
        names = list(ident["confusion"])
        seeds = section.get("alike", {}).get(density)
        table = Table(title=f"driver identified from one run at {density} density: {ident['accuracy']:.0%} "
                            f"({ident['hits']}/{ident['runs']}, chance {ident['chance']:.0%}); rows: true, "
                            "columns: guessed", title_justify="default", caption_justify="default",
                      caption=f"every driver's run behaved identically at seed{'s' * (len(seeds) > 1)} "
                              f"{', '.join(map(str, seeds))}: no reward table changed what the skill did there"
                              if seeds else None)
        table.add_column("driver")
        for name in names:
            table.add_column(name, justify="right")
        for truth in names:
            table.add_row(truth, *(str(ident["confusion"][truth][g]) for g in names))
        out.append(table)
    ratio = Table(title="per metric: between-driver over within-driver variance (ANOVA F; near 1: the seed "
                        "decides as much as the reward), and the drivers' median CV across runs", title_justify="default")
    ratio.add_column("density")
    ratio.add_column("statistic")
    for metric in METRICS:
        ratio.add_column(metric.replace("_", " "), justify="right")
    for density, cells in section["variance_ratio"].items():
        ratio.add_row(density, "F", *(_g(cells[m]["f"]) for m in METRICS))
        ratio.add_row(density, "median CV", *(_g(median_cv(section["spread"][density], m)) for m in METRICS))
    out.append(ratio)
    return out
