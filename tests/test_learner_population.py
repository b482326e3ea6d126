"""benchmarks/learner_population.py: learners taking turns within one run, the best kept."""

from __future__ import annotations

import csv
import subprocess
import sys

import pytest
from conftest import benchmark
from test_cli import DRIVE, ROOT

from icarus_lang import agent
from icarus_lang.freeway.features import FEATURES
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.train import Training
from icarus_lang.rewards import load_reward

probe = benchmark("learner_population")
CROWD_LOVER = load_reward(ROOT / "rewards" / "crowd-lover.toml", FEATURES)


def train(cycles: int, population: dict | None, monkeypatch) -> Training:
    if population is not None:
        for name, value in population.items():
            monkeypatch.setattr(probe.Population, name, value)
        monkeypatch.setattr(agent, "Learner", probe.Population)
    training = Training(DRIVE, reward=CROWD_LOVER, freeway=FreewaySettings().with_density("high"), seed=3,
                        cycles=cycles, diagnostics=None)
    for _ in range(cycles):
        training.step()
    return training


def weights(functions: dict) -> dict:
    return {key: list(vf.weights) for key, vf in functions.items()}


def test_one_member_is_sharsha_as_it_is(monkeypatch):
    plain = train(500, None, monkeypatch).model()
    alone = train(500, {"members": 1}, monkeypatch)
    assert isinstance(alone.learner, probe.Population)
    assert weights(alone.model().functions) == weights(plain.functions)


def test_members_take_turns_and_the_one_credited_most_drives_on_alone(monkeypatch):
    block, settle = 50, 10
    setting = {"members": 2, "block": block, "credit_from": 0, "select_at": 300, "settle": settle}
    training = train(300, setting, monkeypatch)
    learner = training.learner
    first, second = (functions for functions, _ in learner.sets)
    assert first and second and first is not second  # both drove the skill and learned, each its own
    # Six blocks, three each; a block's settling cycles are not credited, nor its last action, whose reward
    # comes in the next block, so each block credits block - settle - 1 rewards.
    assert learner.counts == [3 * (block - settle - 1)] * 2
    kept = max((0, 1), key=learner.mean_credited)
    assert learner.selected and learner.active == kept and learner.functions is learner.sets[kept][0]
    assert learner.mean_credited(kept) >= learner.mean_credited(1 - kept)
    other = weights(learner.sets[1 - kept][0])
    assert all(vf.trace is None for vf in learner.sets[1 - kept][0].values())  # its traces ended at hand-over
    training.model()  # saves and restores the learner's state, as a checkpoint does: the encoder it makes is kept
    assert learner.sets[kept] == (learner.functions, learner.encoder)
    assert learner.encoder.functions is learner.functions
    for _ in range(100):
        training.step()
    assert weights(learner.sets[1 - kept][0]) == other  # the member not kept learns no more
    assert learner.counts == [3 * (block - settle - 1)] * 2


@pytest.mark.parametrize("argv, said", [(["--members", "0", "experiment"], "--settle less than --block"),
                                        (["--block", "100", "--settle", "100", "experiment"], "--settle less than --block"),
                                        (["train", "plans/drive.icarus"], "the probe runs icarus experiment")])
def test_the_probe_refuses_settings_it_cannot_run(argv, said, capsys):
    with pytest.raises(SystemExit) as stopped:
        probe.main(argv)
    assert stopped.value.code == 2
    assert said in capsys.readouterr().err


def test_the_probe_runs_an_experiment_with_its_learner_and_never_reuses_sharshas_runs(tmp_path):
    """Into one folder: SHARSHA's run, then the probe's, which must be made again and differ."""
    out = tmp_path / "population"
    experiment = ["experiment", "--drivers", "airport", "--densities", "low", "--runs", "1", "--cycles", "400",
                  "--window", "200", "--no-road-rage", "--no-fixed-policies", "--out", str(out)]
    plain = subprocess.run([sys.executable, "-m", "icarus_lang", *experiment], capture_output=True, text=True,
                           cwd=ROOT, timeout=600)
    assert plain.returncode == 0, plain.stderr
    (sharsha,) = csv.DictReader((out / "runs.csv").open())
    result = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "learner_population.py"), "--block", "100",
                             "--settle", "10", "--from", "0", "--select-at", "200", *experiment],
                            capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "1 runs made" in result.stdout or "1 run made" in result.stdout, result.stdout
    (row,) = csv.DictReader((out / "runs.csv").open())
    assert (row["driver"], row["cycles"], row["window"]) == ("airport", "400", "200")
    assert row["window_reward"] != sharsha["window_reward"]  # the workers ran the population, not SHARSHA
