"""The reliability section: identification from one run (as /work/shared/tools/separability.py does it),
spread across runs, and between- over within-driver variance, each against an independent computation."""

from __future__ import annotations

import math
import random
import re
import statistics as st
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from icarus_lang.experiments.reliability import METRICS, identification, spread, variance_ratio
from icarus_lang.experiments.summary import runs_csv
from icarus_lang.experiments.tables import median_cv

SEPARABILITY = Path("/work/shared/tools/separability.py")
DRIVERS = ("airport", "safe", "goldfish", "reckless", "crowd-lover", "crowd-hater")


def synthetic_runs(seed: int = 1, runs: int = 5, noise: float = 1.0) -> list[dict]:
    """Runs of six drivers at two densities whose metrics overlap enough for identification to err."""
    rng = random.Random(seed)
    out = []
    for density in ("low", "high"):
        for d, driver in enumerate(DRIVERS):
            for k in range(runs):
                share = [rng.random() for _ in range(3)]
                metrics = {"speed_deviation": 2 + d * 0.6 + rng.gauss(0, noise),
                           "following_distance": None if rng.random() < 0.15 else 150 + 20 * d + rng.gauss(0, 60 * noise),
                           "lane_changes": rng.randrange(0, 10 + 25 * d), "speed_changes": rng.randrange(20, 200),
                           "cutoffs": rng.randrange(0, 1 + 4 * d), "collisions": 0, "passed": rng.randrange(50),
                           "lane_left": share[0] / sum(share), "lane_center": share[1] / sum(share),
                           "lane_right": share[2] / sum(share), "cycles": 300}
                out.append({"job": {"study": "paper", "density": density, "driver": driver, "seed": k,
                                    "cycles": 600, "window": 300}, "metrics": metrics, "seconds": 0.0,
                            "reward_mean": 0.0, "window_reward": 0.0})
    return out


