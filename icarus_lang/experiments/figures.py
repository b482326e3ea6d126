"""The paper's figures from an experiment's summary, as PNG files (matplotlib, no screen needed).

Figure 3: the behaviour profile at low density, each metric as a multiple of the safe driver's.
Figure 4: lane occupancy of the crowd lover and the crowd hater.
Figure 5: low against high density, as multiples of the safe driver at low density.
Figure 6: road rage against the reckless teenager on the modified skill.

Where the safe driver's mean is 0 (it may never change lanes), a metric is shown
as a multiple of the mean over the drivers instead, and labelled so. Error bars
are the 95% intervals across runs, scaled like the means; a lane share's stays
inside [0, 1].
"""

from __future__ import annotations

from pathlib import Path

from ..sequential import total
from .claims import LABEL, PROFILE

UNIT = {"speed_deviation": "mph", "following_distance": "ft", "lane_changes": "count per window",
        "speed_changes": "count per window", "cutoffs": "count per window"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.stem}.tmp.png")  # written whole, then moved into place
    # No software tag or creation time, so that the same results give the same bytes.
    fig.savefig(temporary, dpi=110, bbox_inches="tight", metadata={"Software": None, "Creation Time": None})
    temporary.replace(path)
    return path


def _unit(low: dict, metric: str) -> tuple[float | None, bool]:
    """The safe driver's mean of ``metric`` at low density, or, where that is 0, the drivers' mean
    (True): a multiple of 0 would leave the panel empty."""
    safe = low.get("safe", {}).get(metric, {}).get("mean")
    if safe:
        return safe, False
    means = [t[metric]["mean"] for t in low.values() if t.get(metric, {}).get("mean") is not None]
    mean = total(means) / len(means) if means else 0.0
    return (mean or None), True


def _ratio(table: dict, driver: str, metric: str, unit: float | None) -> float:
    value = table.get(driver, {}).get(metric, {}).get("mean")
    if value is None or not unit:
        return float("nan")
    return value / unit


def _error(table: dict, driver: str, metric: str, unit: float | None) -> tuple[float, float]:
    """The 95% interval below and above the mean as multiples of ``unit`` (0 where there is none); every
    metric drawn is at least 0, so the interval below stops there."""
    cell = table.get(driver, {}).get(metric, {})
    ci, mean = cell.get("ci95"), cell.get("mean")
    if ci is None or mean is None or not unit:
        return 0.0, 0.0
    return min(ci, max(mean, 0.0)) / abs(unit), ci / abs(unit)


def _errors(table: dict, cells: list[tuple[str, str]], unit) -> list[list[float]]:
    """matplotlib's asymmetric yerr, [below..., above...], for (driver, metric) cells; ``unit`` per cell."""
    pairs = [_error(table, d, m, unit(d, m)) for d, m in cells]
    return [[lo for lo, _ in pairs], [hi for _, hi in pairs]]


def _label(metric: str, of_mean: bool, newline: bool) -> str:
    label = LABEL[metric].replace(" ", "\n", 1) if newline else LABEL[metric]
    unit = f"\n({UNIT[metric]})" if newline else f" ({UNIT[metric]})"
    return label + unit + ("\n(× drivers' mean)" if of_mean else "")


def profile(summary: dict, out: Path) -> Path | None:
    plt = _pyplot()
    low = summary.get("paper", {}).get("low")
    if not low or "safe" not in low:
        return None
    drivers, units = list(low), {m: _unit(low, m) for m in PROFILE}
    fig, ax = plt.subplots(figsize=(10, 4), layout="constrained")
    width = 0.8 / len(drivers)
    for i, driver in enumerate(drivers):
        ax.bar([m + i * width for m in range(len(PROFILE))], [_ratio(low, driver, m, units[m][0]) for m in PROFILE],
               width, label=driver, yerr=_errors(low, [(driver, m) for m in PROFILE], lambda d, m: units[m][0]), capsize=2,
               error_kw={"linewidth": 0.8})
    ax.axhline(1.0, color="grey", linewidth=0.8)
    ax.set_xticks([m + 0.4 - width / 2 for m in range(len(PROFILE))],
                  [_label(m, units[m][1], newline=True) for m in PROFILE])
    ax.set_ylabel("multiple of the safe driver's mean (ratio)")
    ax.set_title("Figure 3: learned behaviour at low density (error bars: 95% intervals across runs)")
    fig.legend(fontsize=8, loc="outside right upper")
    path = _save(fig, out / "figure3-profile.png")
    plt.close(fig)
    return path


