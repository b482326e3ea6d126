"""benchmarks/best_of_runs.py: the better of K runs by its own window reward, read from a small experiment; each
kept run and each policy-quality count checked against the experiment's own runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from test_cli import icarus

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "benchmarks" / "best_of_runs.py"


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    out = tmp_path_factory.mktemp("best-of") / "small"
    made = icarus("experiment", "--drivers", "safe,reckless", "--runs", "4", "--cycles", "600", "--window", "300",
                  "--no-road-rage", "--out", str(out), "--workers", "2", cwd=ROOT)
    assert made.returncode == 0, made.stderr
    return out


def readings(experiment: Path, out: Path, tries: int) -> dict[str, dict]:
    done = subprocess.run([sys.executable, str(SCRIPT), str(experiment), "--keep-best", str(tries), "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return {reading: json.loads((out / f"{reading}-of-{tries}" / "claims.json").read_text())
            for reading in ("first", "best", "worst")}


def beats(rows: list[dict]) -> dict[tuple, int]:
    return {(r["density"], r["driver"]): r["beats_all"] for r in rows}


def test_one_try_is_the_experiment_itself(experiment, tmp_path):
    report = json.loads((experiment / "claims.json").read_text())
    for found in readings(experiment, tmp_path, 1).values():
        assert beats(found["policy_quality"]) == beats(report["policy_quality"])
        assert found["reliability"]["identification"] == report["reliability"]["identification"]


def test_the_run_kept_is_the_best_of_its_group_and_is_judged_against_its_own_seed(experiment, tmp_path):
    runs = json.loads((experiment / "runs.json").read_text())
    fixed = json.loads((experiment / "policies.json").read_text())
    found = readings(experiment, tmp_path, 2)
    kept = json.loads((tmp_path / "best-of-2" / "runs.json").read_text())
    seeds = sorted({r["job"]["seed"] for r in runs})
    groups = [seeds[0:2], seeds[2:4]]
    expected_beats = {}
    for density in ("low", "high"):
        for driver in ("safe", "reckless"):
            mine = {r["job"]["seed"]: r for r in runs if (r["job"]["density"], r["job"]["driver"]) == (density, driver)}
            count = 0
            for group in groups:
                best = max(group, key=lambda s: (mine[s]["window_reward"], -s))  # a tie keeps the lower seed
                [shown] = [r for r in kept if (r["job"]["density"], r["job"]["driver"], r["job"]["seed"])
                           == (density, driver, group[0])]
                assert shown["window_reward"] == mine[best]["window_reward"]
                weights = mine[best]["weights"]
                theirs = [sum(w * f["feature_means"][k] for k, w in weights.items()) for f in fixed
                          if (f["job"]["density"], f["job"]["seed"]) == (density, best)]
                assert len(theirs) == 2  # first and random
                count += all(mine[best]["window_reward"] > reward for reward in theirs)
            expected_beats[(density, driver)] = count
    assert beats(found["best"]["policy_quality"]) == expected_beats
    for row in found["best"]["policy_quality"]:
        first = next(r for r in found["first"]["policy_quality"]
                     if (r["density"], r["driver"]) == (row["density"], row["driver"]))
        worst = next(r for r in found["worst"]["policy_quality"]
                     if (r["density"], r["driver"]) == (row["density"], row["driver"]))
        assert worst["trained"]["mean"] <= first["trained"]["mean"] <= row["trained"]["mean"]
    written = (tmp_path / "best-of-2" / "runs.csv").read_text().splitlines()
    assert len(written) == 1 + 2 * 2 * 2 and {line.split(",")[3] for line in written[1:]} == {str(s[0]) for s in groups}


def test_an_experiment_without_enough_seeds_is_refused(experiment, tmp_path):
    done = subprocess.run([sys.executable, str(SCRIPT), str(experiment), "--keep-best", "5"], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and "has runs at 4 seeds" in done.stderr
    missing = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2 and "runs.json: not found" in missing.stderr
    runs = json.loads((experiment / "runs.json").read_text())
    gap = tmp_path / "gap"
    gap.mkdir()
    (gap / "runs.json").write_text(json.dumps(runs[1:]))  # one cell a seed short: its pairs would be other seeds
    (gap / "policies.json").write_text((experiment / "policies.json").read_text())
    uneven = subprocess.run([sys.executable, str(SCRIPT), str(gap)], capture_output=True, text=True, timeout=60)
    job = runs[0]["job"]
    assert uneven.returncode == 2, uneven.stderr
    assert f"{job['study']} {job['density']} {job['driver']} lack runs at some of the seeds" in uneven.stderr
