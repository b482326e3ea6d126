"""The experiment report on synthetic results: claims per metric, intervals and sign tests by seed,
a metric never measured, the policy-quality and reliability sections, and the figures' labels."""

from __future__ import annotations

import csv
import io
import json
import math
import random
import re
from pathlib import Path

import pytest
from matplotlib.container import BarContainer, ErrorbarContainer
from scipy import stats
from test_experiments import paper_like

from icarus_lang.experiments import figures
from icarus_lang.experiments.claims import evaluate
from icarus_lang.experiments.protocol import ProtocolSettings
from icarus_lang.experiments.report import write_report
from icarus_lang.experiments.runner import Outcome
from icarus_lang.experiments.summary import runs_csv, summarise, window_rewards

DRIVERS = ("airport", "safe", "goldfish", "reckless", "crowd-lover", "crowd-hater")


def claim(claims, start):
    (found,) = [c for c in claims if c.statement.startswith(start)]
    return found


def test_the_shape_claim_is_read_per_metric_so_one_metric_cannot_hide_behind_the_others():
    summary = paper_like()
    high = summary["paper"]["high"]
    # Speed changes at high density: airport 40 -> most. Spearman of the six drivers falls to about 0.5;
    # the mean over the five metrics stays above the old 0.7 rule.
    high["airport"]["speed_changes"]["mean"] = 500
    high["goldfish"]["speed_changes"]["mean"] = 100
    low = summary["paper"]["low"]
    drivers = list(low)
    rho = stats.spearmanr([low[d]["speed_changes"]["mean"] for d in drivers],
                          [high[d]["speed_changes"]["mean"] for d in drivers]).statistic
    assert rho < 0.8 and (4 + rho) / 5 >= 0.7
    shape = claim(evaluate(summary, 0), "The behaviour profiles keep their shape")
    assert shape.holds is False
    assert f"speed changes {rho:+.2f}" in shape.evidence
    # Most speed changes: safe at low, airport at high; fewest: goldfish at low, crowd-lover at high.
    assert "the extreme driver changes 2 times: most speed changes, fewest speed changes (the paper: 2)" \
        in shape.evidence


def test_a_metric_never_measured_at_a_density_is_not_measured_instead_of_a_key_error():
    summary = paper_like()
    for cells in summary["paper"]["high"].values():
        del cells["following_distance"]  # no run ever had a car ahead at high density
    del summary["paper"]["low"]["goldfish"]["following_distance"]
    claims = evaluate(summary, 0)
    assert claim(claims, "At high density following distances shrink").holds is None
    assert "not measured" in claim(claims, "At high density following distances shrink").evidence
    shape = claim(claims, "The behaviour profiles keep their shape")
    assert shape.holds is True and "not measured: following distance" in shape.evidence
    assert claim(claims, "The goldfish driver has the shortest following distance").holds is None
    assert claim(claims, "The safe driver has the longest following distance").holds is True


def paper_runs(seeds: int = 8, seed: int = 0) -> list[dict]:
    """Per-run results around paper_like()'s means, with noise, every driver's run k at seed k."""
    rng = random.Random(seed)
    means = paper_like()
    out = []
    for study, densities in means.items():
        for density, drivers in densities.items():
            for driver, cells in drivers.items():
                for k in range(seeds):
                    metrics = {m: max(c["mean"] * rng.uniform(0.6, 1.4), 0.0) for m, c in cells.items()}
                    metrics["collisions"] = 0
                    out.append({"job": {"study": study, "density": density, "driver": driver, "seed": k,
                                        "cycles": 600, "window": 300, "plan": "p", "reward": f"{driver}.toml"},
                                "metrics": metrics, "seconds": 0.0, "reward_mean": 0.1, "window_reward": 0.2,
                                "weights": {"nearby-cars": 1.0}, "feature_means": {"nearby-cars": 0.2}})
    return out


def t_interval(values):
    n = len(values)
    m = sum(values) / n
    sd = (sum((v - m) ** 2 for v in values) / (n - 1)) ** 0.5
    half = stats.t.ppf(0.975, n - 1) * sd / n ** 0.5
    return m - half, m + half


