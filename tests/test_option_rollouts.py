"""benchmarks/option_rollouts.py: a branch that takes the run's own pick is the run itself, one that takes
another option takes it, and the report runs end to end."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from option_rollouts import Branching, branch_rewards, discounted, watch_choices  # noqa: E402

HORIZON = 120


def test_the_branch_of_the_runs_own_pick_returns_what_the_run_went_on_to_earn_and_another_branch_differs():
    args = SimpleNamespace(plan="plans/drive.icarus", driver="crowd-lover", density="low", config=None, seed=3,
                           cycles=1500, probe=400, horizon=HORIZON)
    branching = Branching(args)
    run = branching.fresh()
    for _ in range(args.cycles):
        run.step()
    seen = watch_choices(run)
    for _ in range(args.probe):  # to the first choice between options whose branches part
        state, before = run.state(), len(seen)
        first = run.step().reward
        choices = [s for s in seen[before:] if len(s[1]) >= 2]
        if choices:
            break
    else:
        raise AssertionError("no choice between options in the probe")
    key, candidates, _, pick = choices[0]
    rewards = [first] + [run.step().reward for _ in range(HORIZON - 1)]
    assert branch_rewards(branching, state, key, pick.site.index, HORIZON) == rewards  # bit for bit
    others = [branch_rewards(branching, state, key, c.site.index, HORIZON) for c in candidates if c is not pick]
    assert others and all(other != rewards for other in others)


def test_the_discounted_return_is_the_sum_of_the_discounted_rewards():
    assert discounted([1.0, 2.0, 4.0], 0.5) == 1.0 + 0.5 * 2.0 + 0.25 * 4.0
    assert discounted([], 0.9) == 0.0


def test_the_report_branches_choices_and_prints_both_tables():
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks/option_rollouts.py"), "--driver", "airport",
                           "--seed", "5", "--cycles", "1500", "--probe", "300", "--every", "2", "--horizon", "40"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    branched = int(lines[0].split(": ")[1].split()[0])
    assert branched > 0
    assert "| option | applied | taken | value offered | return of its branch |" in lines
    [total] = [line for line in lines if line.startswith("| all | ")]
    assert int(total.split("|")[2]) == branched


def test_a_probe_that_branches_nothing_says_so():
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks/option_rollouts.py"), "--driver", "safe",
                           "--seed", "5", "--cycles", "100", "--probe", "5", "--every", "1000", "--horizon", "10"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode != 0 and "no choice between two or more options was branched" in done.stderr
    assert "Traceback" not in done.stderr
