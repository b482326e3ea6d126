"""benchmarks/same_start.py: the trained run is the experiment's run, and fixed policies started at the
window's start are the experiment's fixed policies when that start is the seed's."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from same_start import beats, one_seed  # noqa: E402

from icarus_lang.experiments.policies import window_reward  # noqa: E402
from icarus_lang.experiments.protocol import Job  # noqa: E402
from icarus_lang.experiments.runner import run_job  # noqa: E402


def job(driver, seed, cycles, window, policy=""):
    return Job("paper", "plans/drive.icarus", f"rewards/{driver}.toml" if not policy else "",
               driver if not policy else f"policy-{policy}", "low", seed, cycles, window, policy=policy)


def test_the_trained_run_is_the_experiments_and_from_the_seeds_start_the_fixed_policies_are_too():
    mine = one_seed("airport", "low", 3, 1800, 800, "plans/drive.icarus", None)
    theirs = run_job(job("airport", 3, 1800, 800), str(ROOT))
    assert mine["trained"] == pytest.approx(theirs["window_reward"], rel=1e-9)
    # a window as long as the run starts where the seed does: the experiment's own fixed-policy runs
    whole = one_seed("airport", "low", 3, 1200, 1200, "plans/drive.icarus", None)
    for policy in ("first", "random"):
        fixed = run_job(job("airport", 3, 1200, 1200, policy), str(ROOT))
        assert whole[policy] == pytest.approx(window_reward(theirs["weights"], fixed["feature_means"]), rel=1e-9)
    assert whole["first"] != whole["random"]


def test_beating_both_counts_ties_apart():
    rows = [{"trained": 2.0, "first": 1.0, "random": 0.0}, {"trained": 1.0, "first": 1.0, "random": 0.0},
            {"trained": 0.5, "first": 1.0, "random": 0.0}]
    assert beats(rows) == (1, 1)


def test_the_report_prints_a_row_per_driver_and_density():
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks/same_start.py"), "--drivers", "safe,airport",
                           "--densities", "low", "--seed", "1", "--runs", "2", "--cycles", "900", "--window", "600",
                           "--workers", "1"], capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    rows = [line for line in done.stdout.splitlines() if line.startswith("| low | ")]
    assert [row.split(" | ")[1] for row in rows] == ["safe", "airport"]
    assert done.stdout.splitlines()[-1].startswith("cells: ") and " of 4 from the same start" in done.stdout


def test_a_variant_that_takes_nothing_away_is_the_trained_run(monkeypatch):
    import same_start

    monkeypatch.setitem(same_start.VARIANTS, "everything", lambda candidates: candidates)
    rows = one_seed("airport", "low", 3, 1800, 800, "plans/drive.icarus", None, ("everything", "no-lane-changes"))
    assert rows["everything"] == rows["trained"]
    assert rows["no-lane-changes"] != rows["trained"]  # this airport driver changes lanes in its window


def test_the_variants_keep_what_they_say_and_never_leave_no_option():
    from types import SimpleNamespace

    from same_start import VARIANTS, masked

    def option(callee):
        return SimpleNamespace(site=SimpleNamespace(callee=callee))

    cruise, slow, left, right = (option(c) for c in ("safe-cruise", "safe-slow-down", "move-left", "move-right"))
    assert VARIANTS["no-lane-changes"]([cruise, slow, left, right]) == [cruise, slow]
    assert VARIANTS["no-lane-changes"]([left, right]) == [left, right]  # nothing else applies: nothing dropped
    assert VARIANTS["cruise-first"]([cruise, slow, left]) == [cruise]
    assert VARIANTS["cruise-first"]([slow, left]) == [slow, left]
    asked = []
    learner = SimpleNamespace(choose=lambda point, frame, candidates: asked.append(candidates) or candidates[-1])
    choose = masked(learner, VARIANTS["cruise-first"])
    assert choose(None, None, [cruise, slow]) is cruise and not asked  # one left: the learner is not asked
    assert choose(None, None, [slow, left]) is left and asked == [[slow, left]]