def test_every_claim_carries_interval_separation_and_a_sign_test_paired_by_seed():
    runs = paper_runs()
    claims = evaluate(summarise(runs), 0, runs)
    most = claim(claims, "The reckless teenager performs the most cutoffs")
    value = lambda d, m: {r["job"]["seed"]: r["metrics"][m] for r in runs  # noqa: E731
                          if r["job"]["study"] == "paper" and r["job"]["density"] == "low" and r["job"]["driver"] == d}
    reckless, airport = value("reckless", "cutoffs"), value("airport", "cutoffs")  # airport (5) is the runner-up
    assert most.paired["against"] == "airport"
    wins = sum(reckless[s] > airport[s] for s in reckless)
    losses = sum(reckless[s] < airport[s] for s in reckless)
    assert (most.paired["wins"], most.paired["losses"]) == (wins, losses)
    tail = sum(math.comb(wins + losses, i) for i in range(min(wins, losses) + 1)) / 2 ** (wins + losses)
    assert most.paired["p"] == pytest.approx(min(1.0, 2 * tail))
    (alo, ahi), (blo, bhi) = t_interval(list(reckless.values())), t_interval(list(airport.values()))
    assert most.separated == (ahi < blo or bhi < alo)
    lanes = claim(claims, "The crowd hater evolves a strong preference")
    assert lanes.paired["against"] == "the left lane" and lanes.separated is not None
    direction = claim(claims, "At high density following distances shrink")
    assert direction.paired["wins"] + direction.paired["losses"] + direction.paired["ties"] == 8
    rage = claim(claims, "The road-rage driver performs")
    low, high = re.search(r"bootstrap 95% ([\d.]+)-([\d.]+)", rage.evidence).groups()
    ratio = float(re.search(r"ratio ([\d.]+)", rage.evidence).group(1))
    assert float(low) < ratio < float(high)
    assert all(c.paired is None and c.separated is None for c in claims if c.statement.startswith("No driver"))


def test_the_report_writes_every_section_and_keeps_fixed_policies_out_of_runs_csv(tmp_path):
    runs = paper_runs(seeds=4)
    fixed = [{"job": {"study": "paper", "density": density, "driver": f"policy-{p}", "policy": p, "seed": k,
                      "cycles": 600, "window": 300, "plan": "p", "reward": ""},
              "metrics": runs[0]["metrics"], "seconds": 0.0, "feature_means": {"nearby-cars": v}}
             for density in ("low", "high") for p, v in (("first", 0.1), ("random", 0.3)) for k in range(4)]
    report = write_report(Outcome(results=runs + fixed), ProtocolSettings(runs=4, cycles=600, window=300), tmp_path)
    rows = list(csv.DictReader(io.StringIO((tmp_path / "runs.csv").read_text())))
    assert len(rows) == len(runs) and {r["cycles"] for r in rows} == {"600"}
    assert len(list(csv.DictReader(io.StringIO((tmp_path / "policies.csv").read_text())))) == len(fixed)
    saved = json.loads((tmp_path / "claims.json").read_text())
    assert len(saved["claims"]) == 17 and all("paired" in c and "separated" in c for c in saved["claims"])
    quality = {(r["density"], r["driver"]): r for r in saved["policy_quality"]}
    row = quality[("low", "safe")]  # trained 0.2 in every seed against first 0.1 and random 0.3
    assert row["fixed"]["first"]["trained_wins"] == 4 and row["fixed"]["random"]["trained_wins"] == 0
    assert row["beats_all"] == 0 and row["seeds"] == 4
    assert saved["reliability"]["identification"]["low"]["runs"] == 6 * 4
    markdown = (tmp_path / "claims.md").read_text()
    for heading in ("| § | claim | result | evidence | intervals apart | paired by seed |", "## Policy quality",
                    "## Reliability", "Confusion at low density", "ANOVA F", "Spread across runs"):
        assert heading in markdown
    assert ("| paper | low | safe | 0.2 (0.2 / 0.2 / 0.2) | 0.1 (wins 4/4, P(better) 1.00) | "
            "0.3 (wins 0/4, P(better) 0.00) | 0 of 4 seeds |") in markdown
    assert len(report.figures) == 4


