"""``icarus train --tries K``: K seeds trained, the one earning the most of its own reward over the window kept."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time

from test_cli import DRIVE, ROOT, icarus, icarus_command
from test_world_cli import PLAN, ROOM, THRIFTY

from icarus_lang.freeway.features import FEATURES
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.train import Training
from icarus_lang.models import save_model
from icarus_lang.rewards import load_reward

AIRPORT = ROOT / "rewards" / "airport.toml"
CYCLES, WINDOW = 1500, 500


def window_reward(seed: int) -> tuple[float, Training]:
    """A freeway run trained by the library alone, and its reward per cycle over the last WINDOW cycles."""
    training = Training(DRIVE, reward=load_reward(AIRPORT, FEATURES), freeway=FreewaySettings(), seed=seed,
                        cycles=CYCLES, window=WINDOW)
    earned = 0.0
    while training.cycle < CYCLES:
        done = training.step()
        if training.cycle > CYCLES - WINDOW:
            earned += done.reward
    return earned / WINDOW, training


def printed_rewards(stdout: str) -> dict[int, str]:
    """The tries table's rows (the last table printed): seed -> its reward as printed."""
    table = re.split(r"\n\S.*, \d+ tries *\n", stdout)[-1]
    return {int(seed): reward for seed, reward in re.findall(r"│\s+(\d+) │\s+(\S+) │", table)}


