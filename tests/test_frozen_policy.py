"""benchmarks/frozen_policy.py: a trained run's final model driven frozen from the seed's start is what a user gets
from ``icarus train`` and ``icarus run --model``; the report counts the seeds each kind beats both fixed policies in."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

from conftest import benchmark

from icarus_lang.experiments.protocol import Job

ROOT = Path(__file__).resolve().parent.parent
frozen_policy = benchmark("frozen_policy")


def icarus(*args: str, cwd: Path) -> str:
    command = [sys.executable, str(ROOT / "cli.py"), *args]
    done = subprocess.run(command, cwd=cwd, capture_output=True, text=True, env={**os.environ, "COLUMNS": "200"})
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_the_frozen_run_is_what_icarus_run_drives_with_the_model_icarus_train_saves(tmp_path):
    job = Job("paper", "plans/drive.icarus", "rewards/airport.toml", "airport", "low", seed=7, cycles=3000, window=2000)
    result = frozen_policy.run(job)
    icarus("train", str(ROOT / "plans/drive.icarus"), "--reward", str(ROOT / "rewards/airport.toml"), "--iterations",
           "3000", "--seed", "7", "--window", "2000", "--out", "m.json", cwd=tmp_path)
    assert json.loads((tmp_path / "m.json").read_text())["metrics"] == result["trained_metrics"]
    shown = icarus("run", str(ROOT / "plans/drive.icarus"), "--model", "m.json", "--cycles", "3000", "--window", "2000",
                   "--seed", "7", cwd=tmp_path)
    frozen = result["frozen_metrics"]
    for metric in ("lane_changes", "speed_changes", "cutoffs", "passed"):
        assert int(re.search(rf"{metric}\s*│\s*([\d,]+)", shown).group(1).replace(",", "")) == frozen[metric]
    assert float(re.search(r"speed_deviation\s*│\s*([\d.]+)", shown).group(1)) == round(frozen["speed_deviation"], 3)
    assert frozen != result["trained_metrics"]  # learning off from the start is another run


def _trained(driver, seed, trained, halted, frozen):
    job = Job("paper", "plans/drive.icarus", f"rewards/{driver}.toml", driver, "low", seed, 10, 5).to_json()
    return {"job": job, "weights": {"a": 1.0}, "trained": trained, "halted": halted, "frozen": frozen,
            "frozen_metrics": {"lane_changes": seed}}


def _fixed(policy, seed, a):
    job = Job("paper", "plans/drive.icarus", "", f"policy-{policy}", "low", seed, 10, 5, policy=policy).to_json()
    return {"job": job, "feature_means": {"a": a}}


def test_the_report_counts_the_seeds_each_kind_beats_both_fixed_policies_in():
    results = [_fixed("first", 1, 1.0), _fixed("random", 1, 2.0), _fixed("first", 2, 5.0), _fixed("random", 2, 0.0),
               _trained("goldfish", 1, 3.0, 2.5, 1.5), _trained("goldfish", 2, 4.0, 5.5, 6.0)]
    row = frozen_policy.report(results, ("first", "random")).splitlines()[2]
    cells = [c.strip() for c in row.strip("|").split("|")]
    # seed 1: both fixed earn at most 2, so 3 and 2.5 beat them and 1.5 does not; seed 2: 5 is beaten by 5.5 and 6
    assert cells[:4] == ["low", "goldfish", "3.5 (3 / 3.5 / 4)", "1/2"]
    assert cells[4:8] == ["4 (2.5 / 4 / 5.5)", "2/2", "3.75 (1.5 / 3.75 / 6)", "1/2"]
    assert cells[8:] == ["3 (1 / 3 / 5)", "1 (0 / 1 / 2)", "1.5"]


def test_halting_stops_learning_at_its_cycle_and_not_before():
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward

    def training():
        return Training(ROOT / "plans/drive.icarus", reward=load_reward(ROOT / "rewards/airport.toml", FEATURES),
                        cycles=900, seed=3, diagnostics=None)

    def weights(run):
        return {key: list(vf.weights) for key, vf in run.learner.functions.items()}

    halted, learning = training(), training()
    step = frozen_policy.halting(halted, 600)
    for _ in range(600):
        step()
        learning.step()
    assert halted.learner.cycle == learning.learner.cycle == 600  # the same run until the halt
    halted.learner.finite(), learning.learner.finite()
    at_halt = weights(halted)
    assert at_halt == weights(learning)
    for _ in range(300):
        step()
        learning.step()
    after = weights(halted)
    assert {key: after[key] for key in at_halt} == at_halt and halted.learner.cycle == 600
    assert all(not any(after[key]) for key in after.keys() - at_halt.keys())  # paths met later: unlearned, 0
    learning.learner.finite()
    assert weights(learning) != at_halt


def test_the_best_of_k_reading_counts_each_group_by_the_run_its_training_window_keeps():
    """Two drivers, four seeds in two groups of two; the fixed policies earn 2.5 (first) and 0 (random) at every
    seed. Driver a's training windows earn 1, 3, 5, 2 and its frozen models 4, 0, 0, 4; driver b never beats them."""
    x, y = {"speed_deviation": 1.0}, {"speed_deviation": 5.0}

    def trained(driver, seed, reward, frozen):
        return {"job": {"study": "paper", "density": "low", "driver": driver, "seed": seed}, "weights": {"f": 1.0},
                "trained": reward, "frozen": frozen, "trained_metrics": x if driver == "a" else y,
                "frozen_metrics": x if seed == 0 else y}

    results = [trained("a", s, r, f) for s, r, f in zip(range(4), (1, 3, 5, 2), (4, 0, 0, 4), strict=True)]
    results += [trained("b", s, -1.0, -1.0) for s in range(4)]
    results += [{"job": {"density": "low", "policy": policy, "seed": s}, "feature_means": {"f": value}}
                for s in range(4) for policy, value in (("first", 2.5), ("random", 0.0))]
    table = [[cell.strip() for cell in line.strip("|").split("|")] for line in frozen_policy.kept(results, 2).splitlines()]
    rows = {row[0]: row[1:] for row in table[2:]}
    # The first of each group: seeds 0 and 2; the best: 1 and 2; the worst: 0 and 3.
    assert [rows[r][0] for r in ("first", "best", "worst")] == ["1 of 4", "2 of 4", "0 of 4"]
    assert [rows[r][2] for r in ("first", "best", "worst")] == ["1 of 4", "0 of 4", "2 of 4"]
    assert rows["best"][1] == "1 of 2"  # driver a beats both in both groups' kept runs
    # Every driver's training window is its own; the frozen drives of the first of each group are seed 0's x and
    # seed 2's y for both drivers, so one run names the other driver.
    assert rows["first"][4] == "low 100%" and rows["first"][5] == "low 0%"
