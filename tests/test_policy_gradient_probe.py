"""benchmarks/policy_gradient_probe.py: online policy gradient over option preferences, and its comparison."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

from conftest import FakePoint, benchmark, offered
from test_cli import icarus

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "benchmarks" / "policy_gradient_probe.py"
probe = benchmark("policy_gradient_probe")


def test_the_preference_of_the_option_that_pays_grows_until_it_is_nearly_always_taken():
    point = FakePoint("Choose", 3)
    learner = probe.PolicyGradient(seed=1, alpha=0.05, beta=0.5)
    options = offered(point, range(3))
    late = []
    for cycle in range(3000):
        pick = learner.choose(point, None, options).site.index
        learner.reward(1.0 if pick == 2 else 0.0)
        if cycle >= 2500:
            late.append(pick)
    theta = learner.theta["Choose"]
    assert theta[2] > theta[0] and theta[2] > theta[1]
    assert late.count(2) / len(late) > 0.9
    # The gradient of log pi sums to 0 over the options offered: preferences move apart, not all up.
    assert abs(sum(theta)) < 1e-9
    assert all(math.isfinite(t) for t in theta)


def test_only_the_applicable_options_are_taken_and_moved():
    point = FakePoint("Choose", 3)
    learner = probe.PolicyGradient(seed=2, alpha=0.05, beta=0.9)
    options = offered(point, (0, 2))
    for _ in range(200):
        assert learner.choose(point, None, options).site.index in (0, 2)
        learner.reward(1.0)
    assert learner.theta["Choose"][1] == 0.0


def test_the_probe_compares_its_runs_with_an_experiments_fixed_policies(tmp_path):
    experiment = tmp_path / "experiment"
    made = icarus("experiment", "--drivers", "airport", "--densities", "low", "--runs", "1", "--cycles", "400",
                  "--window", "200", "--no-road-rage", "--out", str(experiment), cwd=ROOT)
    assert made.returncode == 0, made.stderr
    result = subprocess.run([sys.executable, str(SCRIPT), "--against", str(experiment), "--drivers", "airport",
                             "--densities", "low", "--runs", "1", "--cycles", "400", "--window", "200",
                             "--workers", "1"], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert result.returncode == 0, result.stderr
    (row,) = [line for line in result.stdout.splitlines() if line.startswith("| low | airport |")]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[3] in ("0/1", "1/1") and cells[5] in ("0/1", "1/1") and cells[4] != "-"
    fixed = probe.fixed_rewards(experiment, "low", {"speed-deviation": -1.0}, 0)
    assert len(fixed) == 2 and all(f <= 0 for f in fixed)  # first and random, each its own window reward