def test_the_try_earning_most_of_its_own_reward_is_kept_as_its_own_run_would_save_it(tmp_path):
    result = icarus("train", str(DRIVE), "--reward", str(AIRPORT), "--iterations", str(CYCLES), "--window",
                    str(WINDOW), "--seed", "3", "--tries", "3", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    runs = {seed: window_reward(seed) for seed in (3, 4, 5)}
    best = max(runs, key=lambda seed: runs[seed][0])
    assert len({reward for reward, _ in runs.values()}) == 3  # distinct, so the choice is the reward's
    assert printed_rewards(result.stdout) == {seed: f"{reward:+.4f}" for seed, (reward, _) in runs.items()}
    kept = tmp_path / "models" / "airport-seeds3-5.json"
    expected = tmp_path / "expected.json"
    save_model(runs[best][1].model(), expected)
    assert kept.read_text() == expected.read_text()  # the model a single run of that seed saves
    assert json.loads(kept.read_text())["seed"] == best
    assert f"kept the try at seed {best}:" in result.stdout and "airport-seeds3-5.json" in result.stdout
    assert sorted(p.name for p in (tmp_path / "models").iterdir()) == sorted(
        f"airport-seeds3-5{suffix}" for suffix in (".json", ".state.json", ".choices.csv", ".curve.csv",
                                                  ".flips.csv", ".diagnostics.png"))
    assert result.stdout.count("learned values") == 1  # the report of the one kept, not of every try
    assert result.stderr.count("warning: exploration") == 1  # said by the first try, not again by each


def test_the_kept_model_resumes_as_its_own_seeds_run(tmp_path):
    out = tmp_path / "best.json"
    first = icarus("train", str(DRIVE), "--reward", str(AIRPORT), "--iterations", "1000", "--window", "300",
                   "--seed", "3", "--tries", "2", "--out", str(out), cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    seed = json.loads(out.read_text())["seed"]
    resumed = icarus("train", str(DRIVE), "--reward", str(AIRPORT), "--iterations", "1500", "--window", "300",
                     "--resume", str(out), cwd=tmp_path)
    straight = icarus("train", str(DRIVE), "--reward", str(AIRPORT), "--iterations", "1500", "--window", "300",
                      "--seed", str(seed), "--out", str(tmp_path / "straight.json"), cwd=tmp_path)
    assert resumed.returncode == 0 and straight.returncode == 0, resumed.stderr + straight.stderr
    assert out.read_text() == (tmp_path / "straight.json").read_text()  # its checkpoint came with it: exact


def test_a_failed_try_is_said_and_skipped_and_its_files_kept(tmp_path):
    (tmp_path / "bad.py").write_text(f"import sys\nsys.path.insert(0, {str(ROOM)!r})\nfrom room import Room\n\n\n"
                                     "class Bad(Room):\n    def advance(self):\n"
                                     "        if self.seed == 1 and self.minute == 30:\n"
                                     "            raise RuntimeError('boom')\n        super().advance()\n\n\n"
                                     "def bad(seed=0):\n    world = Bad(seed)\n    world.seed = seed\n"
                                     "    return world\n")
    out = tmp_path / "b.json"
    result = icarus("train", PLAN, "--world", "bad.py:bad", "--reward", THRIFTY, "--iterations", "600",
                    "--checkpoint", "20", "--tries", "3", "--out", str(out), cwd=tmp_path)
    assert result.returncode == 0 and "Traceback" not in result.stderr, result.stderr
    assert "the world failed in cycle 31: RuntimeError: boom" in result.stderr
    said = " ".join(result.stderr.split())
    assert f"1 of the 3 tries failed (seed 1): what it saved is kept ({tmp_path / 'b.try-seed1.json'})" in said
    rows = printed_rewards(result.stdout)
    assert rows[1] == "failed" and set(rows) == {0, 1, 2}
    assert json.loads(out.read_text())["seed"] == max((0, 2), key=lambda seed: float(rows[seed]))
    assert json.loads((tmp_path / "b.try-seed1.json").read_text())["cycles"] == 20  # what the failed try saved
    assert not (tmp_path / "b.try-seed0.json").exists() and not (tmp_path / "b.try-seed2.json").exists()


def test_a_try_whose_world_cannot_be_built_is_skipped(tmp_path):
    (tmp_path / "picky.py").write_text(f"import sys\nsys.path.insert(0, {str(ROOM)!r})\nfrom room import Room\n\n\n"
                                       "def picky(seed=0):\n    if seed == 1:\n"
                                       "        raise ValueError('no room at seed 1')\n    return Room(seed)\n")
    result = icarus("train", PLAN, "--world", "picky.py:picky", "--reward", THRIFTY, "--iterations", "300",
                    "--tries", "3", "--out", "p.json", cwd=tmp_path)
    said = " ".join(result.stderr.split())
    assert result.returncode == 0 and "Traceback" not in said, said
    assert "try 2 (seed 1):" in said and "no room at seed 1" in said
    assert "1 of the 3 tries failed (seed 1): it saved no model" in said
    assert printed_rewards(result.stdout)[1] == "failed"
    assert sorted(p.name for p in tmp_path.glob("p.*json")) == ["p.json", "p.state.json"]


def test_tries_that_tie_keep_the_lowest_seed(tmp_path):
    (tmp_path / "flat.py").write_text("import icarus_lang\n\n\ndef flat(seed=0):\n    world = icarus_lang.World()\n"
                                      "    world.add_action('wait', lambda: None)\n    world.add_action('nap', lambda: None)\n"
                                      "    world.add_feature('calm', lambda: 1.0)\n    return world\n")
    (tmp_path / "rest.icarus").write_text("Rest ()\n  :means [ wait()\n           nap() ]\n")
    (tmp_path / "calm.toml").write_text("[weights]\ncalm = 1.0\n")
    result = icarus("train", "rest.icarus", "--world", "flat.py:flat", "--reward", "calm.toml", "--iterations", "200",
                    "--window", "100", "--seed", "6", "--tries", "3", "--out", "r.json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert printed_rewards(result.stdout) == {6: "+1.0000", 7: "+1.0000", 8: "+1.0000"}  # every try the same
    assert json.loads((tmp_path / "r.json").read_text())["seed"] == 6


def test_every_try_failing_keeps_no_model_and_exits_non_zero(tmp_path):
    (tmp_path / "bad.py").write_text(f"import sys\nsys.path.insert(0, {str(ROOM)!r})\nfrom room import Room\n\n\n"
                                     "class Bad(Room):\n    def advance(self):\n        raise RuntimeError('boom')\n")
    result = icarus("train", PLAN, "--world", "bad.py:Bad", "--reward", THRIFTY, "--iterations", "100",
                    "--tries", "2", "--out", "b.json", cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "every one of the 2 tries failed (seeds 0-1): no model kept" in " ".join(result.stderr.split())
    assert not (tmp_path / "b.json").exists()


def test_tries_in_a_gymnasium_env_keep_the_best(tmp_path):
    result = icarus("train", str(ROOT / "plans" / "cartpole.icarus"), "--env", "CartPole-v1", "--binding",
                    str(ROOT / "bindings" / "cartpole.toml"), "--iterations", "600", "--window", "300",
                    "--tries", "2", "--seed", "4", "--out", "pole.json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    rows = {seed: float(reward) for seed, reward in printed_rewards(result.stdout).items()}
    assert set(rows) == {4, 5}
    assert json.loads((tmp_path / "pole.json").read_text())["seed"] == max(rows, key=rows.get)
    assert "mean episode return" in result.stdout


def test_tries_with_resume_is_refused(tmp_path):
    result = icarus("train", str(DRIVE), "--reward", str(AIRPORT), "--tries", "2", "--resume", "m.json",
                    cwd=tmp_path)
    assert result.returncode == 2 and "--tries 2 trains new runs and --resume continues one" in result.stderr
    assert "Traceback" not in result.stderr


def test_ctrl_c_keeps_every_try_where_it_trained(tmp_path):
    out = tmp_path / "t.json"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    process = subprocess.Popen([icarus_command(), "train", str(DRIVE), "--reward", str(AIRPORT), "--iterations",
                                "3000", "--window", "500", "--checkpoint", "500", "--tries", "3", "--out", str(out)],
                               cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    second = tmp_path / "t.try-seed1.json"
    deadline = time.monotonic() + 120  # interrupt once the second try has saved, however slow the start-up
    while not second.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert second.exists(), "the second try never wrote its first checkpoint"
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    err = " ".join(err.split())
    assert process.returncode == 130 and "Traceback" not in err, err
    assert f"interrupted: the best try that finished (seed 0) is kept in {tmp_path / 't.try-seed0.json'}" in err
    assert json.loads((tmp_path / "t.try-seed0.json").read_text())["cycles"] == 3000
    assert 0 < json.loads(second.read_text())["cycles"] < 3000 and not out.exists()
