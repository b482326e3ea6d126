"""Exact resume: a training run stopped at a checkpoint (or by kill -9, or Ctrl-C) and resumed is,
bit for bit, the run never stopped: the same model file, the same metrics, the same state.

The reference is one uninterrupted run per density; everything is compared as a user sees it
(the model file, the behaviour reported) plus the checkpoint a further resume would start from.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest
from click.testing import CliRunner
from test_cli import DRIVE, ROOT, icarus, icarus_command

from icarus_lang import checkpoint, cli
from icarus_lang.freeway.features import FEATURES, Metrics
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.run import RECORDED_FEATURES
from icarus_lang.freeway.train import Training
from icarus_lang.learning.diagnostics_report import continued
from icarus_lang.learning.settings import SharshaSettings
from icarus_lang.models import load_diagnostics, save_diagnostics, save_model
from icarus_lang.rewards import load_reward

REWARD = ROOT / "rewards" / "safe.toml"
SEED, CYCLES, WINDOW, EVERY = 3, 3000, 2000, 500


def other_warnings(output: str) -> list[str]:
    """Warnings about the resume itself (short runs also get warnings about exploration and choice points)."""
    return [line for line in output.splitlines() if line.startswith("warning") and "checkpoint" in line]


def training(density: str, cycles: int, state: dict | None = None, plan=DRIVE, window: int = WINDOW) -> Training:
    reward = load_reward(REWARD, FEATURES)
    return Training(str(plan), reward=reward, freeway=FreewaySettings().with_density(density), seed=SEED, cycles=cycles,
                    window=window, state=state)


def identity(density: str, plan=DRIVE) -> dict:
    return checkpoint.identity(str(plan), load_reward(REWARD, FEATURES), FreewaySettings().with_density(density),
                               SharshaSettings(), SEED)


def run_to(run: Training, end: int, saves=None) -> Training:
    """Step to cycle ``end``; at every EVERY cycles call ``saves(run)``, as ``icarus train`` checkpoints."""
    while run.cycle < end:
        run.step()
        if saves is not None and run.cycle % EVERY == 0:
            saves(run)
    return run


def outcome(run: Training, density: str) -> dict:
    """What the run leaves: its model file, its metrics, and the checkpoint a resume would continue from."""
    return {"model": run.model().to_json(), "metrics": run.drive.metrics.summary(),
            "state": json.loads(json.dumps(checkpoint.capture(run, identity(density))))}


@pytest.fixture(scope="module")
def reference():
    """One uninterrupted run of CYCLES per density, never saved before its end."""
    return {density: outcome(run_to(training(density, CYCLES), CYCLES), density) for density in ("low", "high")}


@pytest.mark.parametrize("density", ["low", "high"])  # high: MOBIL's lane changes, lane-change caches, contacts
def test_half_a_run_resumed_for_the_other_half_is_the_whole_run(reference, density, tmp_path):
    """The issue's reproducer at small scale: 1,500 cycles, then --resume to 3,000, against 3,000 in one run.

    The first run's metrics window (all its 1,500 cycles) is not the whole run's (the last 2,000), so the
    resumed run must measure from cycle 1,000, behind its checkpoint; the first run saved its model and
    checkpoint every 500 cycles, and saving must not change what it learns.
    """
    ident = identity(density)

    def saves(run):
        checkpoint.save_state(run, ident, tmp_path / f"{run.cycle}.state.json")
        save_model(run.model(), tmp_path / "model.json")

    run_to(training(density, CYCLES // 2), CYCLES // 2, saves)
    resumed = run_to(training(density, CYCLES, checkpoint.load_state(tmp_path / f"{CYCLES // 2}.state.json")),
                     CYCLES, saves)
    expected = reference[density]
    assert expected["metrics"]["cycles"] == WINDOW
    if density == "high":  # traffic changed lanes after the checkpoint: MOBIL's decisions were resumed too
        halfway = checkpoint.load_state(tmp_path / f"{CYCLES // 2}.state.json")["world"]["lane"]
        assert halfway != expected["state"]["world"]["lane"]
    # The diagnostics of the first run counted its own window (all its cycles), so the resumed run's start afresh;
    # everything else is the whole run's state.
    assert not resumed.diagnostics_restored
    found = outcome(resumed, density)
    assert found["state"].pop("diagnostics") != expected["state"]["diagnostics"]
    assert found == {**expected, "state": {k: v for k, v in expected["state"].items() if k != "diagnostics"}}
    # From a later checkpoint too: any of them continues to the same end. Its diagnostics began at the first
    # resume, so they too start afresh (and icarus train joins them to those beside the model).
    late = run_to(training(density, CYCLES, checkpoint.load_state(tmp_path / f"{CYCLES - EVERY}.state.json")), CYCLES)
    assert not late.diagnostics_restored
    found = outcome(late, density)
    found["state"].pop("diagnostics")
    assert found == {**expected, "state": {k: v for k, v in expected["state"].items() if k != "diagnostics"}}


def test_a_run_killed_with_sigkill_after_a_checkpoint_resumes_to_the_same_model(reference, tmp_path):
    """A real ``icarus train`` process, killed with SIGKILL once a checkpoint exists, then the same command
    with --resume: the model file, its metrics and the final checkpoint are the uninterrupted run's."""
    out = tmp_path / "killed.json"
    command = ["train", str(DRIVE), "--reward", str(REWARD), "--density", "high", "--seed", str(SEED),
               "--iterations", str(CYCLES), "--window", str(WINDOW), "--checkpoint", str(EVERY), "--out", str(out)]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    process = subprocess.Popen([icarus_command(), *command], cwd=tmp_path, env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    state_file = checkpoint.state_path(out)
    deadline = time.monotonic() + 120
    while not state_file.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    process.kill()
    assert process.wait(timeout=30) == -signal.SIGKILL, "the run ended before it could be killed"
    reached = json.loads(state_file.read_text())["cycles"]
    assert 0 < reached < CYCLES and reached % EVERY == 0
    result = icarus(*command, "--resume", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert not other_warnings(result.stderr)
    assert (f"resuming exactly from {state_file} at cycle {reached:,}: the run goes on as one uninterrupted run "
            "would") in " ".join(result.stderr.split())
    expected = reference["high"]
    assert json.loads(out.read_text()) == expected["model"]
    assert json.loads(state_file.read_text()) == expected["state"]
    # The report printed is the uninterrupted run's: its counts, over the last WINDOW cycles.
    assert f"behaviour over the last {WINDOW:,} cycles" in result.stdout
    assert not list(tmp_path.glob(".*.tmp"))  # what a kill mid-write left, the resumed run removed


def test_ctrl_c_between_checkpoints_saves_a_whole_cycle_and_resumes_exactly(reference, tmp_path):
    """SIGINT takes effect at the end of the cycle under way: what is saved is a consistent state."""
    out = tmp_path / "stopped.json"
    command = ["train", str(DRIVE), "--reward", str(REWARD), "--density", "low", "--seed", str(SEED),
               "--iterations", str(CYCLES), "--window", str(WINDOW), "--checkpoint", str(EVERY), "--out", str(out)]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    process = subprocess.Popen([icarus_command(), *command], cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not checkpoint.state_path(out).exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)  # until the training loop is under way
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in err, err
    reached = json.loads(out.read_text())["cycles"]
    assert json.loads(checkpoint.state_path(out).read_text())["cycles"] == reached
    assert 0 < reached < CYCLES
    result = icarus(*command, "--resume", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(out.read_text()) == reference["low"]["model"]
    # The diagnostics go on from those saved at the interruption: every choice counted once, in training
    # and in the window, as by the run never stopped.
    whole = run_to(training("low", CYCLES), CYCLES).report()
    assert load_diagnostics(out).choices == whole.choices
    assert {r.first_cycle for r in whole.choices if r.period == "window"} == {CYCLES - WINDOW + 1}
    # The curve's bins and the flip sample too: the checkpoint holds the diagnostics' whole state.
    save_diagnostics(whole, tmp_path / "whole.json")
    assert load_diagnostics(out) == load_diagnostics(tmp_path / "whole.json")
    assert "diagnostics" not in result.stderr


SEQUENCE_PLAN = """
; A sequence that is always evaluated: its position at a checkpoint decides the next actions.
Top ()
  :objective [ sequence [ accelerate() cruise() decelerate() ]
               Choose() ]
Choose () :means [ cruise() accelerate() decelerate() ]
"""


def test_a_sequence_resumes_at_the_step_it_reached(tmp_path):
    plan = tmp_path / "sequence.icarus"
    plan.write_text(SEQUENCE_PLAN)
    whole = run_to(training("low", 600, plan=plan, window=600), 600)
    first = run_to(training("low", 600, plan=plan, window=600), 301)
    saved = json.loads(json.dumps(checkpoint.capture(first, identity("low", plan))))
    positions = saved["interpreter"]["sequences"]
    assert list(positions.values()) == [[1, 301]], positions  # mid-sequence: a restart would change the actions
    resumed = run_to(training("low", 600, state=saved, plan=plan, window=600), 600)
    assert resumed.model().to_json() == whole.model().to_json()
    assert resumed.drive.metrics.summary() == whole.drive.metrics.summary()


def test_the_metrics_history_keeps_every_feature_the_metrics_read():
    """A checkpoint keeps RECORDED_FEATURES of each cycle, from which a resumed run replays its metrics."""
    read = set()

    class Spy(dict):
        def __getitem__(self, name):
            read.add(name)
            return dict.__getitem__(self, name)

    features = Spy({name: 1.0 for name in FEATURES})
    Metrics().record("accelerate", features, 1, 100.0)
    assert read == set(RECORDED_FEATURES)


@pytest.fixture
def small(tmp_path):
    """A model trained 200 cycles with its checkpoint beside it, and a way to run ``icarus train`` on it."""
    runner = CliRunner()

    def train(*args):
        return runner.invoke(cli.main, ["train", str(DRIVE), "--reward", str(REWARD), "--window", "100", *args],
                             catch_exceptions=False)

    model = tmp_path / "small.json"
    result = train("--iterations", "200", "--out", str(model))
    assert result.exit_code == 0, result.output
    return model, train


def test_resume_without_out_writes_back_to_the_resumed_model(small, tmp_path, monkeypatch):
    model, train = small
    monkeypatch.chdir(tmp_path)
    left = [tmp_path / f".{model.name}.x1y2.tmp", tmp_path / f".{checkpoint.state_path(model).name}.x1y2.tmp"]
    for path in left:  # as a run killed mid-write leaves them
        path.write_text("{half a fi")
    result = train("--iterations", "300", "--resume", str(model))
    assert result.exit_code == 0, result.output
    assert json.loads(model.read_text())["cycles"] == 300
    assert json.loads(checkpoint.state_path(model).read_text())["cycles"] == 300
    assert not (tmp_path / "models").exists()
    assert not any(path.exists() for path in left)


def test_resume_refuses_what_cannot_be_resumed_exactly(small):
    model, train = small
    result = train("--iterations", "200", "--resume", str(model))
    assert result.exit_code == 1 and "has trained 200 cycles already" in result.output
    # The checkpoint kept the behaviour of cycles 100-200 (its window): one of 200 ending at 250 needs cycle 50.
    result = train("--iterations", "250", "--window", "200", "--resume", str(model))
    assert result.exit_code == 1 and "can hold at most 150 cycles" in result.output
    state = checkpoint.state_path(model)
    state.write_text("{broken")
    result = train("--iterations", "300", "--resume", str(model))
    assert result.exit_code == 1 and "not an icarus training checkpoint" in result.output and "Traceback" not in result.output


def test_resume_without_a_matching_checkpoint_trains_the_values_on_in_a_new_world(small, tmp_path):
    model, train = small
    other = tmp_path / "other.json"
    result = train("--iterations", "300", "--density", "high", "--resume", str(model), "--out", str(other))
    assert result.exit_code == 0, result.output
    assert "freeway.density: 25.0 (checkpoint: 8.0)" in result.output and "new run of the world" in result.output
    assert json.loads(other.read_text())["cycles"] == 300
    checkpoint.state_path(model).unlink()  # a model alone still loads: to run, to show, to train on
    result = train("--iterations", "300", "--resume", str(model), "--out", str(other))
    assert result.exit_code == 0 and "no checkpoint" in result.output
    result = CliRunner().invoke(cli.main, ["show", str(DRIVE), "--model", str(model)])
    assert result.exit_code == 0 and "value = " in result.output


def test_a_checkpoint_without_its_model_resumes_the_run(small, tmp_path):
    """Killed between writing its first checkpoint and its first model, a run leaves only the checkpoint."""
    model, train = small
    model.unlink()
    result = train("--iterations", "300", "--density", "high", "--resume", str(model))
    assert result.exit_code == 1 and "model beside it is missing" in result.output and "freeway.density" in result.output
    result = train("--iterations", "300", "--resume", str(model))
    assert result.exit_code == 0, result.output
    assert not other_warnings(result.output)
    whole = tmp_path / "whole.json"
    assert train("--iterations", "300", "--out", str(whole)).exit_code == 0
    assert json.loads(model.read_text()) == json.loads(whole.read_text())
    result = train("--iterations", "400", "--resume", str(model.with_name("missing.json")))
    assert result.exit_code == 1 and "no such model, nor a checkpoint" in result.output


def test_leftovers_of_every_file_beside_a_model_are_removed(tmp_path):
    from icarus_lang.checkpoint import remove_leftovers

    names = [".m.json.abc.tmp", ".m.state.json.def.tmp", ".m.flips.csv.ghi.tmp", ".m.diagnostics.png.jkl.tmp"]
    for name in [*names, ".other.json.x.tmp", "m.json"]:
        (tmp_path / name).write_text("x")
    remove_leftovers(tmp_path / "m.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".other.json.x.tmp", "m.json"]


def test_resume_trains_on_in_the_freeway_the_model_was_trained_in(tmp_path):
    """Without --density, --config or --seed, --resume continues the run at its own density and seed, exactly."""
    runner = CliRunner()

    def train(*args):
        return runner.invoke(cli.main, ["train", str(DRIVE), "--reward", str(REWARD), "--window", "100", *args],
                             catch_exceptions=False)

    model, whole = tmp_path / "dense.json", tmp_path / "whole.json"
    assert train("--iterations", "200", "--density", "30", "--seed", "6", "--out", str(model)).exit_code == 0
    result = train("--iterations", "300", "--resume", str(model))  # its density and its seed
    assert result.exit_code == 0, result.output
    assert not other_warnings(result.output) and "new run of the world" not in result.output
    assert train("--iterations", "300", "--density", "30", "--seed", "6", "--out", str(whole)).exit_code == 0
    assert json.loads(model.read_text()) == json.loads(whole.read_text())
    other = tmp_path / "other.json"
    result = train("--iterations", "400", "--density", "low", "--resume", str(model), "--out", str(other))
    assert result.exit_code == 0 and "freeway.density: 8.0 (checkpoint: 30.0)" in result.output


def test_diagnostics_resumed_from_a_checkpoint_are_the_run_never_stopped():
    """Stopped in the window's middle and between two points of the curve: the diagnostics the checkpoint
    holds go on as those of the run never stopped, choice counts, curve bins and the flip sample alike."""
    whole = run_to(training("low", CYCLES), CYCLES).report()
    first = run_to(training("low", CYCLES), 2230)
    state = json.loads(json.dumps(checkpoint.capture(first, identity("low"))))
    resumed = training("low", CYCLES, state)
    assert resumed.diagnostics_restored
    report = run_to(resumed, CYCLES).report()
    assert report == whole and any(r.window for r in whole.flips)


def test_a_checkpoint_without_diagnostics_joins_those_saved_beside_the_model():
    """A checkpoint of an older icarus (no diagnostics in it), or with another window: the resumed run's
    diagnostics start at the resume, and joined to the saved ones add up to the whole run's choices."""
    whole = run_to(training("low", CYCLES), CYCLES).report()
    first = run_to(training("low", CYCLES), 2000)
    state = json.loads(json.dumps(checkpoint.capture(first, identity("low"))))
    del state["diagnostics"]
    resumed = training("low", CYCLES, state)
    assert not resumed.diagnostics_restored
    run_to(resumed, CYCLES)
    joined = continued(first.report(), resumed.report(), CYCLES - WINDOW + 1)
    assert joined.choices == whole.choices
    assert [r.cycle for r in joined.curve] == [r.cycle for r in whole.curve]
    assert continued(None, resumed.report(), CYCLES - WINDOW + 1) == resumed.report()
    state = json.loads(json.dumps(checkpoint.capture(first, identity("low"))))
    assert not training("low", CYCLES, state, window=WINDOW - 100).diagnostics_restored  # the window moved


def _full(diagnostics: dict) -> dict:
    """The first choice point whose flip sample is full."""
    return next(p for p in diagnostics["points"] if p["w"] is not None)


@pytest.mark.parametrize("damage", [
    lambda d: d["points"].pop(), lambda d: d.update(counts=[[1, 2]]), lambda d: d.pop("curve"),
    lambda d: d["points"][0].update(met="many"), lambda d: d.clear(),
    # Values of the right kinds that would stop the run later, or make its diagnostics quietly another's:
    lambda d: _full(d).update(w=0.0), lambda d: _full(d).update(w=1e-320), lambda d: _full(d).update(w=1.0),
    lambda d: _full(d).update(w=None), lambda d: _full(d).update(due=_full(d)["met"]),
    lambda d: _full(d).update(met=_full(d)["met"] + 10**6), lambda d: _full(d)["sample"].pop(),
    lambda d: _full(d)["sample"][0].update(last=9), lambda d: d.update(due=d["cycles"]),
    lambda d: d.update(due=d["due"] + 1), lambda d: d.update(window_base=None), lambda d: d["rewards"].pop(),
    lambda d: d.update(cycles=d["cycles"] + 1)])
def test_malformed_diagnostics_in_a_checkpoint_are_a_clear_error(damage):
    from icarus_lang.errors import ConfigError

    state = json.loads(json.dumps(checkpoint.capture(run_to(training("low", 1000), 600), identity("low"))))
    assert state["diagnostics"]["window_base"] is not None and _full(state["diagnostics"])  # what they damage
    damage(state["diagnostics"])
    state["file"] = "m.state.json"
    with pytest.raises(ConfigError, match=r"m.state.json: diagnostics: malformed training checkpoint"):
        training("low", 1000, state)


def test_a_model_resumed_in_a_new_run_counts_its_window_from_the_models_cycles():
    """--resume of a finished model to more cycles: the window is the last cycles of the whole count."""
    reward = load_reward(REWARD, FEATURES)
    model = run_to(training("low", 1000, window=500), 1000).model()
    more = Training(str(DRIVE), reward=reward, freeway=FreewaySettings(), seed=SEED, cycles=2000, window=500,
                    resume=model)
    report = run_to(more, 2000).report()
    assert {(r.first_cycle, r.last_cycle) for r in report.choices if r.period == "window"} == {(1501, 2000)}


def test_a_finished_run_trained_on_keeps_its_old_windows_flips_out_of_the_new_window():
    reward = load_reward(REWARD, FEATURES)
    first = run_to(training("low", 2000, window=1000), 2000)
    earlier = first.report()
    assert any(r.window for r in earlier.flips)  # flips inside the first run's window, 1,001-2,000
    more = run_to(Training(str(DRIVE), reward=reward, freeway=FreewaySettings(), seed=SEED, cycles=4000, window=1000,
                           resume=first.model()), 4000)
    joined = continued(earlier, more.report(), 3001)
    assert [r.cycle for r in joined.flips if r.window] == [r.cycle for r in more.report().flips if r.window]
    assert all(not r.window for r in joined.flips[:len(earlier.flips)])
    assert [r.cycle for r in joined.curve] == [1000, 2000, 3000, 4000]


def test_another_skills_diagnostics_keep_their_curve_and_not_their_counts_or_flips():
    from icarus_lang.learning.diagnostics_report import ChoiceRow, CurveRow, FlipRow, Report

    earlier = Report([ChoiceRow("training", 1, 100, "P", "P/0:a", 5, 5, 4, 1)], [CurveRow(100, 100, 0.5, 0.1, 5, 1)],
                     [FlipRow(100, "P", 4, 1, 0)])
    later = Report([ChoiceRow("training", 101, 200, "P", "P/0:b", 3, 3, 3, 0)], [CurveRow(200, 100, 0.7, 0.1, 3, 0)],
                   [FlipRow(200, "P", 3, 0, 0)])
    joined = continued(earlier, later, 151)
    assert joined.choices == later.choices and [r.cycle for r in joined.curve] == [100, 200]
    assert joined.flips == later.flips  # the earlier P was another skill's choice point of that name


def test_a_report_without_choice_points_ends_where_its_curve_does():
    from icarus_lang.learning.diagnostics_report import CurveRow, Report

    assert Report([], [CurveRow(1000, 1000, 0.0, 0.0, 0, 0), CurveRow(1500, 500, 0.0, 0.0, 0, 0)], []).cycles == 1500
    assert Report([], [], []).cycles == 0


def test_resuming_with_a_window_the_first_run_did_not_count_says_what_the_diagnostics_cover(tmp_path):
    out = tmp_path / "m.json"
    base = ["train", str(DRIVE), "--reward", str(REWARD), "--seed", str(SEED), "--out", str(out)]
    assert icarus(*base, "--iterations", "2000", "--window", "1500", cwd=tmp_path).returncode == 0
    result = icarus(*base, "--iterations", "3000", "--window", "1800", "--resume", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "the diagnostics' window covers cycles 2,001 on" in result.stderr
    assert "will be replaced" not in result.stderr  # the model resumed is the one written
    again = icarus(*base, "--iterations", "500", "--window", "100", cwd=tmp_path)  # a new run over it
    assert again.returncode == 0 and f"{out} exists and will be replaced" in again.stderr


def test_a_resumed_runs_exploration_warning_is_about_the_window_it_reports(tmp_path):
    """Resumed without --window, a run reports its checkpoint's window (100 cycles): exploration ends at cycle
    12,000, so the warning asks for 12,100 cycles, not 12,000 plus the default window's 20,000."""
    model = tmp_path / "m.json"
    base = ("train", str(DRIVE), "--reward", str(REWARD), "--seed", str(SEED))
    assert icarus(*base, "--iterations", "300", "--window", "100", "--out", str(model), cwd=tmp_path).returncode == 0
    more = icarus(*base, "--iterations", "400", "--resume", str(model), cwd=tmp_path)
    assert more.returncode == 0 and "behaviour over the last 100 cycles" in more.stdout, more.stderr
    assert "use at least 12,100 cycles for this window" in " ".join(more.stderr.split()), more.stderr


def test_a_model_resumed_in_a_new_run_warns_about_exploration_in_its_own_window(tmp_path):
    """Trained 300 cycles, then on to 400 in a new run (another seed): its window is its own 100 cycles, from
    cycle 300, so the warning asks for 11,800 cycles (exploration ends at 12,000), not 12,400."""
    model = tmp_path / "m.json"
    base = ("train", str(DRIVE), "--reward", str(REWARD))
    assert icarus(*base, "--seed", "1", "--iterations", "300", "--out", str(model), cwd=tmp_path).returncode == 0
    more = icarus(*base, "--seed", "2", "--iterations", "400", "--resume", str(model), "--out",
                  str(tmp_path / "n.json"), cwd=tmp_path)
    assert more.returncode == 0 and "new run" in more.stderr, more.stderr
    assert "use at least 11,800 cycles for this window" in " ".join(more.stderr.split()), more.stderr


def test_a_damaged_checkpoint_is_an_error_and_no_exact_resume_is_claimed(tmp_path):
    out = tmp_path / "m.json"
    command = ["train", str(DRIVE), "--reward", str(REWARD), "--seed", "2", "--iterations", "600", "--window", "100"]
    assert icarus(*command, "--out", str(out), cwd=tmp_path).returncode == 0
    state_file = checkpoint.state_path(out)
    data = json.loads(state_file.read_text())
    data["learner"]["random"] = "none"  # the checkpoint's identity still matches: it is this run's, damaged
    state_file.write_text(json.dumps(data))
    result = icarus(*command, "--iterations", "700", "--resume", str(out), cwd=tmp_path)
    said = " ".join(result.stderr.split())
    assert result.returncode == 1 and "Traceback" not in said and "malformed" in said, said
    assert "resuming exactly" not in said
