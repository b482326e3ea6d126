"""benchmarks/criteria.py: issue 10's criteria read from an experiment's claims.json, checked on a report
whose counts are known by construction, and on one a real small experiment wrote."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from criteria import criteria  # noqa: E402


def cell(density, driver, beats, study="paper"):
    return {"study": study, "density": density, "driver": driver, "beats_all": beats, "seeds": 10}


def claim(section, statement, holds, evidence="", separated=False):
    return {"section": section, "statement": statement, "holds": holds, "evidence": evidence, "separated": separated}


REPORT = {
    "policy_quality": [cell("low", "safe", 9), cell("low", "goldfish", 10), cell("high", "safe", 8),
                       cell("high", "goldfish", 2), cell("low", "road-rage", 10, study="road-rage")],
    "claims": [claim("3.2", "a", True, separated=True), claim("3.2", "b", True), claim("3.2", "c", False, separated=True),
               claim("3.4", "d", "not measured"),
               claim("3.2", "No driver causes a collision", False, "3 collisions over all runs"),
               claim("3.5", "road rage", False, "cutoffs: road rage 17.3 ± 11.9; ratio 1.05 (bootstrap 95% 0.595-1.75)")],
    "reliability": {"identification": {"low": {"accuracy": 0.75}, "high": {"accuracy": 0.5}}},
}


def test_the_criteria_count_the_paper_cells_the_claims_held_and_read_road_rage():
    found = criteria(REPORT)
    assert (found["cells"], found["cells_of"]) == (9 + 10 + 8 + 2, 40)  # section 3.5's row is not a paper cell
    assert (found["drivers_nine"], found["drivers"]) == (2, 4)
    assert (found["claims"], found["claims_of"], found["separated"]) == (2, 6, 1)  # a failed claim's separation not counted
    assert found["identified"] == {"low": 0.75, "high": 0.5}
    assert found["road_rage"] == (1.05, 0.595, 1.75) and found["collisions"] == 3


def test_a_tie_is_counted_as_not_losing_where_the_report_says_so():
    tied = {**REPORT, "policy_quality": [{**cell("low", "safe", 3), "matches_all": 9},
                                         {**cell("high", "safe", 8), "matches_all": 8}]}
    found = criteria(tied)
    assert (found["cells"], found["drivers_nine"]) == (11, 0)
    assert (found["cells_tied"], found["drivers_nine_tied"]) == (17, 1)
    assert criteria(REPORT)["cells_tied"] is None  # a report from before it: not read as 0


def test_road_rage_is_read_as_the_claim_writes_it_infinite_large_or_without_an_interval():
    for evidence, read in (("ratio inf (bootstrap 95% inf-inf)", (float("inf"),) * 3),
                           ("ratio 1.2e+03 (bootstrap 95% 40.5-2e+03)", (1200.0, 40.5, 2000.0)),
                           ("ratio 0", (0.0, None, None))):
        report = {**REPORT, "claims": [claim("3.5", "road rage", False, f"cutoffs: road rage 0 ± 0; {evidence}")]}
        assert criteria(report)["road_rage"] == read, evidence


def test_road_rage_is_read_from_the_claims_figures_where_it_has_them():
    rage = {**claim("3.5", "road rage", False, "cutoffs: road rage 9 ± 1; ratio 7 (bootstrap 95% 1-2)"),
            "figures": {"ratio": "inf", "interval": [4.5, "inf"]}}
    assert criteria({**REPORT, "claims": [rage]})["road_rage"] == (float("inf"), 4.5, float("inf"))
    rage["figures"] = {"ratio": 2.5, "interval": None}
    assert criteria({**REPORT, "claims": [rage]})["road_rage"] == (2.5, None, None)


def test_the_command_reads_a_small_experiments_folder(tmp_path):
    from test_cli import icarus

    out = tmp_path / "small"
    made = icarus("experiment", "--drivers", "safe,reckless", "--runs", "2", "--cycles", "600", "--window", "300",
                  "--out", str(out), "--workers", "2", cwd=ROOT)
    assert made.returncode == 0, made.stderr
    report = json.loads((out / "claims.json").read_text())
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "criteria.py"), str(out), "--markdown"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    row = done.stdout.splitlines()[2]
    paper = [c for c in report["policy_quality"] if c["study"] == "paper"]
    assert f"| {sum(c['beats_all'] for c in paper)} of {2 * len(paper)} |" in row
    assert row.endswith(f"| {sum(c['matches_all'] for c in paper)} of {2 * len(paper)} | "
                        f"{sum(c['matches_all'] >= 0.9 * c['seeds'] for c in paper)} of {len(paper)} |"), row
    assert re.search(r"\| ([\d.]+|inf)× \(([\d.]+|inf)-([\d.]+|inf)\) \|", row), row
    [rage] = [c for c in report["claims"] if c["section"] == "3.5"]
    written = criteria({**report, "claims": [{**rage, "figures": None}]})["road_rage"]  # read from the wording
    assert criteria(report)["road_rage"] == pytest.approx(written, rel=5e-3)  # the figures say what the text does
    missing = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "criteria.py"), str(tmp_path / "none")],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode != 0 and "no readable claims.json" in missing.stderr
