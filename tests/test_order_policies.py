"""benchmarks/order_policies.py: every distinct option order of a skill, each driven once for every table."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import FakePoint as Point
from conftest import benchmark
from conftest import offered as candidates

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "benchmarks" / "order_policies.py"
order_policies = benchmark("order_policies")


def test_an_order_chooser_takes_the_first_applicable_option_in_its_order_and_ranks_the_rest_after():
    ahead, behind = Point("Ahead", 4), Point("Behind", 3)
    chooser = order_policies.OrderChooser({"Ahead": (2, 0)})
    assert chooser.choose(ahead, None, candidates(ahead, [0, 1, 2])).site.index == 2
    assert chooser.choose(ahead, None, candidates(ahead, [0, 1, 3])).site.index == 0
    assert chooser.choose(ahead, None, candidates(ahead, [1, 3])).site.index == 1  # unnamed: source order
    assert [c.site.index for c in chooser.rank(ahead, None, candidates(ahead, [3, 1, 0, 2]))] == [2, 0, 1, 3]
    assert chooser.choose(behind, None, candidates(behind, [2, 1])).site.index == 1  # a point it does not name


def test_orders_that_agree_up_to_an_option_that_always_applies_are_one_policy():
    # Ahead: 4 options, option 1 applied every time the point was met (in both probes); Behind: 3, option 0 always.
    probes = [{"met": {"Ahead": 10, "Behind": 4}, "applied": {"Ahead": {0: 3, 1: 10, 2: 5, 3: 1},
                                                              "Behind": {0: 4, 1: 2, 2: 1}},
               "options": {"Ahead": 4, "Behind": 3, "Other": 3}},
              {"met": {"Ahead": 7}, "applied": {"Ahead": {0: 7, 1: 7, 2: 2}}, "options": {"Ahead": 4, "Behind": 3}}]
    orders = order_policies.distinct_orders(probes)
    # Ahead: the ordered subsets of {0, 2, 3} followed by 1: 1 + 3 + 6 + 6 = 16. Behind: those of {1, 2} followed by
    # 0: 5 (a probe that never met it says nothing of it). A point never met is left out.
    assert len(orders) == 16 * 5
    assert len({order_policies.label(o) for o in orders}) == len(orders)
    assert all(o["Ahead"][-1] == 1 and "Other" not in o for o in orders)
    assert {"Ahead": (1,), "Behind": (0,)} in orders and {"Ahead": (3, 2, 0, 1), "Behind": (2, 1, 0)} in orders


def test_an_order_from_other_seeds_names_the_same_policy_here():
    here = [order_policies.parse_label(text) for text in
            ("Ahead:2,3,0,1 Behind:0", "Ahead:2,1 Behind:0", "Ahead:1 Behind:1,0", "Ahead:1 Behind:1,2,0")]
    assert order_policies.same_policy("Ahead:2,3,0,1", here) == "Ahead:2,3,0,1 Behind:0"  # unnamed: source order
    assert order_policies.same_policy("Ahead:2,3,0", here) == "Ahead:2,3,0,1 Behind:0"  # 1 ranked after, unnamed
    assert order_policies.same_policy("Ahead:2,1,0,3 Behind:0", here) == "Ahead:2,1 Behind:0"
    assert order_policies.same_policy("Ahead:1", here) is None  # Behind would ignore first: not among these
    assert order_policies.same_policy("Ahead:1 Behind:1", here) == "Ahead:1 Behind:1,0"  # then 0, before 2
    assert order_policies.same_policy("Ahead:1 Behind:1,2", here) == "Ahead:1 Behind:1,2,0"


def test_the_benchmark_drives_each_order_once_and_every_table_reads_its_reward(tmp_path):
    import csv
    import json

    result = subprocess.run([sys.executable, str(SCRIPT), "--densities", "low", "--seed", "3", "--runs", "1",
                             "--cycles", "600", "--window", "300", "--probe", "600", "--workers", "1",
                             "--drivers", "airport,crowd-lover", "--out", str(tmp_path),
                             "--claims", str(tmp_path / "claims")],
                            capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert result.returncode == 0, result.stderr
    rows = {line.split("|")[1].strip(): line.split("|") for line in result.stdout.splitlines()
            if line.startswith("| airport |") or line.startswith("| crowd-lover |")}
    assert set(rows) == {"airport", "crowd-lover"}
    assert "single-run identification" in result.stdout
    assert list(tmp_path.glob("low-3-1-600.json"))
    # --claims: each table's best order's run, as an experiment's runs.csv, its reward the one the table shows
    runs = {r["driver"]: r for r in csv.DictReader((tmp_path / "claims" / "runs.csv").open())}
    assert set(runs) == {"airport", "crowd-lover"}
    for driver, run in runs.items():
        assert (run["study"], run["density"], run["seed"], run["cycles"], run["window"]) == ("paper", "low", "3",
                                                                                           "600", "300")
        shown = float(rows[driver][3].split("(")[0])  # the best order's mean reward, one seed
        assert float(run["window_reward"]) == pytest.approx(shown, rel=5e-3, abs=5e-4)
    claims = json.loads((tmp_path / "claims" / "claims.json").read_text())["claims"]
    assert claims[0]["holds"] is None and "not run at low density" in claims[0]["evidence"]
    assert "no runs of safe, goldfish, reckless, crowd-hater at low density" in result.stderr


def test_the_best_orders_runs_are_written_as_an_experiments_and_the_claims_read_from_them(tmp_path):
    import csv
    import json

    from icarus_lang.experiments.protocol import PAPER_DRIVERS

    lane_changes = {"airport": 40, "safe": 0, "goldfish": 3, "reckless": 12, "crowd-lover": 9, "crowd-hater": 51}
    runs = []
    for i, driver in enumerate(PAPER_DRIVERS):
        for seed in (7, 8):
            metrics = {"speed_deviation": 1.0 + i, "following_distance": 100.0 + 10 * i, "speed_changes": 50 + seed,
                       "lane_changes": lane_changes[driver] + seed - 7, "cutoffs": i, "collisions": 0, "passed": 0,
                       "lane_left": 0.2, "lane_center": 0.5, "lane_right": 0.3, "cycles": 300}
            runs.append({"job": {"study": "paper", "driver": driver, "density": "low", "seed": seed, "cycles": 600,
                                 "window": 300}, "metrics": metrics, "seconds": 0.0, "window_reward": -1.0})
    order_policies.write_claims(tmp_path, runs)
    rows = list(csv.DictReader((tmp_path / "runs.csv").open()))
    assert len(rows) == 12 and {r["driver"] for r in rows} == set(PAPER_DRIVERS)
    assert {(r["driver"], r["seed"], r["lane_changes"]) for r in rows} >= {("crowd-hater", "8", "52")}
    claims = {c["statement"]: c for c in json.loads((tmp_path / "claims.json").read_text())["claims"]}
    assert claims["The airport driver makes the most lane changes"]["holds"] is False
    assert claims["The goldfish driver makes the fewest lane changes"]["holds"] is False  # safe: 0 and 1
    assert claims["The reckless teenager performs the most cutoffs"]["holds"] is False  # the crowd hater's are 5
    assert claims["The goldfish driver performs the fewest cutoffs"]["holds"] is False  # the airport driver's are 0


def test_bad_options_are_usage_errors_before_any_run(tmp_path):
    (tmp_path / "a-file").write_text("x")
    (tmp_path / "experiment").mkdir()
    (tmp_path / "experiment" / "protocol.json").write_text("{}")
    (tmp_path / "low-9-1-600.json").write_text("[]")
    for options, says in [(["--densities", ","], "--densities: expected low, high"),
                          (["--densities", "lo"], "not 'lo'"),
                          (["--drivers", "nobody"], "no reward table rewards/nobody.toml"),
                          (["--claims", str(tmp_path / "a-file")], "not a folder"),
                          (["--claims", str(tmp_path / "experiment")], "an experiment's folder"),
                          (["--densities", "low,high", "--choose-on", str(tmp_path / "low-9-1-600.json"),
                            "--only-chosen"], "no file of high-density runs")]:
        result = subprocess.run([sys.executable, str(SCRIPT), "--out", str(tmp_path / "out"), *options],
                                capture_output=True, text=True, cwd=ROOT, timeout=120)
        assert result.returncode == 2 and says in result.stderr and "Traceback" not in result.stderr, result.stderr
        assert not (tmp_path / "out").exists()