def reference_hits(rows: list[dict]) -> dict[str, int]:
    """The outside tool's method, in the standard library, on the CSV rows."""
    def value(row, m):
        v = row[m]
        if v in ("", "nan", "None"):
            return 500.0 if m == "following_distance" else 0.0
        return math.log1p(float(v)) if m in ("lane_changes", "speed_changes", "cutoffs") else float(v)

    hits = {}
    for density in sorted({r["density"] for r in rows}):
        runs = [r for r in rows if r["density"] == density]
        x = [[value(r, m) for m in METRICS] for r in runs]
        y = [r["driver"] for r in runs]
        mu = [st.fmean(c) for c in zip(*x)]
        sd = [st.pstdev(c) or 1.0 for c in zip(*x)]
        z = [[(a - m) / s for a, m, s in zip(row, mu, sd)] for row in x]
        count = 0
        for i in range(len(z)):
            groups = defaultdict(list)
            for j in range(len(z)):
                if j != i:
                    groups[y[j]].append(z[j])
            best = min(groups, key=lambda d: sum((a - st.fmean(c)) ** 2 for a, c in zip(z[i], zip(*groups[d]))))
            count += best == y[i]
        hits[density] = count
    return hits


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_identification_agrees_with_the_outside_checkers_method(tmp_path, seed):
    import csv
    import io

    results = synthetic_runs(seed)
    text = runs_csv(results)
    (tmp_path / "runs.csv").write_text(text)
    found = identification(results)
    expected = reference_hits(list(csv.DictReader(io.StringIO(text))))
    assert {d: f["hits"] for d, f in found.items()} == expected
    assert 0 < expected["low"] < 30  # neither trivial nor hopeless, so that agreement means something
    for density, ident in found.items():
        assert ident["runs"] == 30 and ident["accuracy"] == pytest.approx(ident["hits"] / 30)
        assert ident["chance"] == pytest.approx(1 / 6)
        rows = ident["confusion"]
        assert all(sum(rows[d].values()) == 5 for d in DRIVERS)  # each driver's five runs are guessed once each
        assert sum(rows[d][d] for d in DRIVERS) == ident["hits"]
    if SEPARABILITY.is_file():  # the outside tool itself, where this machine has it
        out = subprocess.run([sys.executable, str(SEPARABILITY), str(tmp_path)], capture_output=True, text=True,
                             check=True).stdout
        tool = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+): .*?\((\d+)/\d+;", out, re.M)}
        assert tool == expected
        cells = spread(results)
        for line in out.splitlines():
            density = line.split(":")[0]
            for metric, shown in re.findall(r"(\w+) (\d+\.\d\d)", line.split("median CV across runs:")[1]):
                assert f"{median_cv(cells[density], metric):.2f}" == shown, (density, metric)


def test_spread_and_cv_by_hand():
    results = synthetic_runs(4)
    cells = spread(results)
    values = [r["metrics"]["lane_changes"] for r in results
              if r["job"]["density"] == "high" and r["job"]["driver"] == "reckless"]
    cell = cells["high"]["reckless"]["lane_changes"]
    assert (cell["min"], cell["max"]) == (min(values), max(values))
    assert cell["median"] == sorted(values)[2]
    mean = sum(values) / 5
    sd = (sum((v - mean) ** 2 for v in values) / 4) ** 0.5
    assert cell["cv"] == pytest.approx(sd / mean)
    middle = sorted(values)[1:4]  # the interquartile mean of five values trims one from each end
    assert cell["iqm"] == pytest.approx(sum(middle) / 3)
    gaps = [r["metrics"]["following_distance"] for r in results
            if r["job"]["density"] == "low" and r["job"]["driver"] == "safe"]
    follow = cells["low"]["safe"]["following_distance"]
    assert follow["missing"] == sum(g is None for g in gaps) and follow["n"] == sum(g is not None for g in gaps)


def test_between_over_within_variance_is_anovas_f_by_hand():
    results = synthetic_runs(5)
    found = variance_ratio(results)
    groups = [np.log1p([r["metrics"]["cutoffs"] for r in results
                        if r["job"]["density"] == "low" and r["job"]["driver"] == d]) for d in DRIVERS]
    grand = np.concatenate(groups).mean()
    between = sum(len(g) * (g.mean() - grand) ** 2 for g in groups) / (len(groups) - 1)
    within = sum(((g - g.mean()) ** 2).sum() for g in groups) / (sum(len(g) for g in groups) - len(groups))
    assert found["low"]["cutoffs"]["f"] == pytest.approx(between / within)
    assert 0 <= found["low"]["cutoffs"]["p"] <= 1


def test_a_metric_constant_within_every_driver_has_no_ratio_rather_than_a_division_by_zero():
    results = synthetic_runs(6)
    for r in results:
        r["metrics"]["cutoffs"] = 0
    assert variance_ratio(results)["low"]["cutoffs"] == {"f": None, "p": None}


def test_a_density_with_a_single_run_has_nothing_to_identify_it_against():
    from icarus_lang.experiments.reliability import identification

    one = {"job": {"study": "paper", "density": "high", "driver": "reckless"},
           "metrics": {m: 1.0 for m in ("speed_deviation", "following_distance", "lane_changes", "speed_changes",
                                        "cutoffs", "lane_left", "lane_center", "lane_right")}}
    two = [{**one, "job": {**one["job"], "density": "low"}}, {**one, "job": {**one["job"], "density": "low", "driver": "safe"}}]
    assert identification([one]) == {}
    assert set(identification([one, *two])) == {"low"}


def test_a_seed_at_which_every_driver_behaved_alike_is_named():
    from icarus_lang.experiments.reliability import alike, alike_sentence, reliability, reliability_markdown

    runs = synthetic_runs()
    assert alike(runs) == {}  # noisy metrics: no seed has six identical runs
    same = {"speed_deviation": 0.8, "following_distance": None, "lane_changes": 0, "speed_changes": 1, "cutoffs": 0,
            "collisions": 0, "passed": 1, "lane_left": 1.0, "lane_center": 0.0, "lane_right": 0.0, "cycles": 300}
    for r in runs:
        if r["job"]["density"] == "low" and r["job"]["seed"] in (1, 3):
            r["metrics"] = dict(same)
    assert alike(runs) == {"low": [1, 3]}
    runs[[r["job"]["density"] == "low" and r["job"]["seed"] == 3 for r in runs].index(True)]["metrics"]["cutoffs"] = 1
    assert alike(runs) == {"low": [1]}  # one metric apart in one run: that seed offered a choice
    one_driver = [r for r in runs if r["job"]["driver"] == "safe"]
    assert alike(one_driver) == {}  # one driver alone is always like itself
    passed = [r for r in runs if r["job"]["density"] == "low" and r["job"]["seed"] == 1][0]
    passed["metrics"]["passed"] = 2
    assert alike(runs) == {}  # any behaviour metric counts, not only those identification reads
    passed["metrics"]["passed"] = 1
    missing = [r for r in runs if not (r["job"]["density"] == "low" and r["job"]["seed"] == 1
                                       and r["job"]["driver"] == "goldfish")]
    assert alike(missing) == {}  # five drivers alike at a seed where the sixth has no run: not every driver
    section = reliability(runs)
    assert section["alike"] == {"low": [1]}
    assert alike_sentence(section).startswith("Every driver's run behaved identically at low density seed 1 (")
    assert alike_sentence(section) in reliability_markdown(section)
    assert alike_sentence({"alike": {}}) == "" and alike_sentence({}) == ""


def test_the_identification_table_says_at_which_seeds_every_driver_behaved_alike():
    from icarus_lang.experiments.report import Report
    from icarus_lang.experiments.tables import reliability_tables

    runs = synthetic_runs()
    same = {"speed_deviation": 0.8, "following_distance": None, "lane_changes": 0, "speed_changes": 1, "cutoffs": 0,
            "collisions": 0, "passed": 1, "lane_left": 1.0, "lane_center": 0.0, "lane_right": 0.0, "cycles": 300}
    for r in runs:
        if r["job"]["density"] == "high" and r["job"]["seed"] == 2:
            r["metrics"] = dict(same)
    from icarus_lang.experiments.reliability import reliability

    tables = {t.title.split(":")[0]: t for t in reliability_tables(Report({}, [], [], [], reliability(runs)))}
    assert tables["driver identified from one run at high density"].caption == (
        "every driver's run behaved identically at seed 2: no reward table changed what the skill did there")
    assert tables["driver identified from one run at low density"].caption is None
