"""The diagnostics of a training run as tables: saved beside the model as CSV, checked, summarised, drawn.

``learning/diagnostics.py`` records them; docs/learning.md ("Diagnostics") defines every column.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from dataclasses import astuple, dataclass, fields

MIN_MET = 100  # default warning threshold: a choice point met fewer times has values resting on few samples


@dataclass
class ChoiceRow:
    """One option's counts over one period: ``training`` (the whole run) or ``window`` (its last cycles)."""

    period: str
    first_cycle: int  # the period's cycles, counted as the model counts them (a resumed run goes on)
    last_cycle: int
    choice_point: str  # the plan whose :means holds the choice
    option: str  # OptionSite.key: Plan/index:callee
    met: int  # times the choice point came up with two or more options (same on each of its rows)
    applicable: int  # of those, times this option applied (returned an action)
    greedy: int  # times chosen as the highest valued option
    exploring: int  # times chosen although another option was valued higher (exploration)


@dataclass
class CurveRow:
    """``cycles`` cycles of training ending at ``cycle``."""

    cycle: int
    cycles: int
    mean_reward: float | None  # of the rewards that followed the cycles' actions
    mean_abs_td_error: float | None  # |delta_p|, the primitive action's TD error, over the updates made
    picks: int  # choices made (all choice points)
    exploring: int  # of those, exploring picks


@dataclass
class FlipRow:
    """One evaluation of a choice point's sample against the previous one, ``every`` cycles earlier."""

    cycle: int
    choice_point: str
    compared: int  # situations in the sample at both evaluations
    flipped: int  # of those, situations whose greedy option changed
    window: int  # 1 when both evaluations lie in the final window


TABLES = {"choices": ChoiceRow, "curve": CurveRow, "flips": FlipRow}
_PARSE = {"int": int, "float": float, "str": str, "float | None": float}
_EXPECTED = {int: "an integer", float: "a number", str: "text"}


@dataclass
class Report:
    """The diagnostics of one training run, as saved beside its model (one CSV per table)."""

    choices: list[ChoiceRow]
    curve: list[CurveRow]
    flips: list[FlipRow]

    def to_csv(self) -> dict[str, str]:
        texts = {}
        for name, row_type in TABLES.items():
            out = io.StringIO()
            writer = csv.writer(out, lineterminator="\n")
            writer.writerow([f.name for f in fields(row_type)])
            for row in getattr(self, name):
                writer.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in astuple(row)])
            texts[name] = out.getvalue()
        return texts

    @classmethod
    def from_csv(cls, texts: dict[str, str]) -> Report:
        """The tables back from their CSV texts; ValueError (saying the table, line and column) if malformed."""
        tables = {}
        for name, row_type in TABLES.items():
            reader = csv.reader(io.StringIO(texts[name]))
            columns = [(f.name, _PARSE[f.type]) for f in fields(row_type)]
            header = next(reader, None)
            if header != [c for c, _ in columns]:
                raise ValueError(f"{name}: expected the columns {','.join(c for c, _ in columns)}")
            rows = []
            for line, values in enumerate(reader, start=2):
                if len(values) != len(columns):
                    raise ValueError(f"{name}: line {line}: expected {len(columns)} values, found {len(values)}")
                parsed = []
                for (column, parse), text in zip(columns, values):
                    try:
                        parsed.append(None if text == "" and parse is float else parse(text))
                    except ValueError:
                        raise ValueError(f"{name}: line {line}: {column}: expected {_EXPECTED[parse]}, "
                                         f"found {text[:40]!r}{'...' if len(text) > 40 else ''}") from None
                rows.append(row_type(*parsed))
            tables[name] = rows
        return cls(**tables)

    @property
    def cycles(self) -> int:
        """The model's cycle count when the report was made (from the curve where no choice point has rows)."""
        return max((r.last_cycle for r in self.choices), default=self.curve[-1].cycle if self.curve else 0)


def option_keys(report: Report) -> set[tuple[str, str]]:
    """The (choice point, option) pairs a report counts: which skill's choices they are."""
    return {(r.choice_point, r.option) for r in report.choices if r.period == "training"}


def window_start(report: Report) -> int | None:
    """The cycle at which a report's final window starts, or None if its run never reached it."""
    return min((r.first_cycle for r in report.choices if r.period == "window"), default=None)


def continued(earlier: Report | None, later: Report, window_first: int) -> Report:
    """A resumed run's diagnostics joined to those of the run it continues, which ended where it began.

    ``window_first``: the cycle at which the final window starts, counted as the model counts them.
    The curve is the earlier run's, then the later's. For the same skill's choices, training counts add up
    over both; a window that started before the resumed run adds the earlier run's window counts if that
    run's window started at the same cycle, and only then do its flips keep their place in the window.
    Another skill's diagnostics keep only their curve.
    """
    if earlier is None:
        return later
    same = option_keys(earlier) == option_keys(later)
    joins = same and window_start(earlier) == window_first and window_start(later) == earlier.cycles + 1
    counts = ("met", "applicable", "greedy", "exploring")
    before = {(r.period, r.choice_point, r.option): r for r in earlier.choices} if same else {}
    choices = []
    for row in later.choices:
        base = before.get((row.period, row.choice_point, row.option)) if row.period == "training" or joins else None
        choices.append(row if base is None else ChoiceRow(row.period, base.first_cycle, row.last_cycle,
                                                          row.choice_point, row.option,
                                                          *(getattr(base, c) + getattr(row, c) for c in counts)))
    # Another skill's flips are of its own choice points, even where one of ours has the same name.
    flips = [r if joins else dataclasses.replace(r, window=0) for r in earlier.flips] if same else []
    return Report(choices, earlier.curve + later.curve, flips + later.flips)


