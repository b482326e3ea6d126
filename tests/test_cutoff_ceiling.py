"""benchmarks/cutoff_ceiling.py: the cutoff-seeking policies choose as documented, what they take for a
cutoff is what the world counts as one, and the report reads a trained experiment's runs."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from cutoff_ceiling import PLAN, Cutter, Weaver, cuts_off  # noqa: E402


def option(callee, **bindings):
    return SimpleNamespace(site=SimpleNamespace(callee=callee), frame=SimpleNamespace(bindings=bindings))


CRUISE = option("Cruise")
INTO_GAP = option("move-left", **{"?closing": 0, "?gap": 0})  # nobody behind in the lane moved to
CUTOFF = option("move-left", **{"?closing": 5.0, "?gap": 120.0})
FAR_CUTOFF = option("move-left", **{"?closing": 5.0, "?gap": 800.0})
RIGHT_SLOWER_BEHIND = option("move-right", **{"?closing": -3.0, "?gap": 100.0})
RIGHT_FASTER_FAR = option("move-right", **{"?closing": 3.0, "?gap": 800.0})


def test_the_cutter_takes_a_cutoff_then_a_move_right_that_is_none_then_the_first_option():
    cutter = Cutter(300.0)
    assert cutter.choose(None, None, [CRUISE, INTO_GAP, CUTOFF]) is CUTOFF
    assert cutter.choose(None, None, [CRUISE, FAR_CUTOFF, RIGHT_SLOWER_BEHIND]) is RIGHT_SLOWER_BEHIND
    # a move right in front of a faster car farther back than G is no cutoff here, but still one to avoid
    assert cutter.choose(None, None, [CRUISE, INTO_GAP, RIGHT_FASTER_FAR]) is CRUISE
    assert Cutter(1000.0).choose(None, None, [CRUISE, FAR_CUTOFF]) is FAR_CUTOFF
    assert not cuts_off(CRUISE, 300.0) and not cuts_off(INTO_GAP, 300.0)


def test_the_weaver_changes_lanes_whenever_it_can_a_cutoff_first():
    weaver = Weaver(300.0)
    assert weaver.choose(None, None, [CRUISE, INTO_GAP, CUTOFF]) is CUTOFF
    assert weaver.choose(None, None, [CRUISE, INTO_GAP]) is INTO_GAP
    assert weaver.choose(None, None, [CRUISE]) is CRUISE


def test_what_the_cutter_takes_for_a_cutoff_is_what_the_world_counts():
    from icarus_lang import load
    from icarus_lang.experiments.worlds import build_world
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.freeway.run import Drive

    picked: list[bool] = []

    class Recording(Cutter):
        def choose(self, point, frame, candidates):
            choice = super().choose(point, frame, candidates)
            picked.append(cuts_off(choice, self.most_behind))
            return choice

    world = build_world("freeway", FreewaySettings().with_density("low"), 1)
    agent = Drive(load(ROOT / PLAN, world.vocabulary), world, chooser=Recording(300.0))
    both = 0
    for _ in range(4000):
        picked.clear()
        counted = agent.step().features["cutoff"] > 0
        assert any(picked) == counted, agent.cycle  # the skill's ?closing and ?gap are the metric's
        both += counted
    assert both > 5


def test_the_report_sets_the_policies_beside_the_trained_drivers_and_ten_times_the_reckless(tmp_path):
    columns = ["study", "density", "driver", "seed", "cutoffs", "lane_changes", "window_reward"]
    with open(tmp_path / "runs.csv", "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(columns)
        writer.writerow(["road-rage", "low", "reckless", 7, 4, 30, 1.5])
        writer.writerow(["road-rage", "low", "road-rage", 7, 6, 40, -6.0])
        writer.writerow(["road-rage", "low", "reckless", 8, 99, 99, 0.0])  # another seed: left out
        writer.writerow(["paper", "low", "reckless", 7, 99, 99, 0.0])  # the paper's skill: left out
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks/cutoff_ceiling.py"), "--seed", "7", "--runs", "1",
                           "--cycles", "1500", "--window", "1000", "--workers", "1", "--policies", "cutter-300",
                           "--trained", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert any(line.startswith("| trained reckless | 4 (4 / 4 / 4) | 1.00× | 30 ") for line in lines)
    assert any(line.startswith("| trained road-rage | 6 (6 / 6 / 6) | 1.50× | 40 ") for line in lines)
    assert any(line.startswith("| cutter-300 | ") for line in lines)
    assert lines[-1] == "ten times the trained reckless teenager's cutoffs: 40 a run"
    bad = subprocess.run([sys.executable, str(ROOT / "benchmarks/cutoff_ceiling.py"), "--policies", "nope"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode != 0 and "unknown policy 'nope'" in bad.stderr and "Traceback" not in bad.stderr