def drawn(monkeypatch, draw, summary):
    """The matplotlib figure ``draw`` makes, kept open."""
    kept = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: kept.append(fig) or path)
    monkeypatch.setattr(figures._pyplot(), "close", lambda fig: None)
    assert draw(summary, Path("unused")) is not None
    return kept[0]


def test_figures_have_error_bars_labels_a_ten_times_line_and_lane_intervals_inside_0_1(monkeypatch):
    runs = paper_runs(seeds=3)
    summary = summarise(runs)
    for draw in (figures.profile, figures.lanes, figures.densities, figures.road_rage):
        fig = drawn(monkeypatch, draw, summary)
        for ax in fig.axes:
            assert ax.get_ylabel(), (draw.__name__, ax.get_title())
    profile = drawn(monkeypatch, figures.profile, summary)
    errorbars = lambda ax: [c for c in ax.containers if isinstance(c, ErrorbarContainer)]  # noqa: E731
    assert len(errorbars(profile.axes[0])) == len(DRIVERS)
    assert all(len(errorbars(ax)) == 2 for ax in drawn(monkeypatch, figures.densities, summary).axes)
    lanes = drawn(monkeypatch, figures.lanes, summary).axes[0]
    assert "low density" in lanes.get_title()
    for bars in (c for c in lanes.containers if isinstance(c, BarContainer)):
        segments = bars.errorbar.lines[2][0].get_segments()
        assert all(0.0 <= y <= 1.0 for segment in segments for _, y in segment)
    rage = drawn(monkeypatch, figures.road_rage, summary)
    reckless = summary["road-rage"]["low"]["reckless"]["cutoffs"]["mean"]
    lines = [line for line in rage.axes[0].get_lines() if line.get_label().startswith("10 ×")]
    assert len(lines) == 1 and lines[0].get_ydata()[0] == pytest.approx(10 * reckless)
    assert all(ax.get_xlabel() == "driver" for ax in rage.axes)





def test_the_report_is_written_when_no_run_of_a_density_ever_had_a_car_ahead(tmp_path):
    """Issue 11's reproducer: traffic as fast as the agent, so following distance is never measured at high
    density; the report used to die with a KeyError after every run had finished."""
    runs = paper_runs(seeds=3)
    for r in runs:
        if r["job"]["density"] == "high":
            r["metrics"]["following_distance"] = None
    report = write_report(Outcome(results=runs), ProtocolSettings(runs=3, cycles=600, window=300), tmp_path)
    shrink = claim(report.claims, "At high density following distances shrink")
    assert shrink.holds is None and "not measured" in (tmp_path / "claims.md").read_text()
    spread = report.reliability["spread"]["high"]["safe"]["following_distance"]
    assert spread == {"n": 0, "missing": 3}


def test_window_rewards_reads_back_what_runs_csv_wrote(tmp_path):
    rng = random.Random(7)
    results, expected = [], {}
    for study in ("paper", "road-rage"):
        for density in ("low", "high"):
            for seed in (4, 5):
                reward = None if (study, density, seed) == ("paper", "high", 5) else rng.uniform(-9, 9)
                results.append({"job": {"study": study, "density": density, "driver": "safe", "seed": seed,
                                        "cycles": 600, "window": 300},
                                "metrics": {"lane_changes": 3, "cycles": 300}, "seconds": 1.0,
                                "reward_mean": 0.0, "window_reward": reward})
                if study == "paper" and reward is not None:
                    expected[(density, "safe", seed)] = reward
    (tmp_path / "runs.csv").write_text(runs_csv(results))
    found = window_rewards(tmp_path / "runs.csv")
    assert found.keys() == expected.keys()  # the other study and the run without a reward are left out
    assert all(found[k] == pytest.approx(v, rel=1e-12) for k, v in expected.items())
    assert window_rewards(tmp_path / "runs.csv", study="road-rage").keys() == {
        (d, "safe", s) for d in ("low", "high") for s in (4, 5)}