def rows_by_point(report: Report, period: str) -> dict[str, list[ChoiceRow]]:
    """The period's rows grouped by choice point, in the order they were recorded."""
    grouped: dict[str, list[ChoiceRow]] = {}
    for row in report.choices:
        if row.period == period:
            grouped.setdefault(row.choice_point, []).append(row)
    return grouped


def flip_rate(report: Report, point: str) -> tuple[float | None, int]:
    """The share of sampled situations whose greedy option changed between consecutive evaluations
    inside the final window, and the number of such evaluations (None, 0 when there were none)."""
    rows = [r for r in report.flips if r.choice_point == point and r.window]
    compared = sum(r.compared for r in rows)
    return (sum(r.flipped for r in rows) / compared if compared else None), len(rows)


def warnings(report: Report, min_met: int = MIN_MET) -> list[str]:
    """Choice points met fewer than ``min_met`` times in training, and options never chosen."""
    found = []
    for point, rows in rows_by_point(report, "training").items():
        met = rows[0].met
        if met == 0:
            found.append(f"choice point {point} never came up with two or more options that applied: the "
                         "learner never chose there, so its options' values (learned whenever one ran) decided nothing")
            continue
        if met < min_met:
            found.append(f"choice point {point} was met {met:,} times in training, fewer than {min_met:,}: "
                         "the values of its options rest on few samples")
        for row in rows:
            if row.greedy + row.exploring == 0:
                why = "it never applied" if row.applicable == 0 else f"it applied {row.applicable:,} times"
                found.append(f"option {row.option} was never chosen in training ({why}): its value is untrained")
    return found


def picture(report: Report, title: str) -> bytes:
    """The diagnostics drawn as a PNG: learning curve, |TD error|, flip rates, choices per option."""
    import matplotlib

    matplotlib.use("Agg")  # no screen; imported here so that commands that draw nothing never load it
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(2, 2, figsize=(13, 8))
    (reward, error), (flips, chosen) = axes
    window = [r for r in report.choices if r.period == "window"]
    cycles = [r.cycle for r in report.curve]
    for ax, column, label in ((reward, "mean_reward", "mean reward per cycle"),
                              (error, "mean_abs_td_error", "mean |TD error| (reward units)")):
        values = [getattr(r, column) for r in report.curve]
        ax.plot(cycles, [float("nan") if v is None else v for v in values], marker=".")
        ax.set_ylabel(label)
    every = report.curve[0].cycles if report.curve else 0
    reward.set_title(f"learning curve: means per {every:,} cycles")
    error.set_title("TD error of the primitive action")
    for point in rows_by_point(report, "training"):
        rows = [r for r in report.flips if r.choice_point == point]
        if rows:
            flips.plot([r.cycle for r in rows], [r.flipped / r.compared if r.compared else float("nan") for r in rows],
                       marker=".", label=point)
    flips.set_ylim(-0.02, 1.02)
    flips.set_ylabel("share of sampled situations\nwhose greedy option changed")
    flips.set_title("flips between evaluations")
    if flips.get_legend_handles_labels()[0]:
        flips.legend(fontsize="small")
    for ax in (reward, error, flips):
        ax.set_xlabel("training cycle")
        ax.xaxis.set_major_formatter(matplotlib.ticker.StrMethodFormatter("{x:,.0f}"))
        if window:
            ax.axvspan(window[0].first_cycle - 1, window[0].last_cycle, color="0.92", zorder=0,
                       label="_final window")
        ax.grid(alpha=0.3)
    rows = report.choices if not window else window
    labels = [r.option for r in rows]
    positions = range(len(rows))
    chosen.barh(positions, [r.greedy for r in rows], color="tab:blue", label="greedy")
    chosen.barh(positions, [r.exploring for r in rows], left=[r.greedy for r in rows], color="tab:orange",
                label="exploring")
    for y, row in zip(positions, rows):
        if row.greedy + row.exploring == 0:
            note = "never met" if row.met == 0 else "never applied" if row.applicable == 0 else "never chosen"
            chosen.text(0, y, f" {note}", va="center", fontsize="small", color="tab:red")
    chosen.set_yticks(list(positions), labels, fontsize="small")
    chosen.invert_yaxis()
    where = f"in the final window (cycles {window[0].first_cycle:,}-{window[0].last_cycle:,})" if window else \
        "in training"
    chosen.set_xlabel(f"times chosen {where}")
    chosen.set_title("choices per option")
    chosen.legend(fontsize="small")
    fig.suptitle(title + ("  (grey: final window)" if window else ""))
    fig.tight_layout()
    out = io.BytesIO()
    # No software tag or creation time, so that the same diagnostics give the same bytes.
    fig.savefig(out, format="png", dpi=100, metadata={"Software": None, "Creation Time": None})
    plt.close(fig)
    return out.getvalue()