def lanes(summary: dict, out: Path) -> Path | None:
    plt = _pyplot()
    low = summary.get("paper", {}).get("low", {})
    drivers = [d for d in ("crowd-lover", "crowd-hater") if d in low]
    if not drivers:
        return None
    fig, ax = plt.subplots(figsize=(6, 4))
    names = ("lane_left", "lane_center", "lane_right")
    for i, driver in enumerate(drivers):
        means = [low[driver][n]["mean"] for n in names]
        ends = [_ends(low[driver][n]) for n in names]
        below, above = [m - lo for m, (lo, _) in zip(means, ends)], [hi - m for m, (_, hi) in zip(means, ends)]
        ax.bar([k + i * 0.4 for k in range(3)], means, 0.4, label=driver, yerr=[below, above], capsize=3)
    ax.set_xticks([k + 0.2 for k in range(3)], ["left", "center", "right"])
    ax.set_xlabel("lane")
    ax.set_ylabel("fraction of the window's cycles")
    ax.set_ylim(0, 1.05)
    ax.set_title("Figure 4: lane preferences at low density")
    ax.legend()
    path = _save(fig, out / "figure4-lanes.png")
    plt.close(fig)
    return path


def _ends(cell: dict) -> tuple[float, float]:
    """A lane share's 95% interval, inside [0, 1]; the mean itself where there is no interval."""
    mean = cell["mean"]
    lo, hi = cell.get("lo"), cell.get("hi")
    if lo is None or hi is None:
        half = cell.get("ci95") or 0.0
        lo, hi = mean - half, mean + half
    return max(lo, 0.0), min(hi, 1.0)


def densities(summary: dict, out: Path) -> Path | None:
    plt = _pyplot()
    paper = summary.get("paper", {})
    low, high = paper.get("low"), paper.get("high")
    if not low or not high or "safe" not in low:
        return None
    fig, axes = plt.subplots(1, len(PROFILE), figsize=(14, 3.6), sharey=False, layout="constrained")
    drivers = [d for d in low if d in high]
    for ax, metric in zip(axes, PROFILE):
        unit, of_mean = _unit(low, metric)
        for table, style, name in ((low, "o-", "low"), (high, "s--", "high")):
            ax.errorbar(drivers, [_ratio(table, d, metric, unit) for d in drivers], fmt=style, label=name,
                        yerr=_errors(table, [(d, metric) for d in drivers], lambda d, m: unit), capsize=2,
                        linewidth=1)
        ax.set_title(_label(metric, of_mean, newline=False), fontsize=9)
        ax.set_ylabel("× drivers' mean at low density" if of_mean else "× safe driver at low density", fontsize=8)
        ax.tick_params(axis="x", labelrotation=60, labelsize=7)
    fig.legend(*axes[0].get_legend_handles_labels(), fontsize=8, title="density", title_fontsize=8,
               loc="outside right upper")
    fig.suptitle("Figure 5: behaviour in low and high density traffic (error bars: 95% intervals across runs)")
    path = _save(fig, out / "figure5-densities.png")
    plt.close(fig)
    return path


def _mean_or_nan(table: dict, driver: str, metric: str) -> float:
    value = table.get(driver, {}).get(metric, {}).get("mean")
    return float("nan") if value is None else value


def road_rage(summary: dict, out: Path) -> Path | None:
    plt = _pyplot()
    density, table = next(iter(summary.get("road-rage", {}).items()), ("", {}))
    if "road-rage" not in table or "reckless" not in table:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(7.5, 3.8), layout="constrained")
    drivers = ["reckless", "road-rage"]
    for ax, metric in zip(axes, ("cutoffs", "following_distance")):
        ax.bar(drivers, [_mean_or_nan(table, d, metric) for d in drivers],
               yerr=_errors(table, [(d, metric) for d in drivers], lambda d, m: 1.0), capsize=4,
               color=["tab:orange", "tab:red"])
        ax.set_title(LABEL[metric])
        ax.set_xlabel("driver")
        ax.set_ylabel(f"{LABEL[metric]} ({UNIT[metric]})")
    reckless = _mean_or_nan(table, "reckless", "cutoffs")
    if reckless == reckless and reckless > 0:  # not NaN: the paper's claim, ten times the reckless teenager
        axes[0].axhline(10 * reckless, color="black", linestyle="--", linewidth=1, label="10 × reckless teenager")
        axes[0].legend(fontsize=8)
    fig.suptitle(f"Figure 6: road rage against the reckless teenager (modified skill, {density} density)")
    path = _save(fig, out / "figure6-road-rage.png")
    plt.close(fig)
    return path


def all_figures(summary: dict, out: Path) -> list[Path]:
    return [p for p in (profile(summary, out), lanes(summary, out), densities(summary, out),
                        road_rage(summary, out)) if p is not None]
