"""SHARSHA against DQN and PPO (benchmarks/baselines.py): the runs are measured as an experiment's are."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from icarus_lang.envs.freeway_env import FreewayEnv
from icarus_lang.experiments.baselines import BaselineJob, Recording, _settings, cycles_to_90, run
from icarus_lang.experiments.protocol import Job
from icarus_lang.experiments.runner import run_job
from icarus_lang.experiments.summary import runs_csv

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "benchmarks" / "baselines.py"


def test_cycles_to_90_is_where_the_curve_first_closes_ninety_percent_of_the_gap():
    # From -10 to a final -1: the target is -10 + 0.9 * 9 = -1.9, first met by the fourth block.
    assert cycles_to_90([-10, -5, -2, -1.5, -1], -1.0, 1000) == 4000
    assert cycles_to_90([-1, -3, -2], -2.0, 500) == 500  # never better than its start: reached at once
    assert cycles_to_90([0.0, 0.5, 0.95], 1.0, 100) == 300  # the target 0.9 is first met by the third block
    assert cycles_to_90([], 0.0, 100) == 0


def test_the_recording_agrees_with_the_envs_own_metrics_and_reward():
    env = FreewayEnv(reward=ROOT / "rewards" / "safe.toml", max_cycles=300)
    env.reset(seed=5)
    recording = Recording(cycles=300, window=300, block=100)
    actions = np.random.default_rng(0).integers(0, 6, 300)
    total, info = 0.0, {}
    for action in actions:
        _, reward, _, _, info = env.step(int(action))
        recording.record(env.world, info["features"], reward)
        total += reward
    assert recording.metrics.summary() == info["metrics"]
    assert recording.reward_sum == pytest.approx(total)
    assert len(recording.curve) == 3
    assert sum(recording.curve) * 100 == pytest.approx(total)


def test_a_sharsha_run_measures_what_the_experiments_run_of_the_same_job_measures():
    job = BaselineJob("sharsha", "goldfish", "low", 4, cycles=1500, window=600, block=500)
    mine = run(job, ROOT)
    theirs = run_job(Job("paper", "plans/drive.icarus", "rewards/goldfish.toml", "goldfish", "low", 4, 1500, 600),
                     str(ROOT))
    assert mine["metrics"] == theirs["metrics"]
    assert mine["window_reward"] == pytest.approx(theirs["window_reward"])
    assert mine["reward_mean"] == pytest.approx(theirs["reward_mean"])
    assert len(mine["curve"]) == 3
    assert mine["collisions_window"] <= mine["collisions_training"]


def test_the_flat_learners_first_traffic_is_the_skills():
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    make = lambda: FreewayEnv(reward=ROOT / "rewards" / "safe.toml", settings=_settings("low"))  # noqa: E731
    model = sb3.DQN("MlpPolicy", DummyVecEnv([make]), seed=3001, device="cpu")
    first = model.env.reset()[0]
    assert np.array_equal(first, make().reset(seed=3001)[0])


@pytest.mark.parametrize("learner", ["dqn", "ppo"])
def test_a_flat_run_drives_exactly_its_budget(learner, tmp_path, monkeypatch):
    pytest.importorskip("stable_baselines3")
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where SB3's own logger would make its folder
    # PPO collects 2,048 cycles a rollout by default: the run still stops at 300.
    result = run(BaselineJob(learner, "safe", "low", 1, cycles=300, window=200, block=100), ROOT)
    assert list(tmp_path.iterdir()) == []
    assert len(result["curve"]) == 3
    assert result["metrics"]["lane_left"] + result["metrics"]["lane_center"] + result["metrics"]["lane_right"] == \
        pytest.approx(1.0)
    assert result["collisions_window"] <= result["collisions_training"]


def test_the_command_writes_each_learners_runs_in_the_experiments_columns(tmp_path):
    pytest.importorskip("stable_baselines3")
    command = [sys.executable, str(SCRIPT), "--cycles", "300", "--window", "200", "--block", "100",
               "--drivers", "safe,reckless", "--densities", "low", "--seeds", "7", "--out", str(tmp_path)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    header = runs_csv([]).splitlines()[0].split(",")
    for learner in ("sharsha", "dqn-default", "ppo-default"):
        with open(tmp_path / learner / "runs.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        assert list(rows[0]) == header
        assert sorted(r["driver"] for r in rows) == ["reckless", "safe"]
        assert all(r["cycles"] == "300" and r["window"] == "200" for r in rows)
    assert (tmp_path / "curves-low.png").read_bytes()[:4] == b"\x89PNG"
    table = (tmp_path / "table.md").read_text()
    assert table.count("| low |") == 6 and table == done.stdout
    saved = json.loads((tmp_path / "runs" / "ppo-default" / "low" / "safe" / "seed7-300.json").read_text())
    assert not math.isnan(saved["window_reward"])
    again = subprocess.run(command, capture_output=True, text=True, timeout=600)  # every run saved: none rerun
    assert again.returncode == 0 and "cycles," not in again.stderr and again.stdout == done.stdout


def test_without_the_extra_the_command_says_how_to_install_it(tmp_path):
    blocked = tmp_path / "stable_baselines3"
    blocked.mkdir()
    (blocked / "__init__.py").write_text("raise ImportError('not installed')\n")
    done = subprocess.run([sys.executable, str(SCRIPT), "--cycles", "10", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin"},
                          timeout=120)
    assert done.returncode == 2
    assert "[baselines] extra" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()


def test_sharshas_runs_are_made_again_with_other_learner_settings_and_named_by_a_config(tmp_path):
    config = tmp_path / "slow.toml"
    config.write_text("[learner]\nalpha = { start = 0.01, end = 0.001, cycles = 32000 }\n")
    command = [sys.executable, str(SCRIPT), "--learners", "sharsha", "--drivers", "safe", "--densities", "low",
               "--seeds", "7", "--cycles", "300", "--window", "200", "--block", "100", "--out", str(tmp_path / "out")]
    first = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    saved = tmp_path / "out" / "runs" / "sharsha" / "low" / "safe" / "seed7-300.json"
    assert json.loads(saved.read_text())["learner_settings"]["alpha"]["start"] == 0.03  # today's default
    again = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "[1/1]" not in again.stderr  # the same settings: reused
    data = json.loads(saved.read_text())
    data["learner_settings"]["alpha"]["start"] = 0.1  # as if saved under another default
    saved.write_text(json.dumps(data))
    stale = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert stale.returncode == 0 and "[1/1]" in stale.stderr  # made again
    # Saved by its training, a run measured over another window is not the run asked for: not reported as it,
    # and made again (measured over the window asked for) where runs are made.
    other = [*command[:command.index("--window")], "--window", "100", *command[command.index("--window") + 2:]]
    refused = subprocess.run([*other, "--report-only"], capture_output=True, text=True, timeout=300)
    assert refused.returncode == 1 and "--window 100" in refused.stderr, refused.stderr
    remade = subprocess.run(other, capture_output=True, text=True, timeout=300)
    assert remade.returncode == 0 and "over the last 100" in remade.stderr, remade.stderr
    assert json.loads(saved.read_text())["job"]["window"] == 100
    configured = subprocess.run([*command, "--config", str(config)], capture_output=True, text=True, timeout=300)
    assert configured.returncode == 0, configured.stderr
    run = tmp_path / "out" / "runs" / "sharsha-slow" / "low" / "safe" / "seed7-300.json"
    assert json.loads(run.read_text())["learner_settings"]["alpha"]["start"] == 0.01
    assert (tmp_path / "out" / "sharsha-slow" / "runs.csv").is_file()  # its own learner in the report
    bad = subprocess.run([*command, "--config", str(tmp_path / "missing.toml")], capture_output=True, text=True,
                         timeout=300)
    assert bad.returncode == 2 and "--config" in bad.stderr


def test_report_only_without_matching_runs_says_which_runs_there_are(tmp_path, capsys):
    from conftest import benchmark

    baselines = benchmark("baselines")
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "sharsha-safe-low-seed3000-3000.json").write_text("{}")
    status = baselines.main(["--report-only", "--learners", "sharsha", "--drivers", "safe", "--densities", "low",
                             "--seeds", "3000", "--cycles", "2000", "--out", str(tmp_path)])
    message = capsys.readouterr().err
    assert status != 0 and "no runs saved to report for these learners, drivers, seeds, --cycles 2000, --window 20000" in message
    assert f"{tmp_path / 'runs'} holds 1 other run (" in message and "sharsha-safe-low-seed3000-3000.json" in message
