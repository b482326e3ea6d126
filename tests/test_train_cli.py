"""``icarus train`` and trained models, as a user runs them: files, tables, errors, resumption."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from test_cli import DRIVE, ROOT, icarus, icarus_command

from icarus_lang.errors import ConfigError
from icarus_lang.freeway.features import FEATURES
from icarus_lang.rewards import load_reward

REWARDS = ROOT / "rewards"
DRIVERS = ("airport", "safe", "goldfish", "reckless", "crowd-lover", "crowd-hater", "road-rage")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One short training run shared by the tests that read its model."""
    folder = tmp_path_factory.mktemp("train")
    model = folder / "airport.json"
    result = icarus("train", str(DRIVE), "--reward", str(REWARDS / "airport.toml"), "--iterations", "3000",
                    "--window", "1000", "--seed", "2", "--density", "high", "--out", str(model), cwd=folder)
    return folder, model, result


def test_train_saves_a_readable_model_and_reports(trained):
    folder, model, result = trained
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "learned values" in out and "safe-cruise" in out and "coefficient" in out
    assert "airport driver, behaviour over the last 1,000 cycles" in out
    data = json.loads(model.read_text())
    assert data["format"] == "icarus-model" and data["cycles"] == 3000 and data["seed"] == 2
    assert data["plan"]["sha256"] and data["reward"]["weights"] == {"speed-deviation": -1.0}
    from icarus_lang.learning import SharshaSettings

    assert data["learner"]["gamma"] == SharshaSettings().gamma and data["world"]["freeway"]["density"] == 25.0
    # State features, on by default: every value function sees the reward's one condition, after its bias.
    assert all(vf["features"][:2] == ["bias", "state.speed-deviation"] for vf in data["value_functions"].values())
    options = [k for k in data["value_functions"] if k.split(">")[-1].startswith("move-left@")]
    assert options, list(data["value_functions"])
    vf = data["value_functions"][options[0]]
    assert len(vf["features"]) == len(vf["weights"]) == len(vf["normalization"]["mean"])
    assert vf["normalization"]["count"] > 0
    assert not list(folder.glob(".*.tmp"))  # the atomic write left nothing behind


def test_the_same_seed_trains_the_same_model(trained, tmp_path):
    folder, model, _ = trained
    again = tmp_path / "again.json"
    result = icarus("train", str(DRIVE), "--reward", str(REWARDS / "airport.toml"), "--iterations", "3000",
                    "--window", "1000", "--seed", "2", "--density", "high", "--out", str(again), cwd=tmp_path)
    assert result.returncode == 0
    assert json.loads(again.read_text())["value_functions"] == json.loads(model.read_text())["value_functions"]


def test_run_and_show_a_trained_model(trained):
    folder, model, _ = trained
    result = icarus("run", str(DRIVE), "--model", str(model), "--cycles", "300", "--trace", "--density", "high",
                    cwd=folder)
    assert result.returncode == 0, result.stderr
    assert any("{safe-cruise=" in line or "{ignore-car-behind=" in line or "{speed-up=" in line
               for line in result.stdout.splitlines()), "no option values in the trace"
    shown = icarus("show", str(DRIVE), "--model", str(model), cwd=folder)
    assert shown.returncode == 0 and "value = " in shown.stdout and "visits" in shown.stdout
    alone = icarus("show", "--model", str(model), cwd=folder)  # the plan file the model names, the freeway's names
    assert alone.returncode == 0, alone.stderr
    assert alone.stdout == shown.stdout


def test_run_drives_a_model_in_the_freeway_it_was_trained_in(trained):
    folder, model, _ = trained  # trained at high density: 25 cars per mile per lane

    def run(*args, model=model):
        result = icarus("run", *args, "--model", str(model), "--cycles", "200", cwd=folder)
        assert result.returncode == 0, result.stderr
        found = re.search(r"density (\S+) cars/mile/lane", result.stdout)
        assert found, result.stdout
        return found.group(1), result.stdout

    alone, alone_out = run()  # no FILE: the plan file the model names
    given, given_out = run(str(DRIVE))
    assert alone == given == "25" and alone_out == given_out
    assert run(str(DRIVE), "--density", "low")[0] == "8"  # --density says otherwise
    nothing = icarus("run", cwd=folder)
    assert nothing.returncode == 2 and "give a plan FILE, or --model" in nothing.stderr
    # Every recorded setting, not only the density: a slower target speed drives otherwise
    data = json.loads(model.read_text())
    data["world"]["freeway"]["agent"]["target_speed"] = 45.0
    slower = folder / "slower.json"
    slower.write_text(json.dumps(data))
    (folder / "empty.toml").write_text("")
    recorded = run(model=slower)[1]
    assert run("--density", "25", model=slower)[1] == recorded  # --density changes the density alone
    assert run("--config", "empty.toml", "--density", "high", model=slower)[1] != recorded  # --config: its settings
    assert run("--config", "empty.toml", "--density", "high")[1] == alone_out
    data["world"]["freeway"]["lanes"] = "three"
    odd = folder / "odd-world.json"
    odd.write_text(json.dumps(data))
    bad = icarus("run", "--model", str(odd), "--cycles", "5", cwd=folder)
    assert bad.returncode == 1 and "world.freeway.lanes" in bad.stderr and "Traceback" not in bad.stderr
    data["world"]["freeway"]["lanes"] = 5  # a number, but not the freeway's: checked as a --config file's is
    odd.write_text(json.dumps(data))
    for command in (["run", "--model", str(odd), "--cycles", "5"],
                    ["train", str(DRIVE), "--reward", str(REWARDS / "airport.toml"), "--resume", str(odd),
                     "--iterations", "5000", "--out", str(folder / "odd-out.json")]):
        bad = icarus(*command, cwd=folder)
        assert bad.returncode == 1 and "world.freeway.lanes: the freeway world has 3 lanes" in bad.stderr, bad.stderr
        assert "Traceback" not in bad.stderr


def test_show_without_a_plan_file_needs_a_model_whose_plan_is_there(trained, tmp_path):
    folder, model, _ = trained
    nothing = icarus("show", cwd=tmp_path)
    assert nothing.returncode == 2 and "give a plan FILE, or --model" in nothing.stderr
    moved = tmp_path / "moved.json"
    data = json.loads(model.read_text())
    data["plan"]["file"] = "plans/drive.icarus"  # relative to where training ran: not tmp_path
    moved.write_text(json.dumps(data))
    gone = icarus("show", "--model", str(moved), cwd=tmp_path)
    assert gone.returncode == 1 and "Traceback" not in gone.stderr
    assert "plan.file" in gone.stderr and "beside the model" in gone.stderr and "give the plan file" in gone.stderr
    there = icarus("show", "--model", str(moved), cwd=ROOT)  # from the folder the path is relative to
    assert there.returncode == 0 and "value = " in there.stdout
    (tmp_path / "drive.icarus").write_text(DRIVE.read_text())  # moved together with its model
    beside = icarus("show", "--model", str(moved), cwd=tmp_path)
    assert beside.returncode == 0 and "value = " in beside.stdout
    data["world"] = {"factory": 5}
    moved.write_text(json.dumps(data))
    odd = icarus("show", "--model", str(moved), cwd=tmp_path)
    assert odd.returncode == 1 and "world.factory: expected a string" in odd.stderr and "Traceback" not in odd.stderr


def test_resume_continues_an_edited_plan_and_refuses_another(trained, tmp_path):
    folder, model, _ = trained
    resumed = tmp_path / "more.json"
    result = icarus("train", str(DRIVE), "--reward", str(REWARDS / "airport.toml"), "--iterations", "3500",
                    "--resume", str(model), "--out", str(resumed), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(resumed.read_text())["cycles"] == 3500
    edited = tmp_path / "drive.icarus"
    edited.write_text(DRIVE.read_text().replace("?tti < 2.5", "?tti < 3"))
    functions = len(json.loads(model.read_text())["value_functions"])
    result = icarus("train", str(edited), "--reward", str(REWARDS / "airport.toml"), "--iterations", "3010",
                    "--resume", str(model), "--out", str(tmp_path / "edited.json"), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "changed since the model was trained" in result.stderr
    assert f"{functions} of {functions} value functions carry over" in result.stderr
    result = icarus("run", str(edited), "--model", str(model), "--cycles", "5", cwd=tmp_path)
    assert result.returncode == 0 and f"{functions} of {functions} value functions carry over" in result.stderr
    other = tmp_path / "other.icarus"
    other.write_text("Wander () :means [ cruise() accelerate() ]\n")
    result = icarus("run", str(other), "--model", str(model), "--cycles", "5", cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert f"none of its {functions} value functions fits" in result.stderr


def test_a_corrupt_model_is_a_clean_error(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    result = icarus("run", str(DRIVE), "--model", str(bad), "--cycles", "5", cwd=tmp_path)
    assert result.returncode == 1 and "not an icarus model" in result.stderr and "Traceback" not in result.stderr
    bad.write_text(json.dumps({"format": "something else"}))
    result = icarus("run", str(DRIVE), "--model", str(bad), "--cycles", "5", cwd=tmp_path)
    assert result.returncode == 1 and "not an icarus model" in result.stderr


@pytest.mark.parametrize("key, value, expected", [
    ("seed", "zero", 'expected a whole number, found "zero"'),
    ("seed", True, "expected a whole number, found true"),
    ("cycles", -5, "expected a whole number of at least 0, found -5"),
    ("cycles", 1.5, "expected a whole number of at least 0, found 1.5"),
])
def test_a_models_seed_and_cycles_are_whole_numbers_named_by_their_key(tmp_path, key, value, expected):
    from icarus_lang.freeway.train import Training
    from icarus_lang.models import load_model

    model = Training(str(DRIVE), reward=load_reward(REWARDS / "safe.toml", FEATURES), cycles=5,
                     diagnostics=None).model().to_json()
    model[key] = value
    path = tmp_path / "model.json"
    path.write_text(json.dumps(model))
    with pytest.raises(ConfigError) as raised:
        load_model(path)
    assert (raised.value.key, raised.value.expected) == (key, expected)


def test_a_model_with_a_number_of_thousands_of_digits_is_a_clean_error(tmp_path):
    bad = tmp_path / "huge.json"
    bad.write_text('{"format": "icarus-model", "version": 2, "seed": 1' + "0" * 5000 + "}")
    result = icarus("run", str(DRIVE), "--model", str(bad), "--cycles", "5", cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert "not an icarus model (a number of more digits than Python reads (4,300 by default))" in result.stderr


def test_divergence_stops_training_and_keeps_the_last_checkpoint(tmp_path):
    config = tmp_path / "wild.toml"
    config.write_text("[learner]\nnormalize = false\nalpha = { start = 2.0, end = 2.0, shape = \"constant\" }\n")
    out = tmp_path / "wild.json"
    result = icarus("train", str(DRIVE), "--reward", str(REWARDS / "safe.toml"), "--iterations", "20000",
                    "--density", "high", "--config", str(config), "--checkpoint", "20", "--out", str(out),
                    cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "training diverged" in result.stderr and "is kept in" in result.stderr
    data = json.loads(out.read_text())  # the checkpoint is a valid model with finite numbers
    assert data["cycles"] % 20 == 0 and data["cycles"] < 20000


def test_ctrl_c_saves_the_model_reached(tmp_path):
    out = tmp_path / "stopped.json"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    process = subprocess.Popen([icarus_command(), "train", str(DRIVE), "--reward", str(REWARDS / "goldfish.toml"),
                                "--iterations", "10000000", "--checkpoint", "1000", "--out", str(out)], cwd=tmp_path,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 120  # interrupt once training is under way, however slow the start-up
    while not out.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert out.exists(), "training never wrote its first checkpoint"
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=30)
    assert process.returncode == 130 and "Traceback" not in err and "model saved" in err
    assert json.loads(out.read_text())["cycles"] > 0


@pytest.mark.parametrize("driver", DRIVERS)
def test_the_shipped_reward_tables_load(driver):
    table = load_reward(REWARDS / f"{driver}.toml", FEATURES)
    assert table.name and table.description and table.weights
    assert set(table.weights) <= set(FEATURES)


def test_reward_table_signs_follow_the_paper():
    weights = {d: load_reward(REWARDS / f"{d}.toml", FEATURES).weights for d in DRIVERS}
    assert weights["airport"] == {"speed-deviation": -1.0}
    assert weights["safe"]["tti-ahead"] > 0 and weights["safe"]["tti-behind"] > 0
    assert all(weights["goldfish"][f] < 0 for f in ("slowing", "speeding-up", "lane-change"))
    assert weights["reckless"]["tti-ahead"] < 0 and weights["reckless"]["tti-behind"] < 0
    assert weights["reckless"]["speed-deviation"] < 0
    assert weights["crowd-lover"]["nearby-cars"] > 0 > weights["crowd-hater"]["nearby-cars"]
    rage = weights["road-rage"]
    assert rage["passed"] < 0 and rage["following-distance"] < 0 and rage["cutoff"] > 0


@pytest.mark.parametrize("text, key, expected", [
    ("[weights]\nspeed = -1\n", "weights.speed", "unknown reward feature; the features are being-passed, collision, cutoff"),
    ("[weights]\nspeed-deviation = \"a lot\"\n", "weights.speed-deviation", "expected a finite number"),
    ("[weights]\nspeed-deviation = nan\n", "weights.speed-deviation", "expected a finite number"),
    ("name = \"x\"\n", "weights", "missing: add a [weights] table"),
    ("[weights]\n", "weights", "the table is empty"),
    ("colour = 3\n[weights]\ncutoff = 1\n", "colour", "unknown key"),
])
def test_reward_table_errors_name_file_key_and_valid_names(tmp_path, text, key, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as raised:
        load_reward(path, FEATURES)
    assert raised.value.file == str(path) and raised.value.key == key and expected in raised.value.expected


def test_bad_reward_file_on_the_command_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[weights]\nspeed = -1\n")
    result = icarus("train", str(DRIVE), "--reward", str(path), "--iterations", "10", cwd=tmp_path)
    assert result.returncode == 1 and "weights.speed: unknown reward feature" in result.stderr
    assert "Traceback" not in result.stderr


def test_bad_learner_settings(tmp_path):
    config = tmp_path / "l.toml"
    for text, message in [("[learner]\nexploration = \"curious\"\n", "learner.exploration: must be one of"),
                          ("[learner]\ngama = 0.9\n", "learner.gama: unknown setting"),
                          ("[learner]\nepsilon = { start = 2.0, end = 0.1 }\n",
                           "learner.epsilon.start: must lie in [0, 1], found 2.0"),
                          ("[learner]\ngamma = 1.5\n", "learner.gamma: must lie in [0, 1], found 1.5"),
                          ("[learner]\nalpha = { start = 0.1, end = 0.0, cycles = -5 }\n",
                           "learner.alpha.cycles: must not be negative (0: constant), found -5"),
                          ("[learner]\nalpha = \"fast\"\n", "learner.alpha: expected a number or a table such as"),
                          ("[learner]\noptimism = 0.5\nreward_centering = 0.0\n",
                           "learner.optimism: optimism lowers the centred reward")]:
        config.write_text(text)
        result = icarus("train", str(DRIVE), "--reward", str(REWARDS / "safe.toml"), "--iterations", "10",
                        "--config", str(config), cwd=tmp_path)
        assert result.returncode == 1 and message in result.stderr, result.stderr


@pytest.mark.parametrize("text, message", [
    ("[learner]\nalpha = { start = 0.2 }\n", "learner.alpha: missing end"),
    ("[freeway]\ndt = 0\n", "freeway.dt: must be positive, found 0.0"),
    ("[freeway]\nroad_length = -5\n", "freeway.road_length: must be positive"),
    ("[freeway]\ndensity = -3\n", "freeway.density: must lie in (0, 60]"),
    ("[freeway]\nspeed_min = 90\n", "freeway.speed_min: must be below speed_max (70), found 90.0"),
    ("[freeway]\nidm = { accel = -1 }\n", "freeway.idm.accel: must be positive, found -1.0"),
])
def test_settings_that_cannot_work_are_clean_errors(tmp_path, text, message):
    config = tmp_path / "c.toml"
    config.write_text(text)
    result = icarus("train", str(DRIVE), "--reward", str(REWARDS / "safe.toml"), "--iterations", "10",
                    "--config", str(config), cwd=tmp_path)
    assert result.returncode == 1 and message in result.stderr and "Traceback" not in result.stderr, result.stderr


def test_files_that_are_not_text_are_clean_errors(tmp_path):
    binary = tmp_path / "bin.icarus"
    binary.write_bytes(b"\xff\xfe\x00 not text")
    result = icarus("check", str(binary), cwd=tmp_path)
    assert result.returncode == 1 and "not a text file" in result.stderr and "Traceback" not in result.stderr
    reward = tmp_path / "bin.toml"
    reward.write_bytes(b"\xff\xfe\x00")
    result = icarus("train", str(DRIVE), "--reward", str(reward), "--iterations", "5", cwd=tmp_path)
    assert result.returncode == 1 and "not a text file" in result.stderr and "Traceback" not in result.stderr


def test_an_unwritable_out_is_refused_before_training(tmp_path):
    (tmp_path / "afile").write_text("")
    result = icarus("train", str(DRIVE), "--reward", str(REWARDS / "safe.toml"), "--iterations", "100000",
                    "--out", str(tmp_path / "afile" / "m.json"), cwd=tmp_path)
    assert result.returncode == 1 and "cannot create" in result.stderr and "Traceback" not in result.stderr


def test_a_model_nested_too_deeply_is_a_clean_error(tmp_path):
    from icarus_lang.errors import ConfigError
    from icarus_lang.models import load_model

    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ConfigError, match="nested too deeply"):
        load_model(deep)


def test_files_written_atomically_get_the_mode_an_ordinary_write_gives(tmp_path):
    from icarus_lang.experiments.runner import write_json
    from icarus_lang.models import write_atomically

    mask = os.umask(0o027)
    try:
        write_atomically(tmp_path / "model.json", "{}")
        write_json(tmp_path / "runs" / "run.json", {"a": 1})
        (tmp_path / "plain.txt").write_text("x")
    finally:
        os.umask(mask)
    modes = {p.name: p.stat().st_mode & 0o777 for p in (tmp_path / "model.json", tmp_path / "runs" / "run.json",
                                                        tmp_path / "plain.txt")}
    assert modes == {"model.json": 0o640, "run.json": 0o640, "plain.txt": 0o640}
    assert json.loads((tmp_path / "runs" / "run.json").read_text()) == {"a": 1}
    assert not list(tmp_path.rglob("*.tmp"))


def test_a_config_files_density_is_the_default_and_density_overrides_it(tmp_path):
    config = tmp_path / "dense.toml"
    config.write_text("[freeway]\ndensity = 40\n")
    model = tmp_path / "m.json"
    trained = icarus("train", str(DRIVE), "--reward", str(REWARDS / "safe.toml"), "--config", str(config),
                     "--iterations", "300", "--window", "100", "--out", str(model), cwd=tmp_path)
    assert trained.returncode == 0, trained.stderr
    assert json.loads(model.read_text())["world"]["freeway"]["density"] == 40.0  # not silently low

    def density(*args):
        result = icarus("run", str(DRIVE), *args, "--cycles", "5", cwd=tmp_path)
        assert result.returncode == 0, result.stderr
        found = re.search(r"density (\S+) cars/mile/lane", result.stdout)
        assert found, result.stdout
        return found.group(1)

    assert density("--config", str(config)) == "40"
    assert density("--config", str(config), "--density", "high") == "25"
    assert density() == "8"  # no file: low


@pytest.mark.parametrize("name, stem", [("m.json", "m"), ("x.txt", "x.txt"), ("model", "model")])
def test_every_file_beside_a_model_shares_one_stem(tmp_path, name, stem):
    from icarus_lang.checkpoint import state_path
    from icarus_lang.models import diagnostics_paths

    paths = [state_path(tmp_path / name), *diagnostics_paths(tmp_path / name).values()]
    assert {p.name for p in paths} == {f"{stem}{suffix}" for suffix in (
        ".state.json", ".choices.csv", ".curve.csv", ".flips.csv", ".diagnostics.png")}


def test_a_model_without_value_functions_says_it_chooses_as_the_first_option_does(tmp_path):
    from icarus_lang.freeway.train import Training

    model = Training(str(DRIVE), reward=load_reward(REWARDS / "safe.toml", FEATURES), cycles=5,
                     diagnostics=None).model().to_json()
    model["value_functions"] = {}
    path = tmp_path / "empty.json"
    path.write_text(json.dumps(model))
    result = icarus("run", str(DRIVE), "--model", str(path), "--cycles", "5", cwd=tmp_path)
    assert result.returncode == 0 and "holds no value functions" in result.stderr, result.stderr


@pytest.mark.parametrize("content", [b"{not json", b"\xff\xfe", b'{"job": 1' + b"0" * 5000 + b"}", b"[" * 100_000,
                                     b"[]", b"null", b'"x"'])
def test_a_saved_run_that_cannot_be_read_is_run_again_not_a_traceback(tmp_path, content):
    from icarus_lang.experiments.runner import read_saved

    path = tmp_path / "run.json"
    path.write_bytes(content)
    assert read_saved(path, {"name": "x"}, dict) is None


def test_no_replacing_warning_when_training_cannot_start(tmp_path):
    bad = tmp_path / "bad.icarus"
    bad.write_text("Drive () :means [ cruise( ]\n")
    out = tmp_path / "m.json"
    out.write_text("{}")
    result = icarus("train", str(bad), "--reward", str(REWARDS / "safe.toml"), "--iterations", "100", "--out", str(out),
                    cwd=tmp_path)
    assert result.returncode == 1 and "will be replaced" not in result.stderr, result.stderr
    assert out.read_text() == "{}"


def test_a_value_functions_huge_observation_count_is_a_clean_error_not_an_overflow(tmp_path):
    from icarus_lang.freeway.train import Training
    from icarus_lang.models import load_model

    training = Training(str(DRIVE), reward=load_reward(REWARDS / "safe.toml", FEATURES), cycles=50, diagnostics=None)
    for _ in range(50):
        training.step()
    model = training.model().to_json()
    next(iter(model["value_functions"].values()))["normalization"]["count"] = 10 ** 400
    path = tmp_path / "model.json"
    path.write_text(json.dumps(model))
    with pytest.raises(ConfigError) as raised:
        load_model(path)
    assert "normalization.count must be a whole number from 0 to 2**53" in str(raised.value)


def test_ctrl_c_while_the_report_prints_says_the_model_is_kept(tmp_path, monkeypatch):
    from click.testing import CliRunner

    from icarus_lang import cli
    from icarus_lang.cli import app
    from icarus_lang.cli import train as train_command

    def interrupt(*_):
        raise KeyboardInterrupt

    monkeypatch.setattr(train_command, "print_saved", interrupt)  # the report's last line
    out = tmp_path / "m.json"
    result = CliRunner().invoke(cli.main, ["train", str(DRIVE), "--reward", str(REWARDS / "safe.toml"), "--iterations",
                                           "50", "--window", "20", "--out", str(out)])
    assert result.exit_code == 130 and out.exists()
    said = " ".join(result.output.split())  # stdout and stderr together, in every click this project takes
    assert "a model saved before it is kept, and --resume MODEL trains it on" in said
    assert "rerunning the command resumes" in app.interrupted_message("experiment")
    assert app.interrupted_message("run") == "[yellow]interrupted[/]"


def test_train_takes_cycles_as_run_and_experiment_spell_it(tmp_path):
    for option in ("--iterations", "--cycles"):
        result = icarus("train", str(DRIVE), "--reward", str(REWARDS / "safe.toml"), option, "25",
                        "--out", str(tmp_path / f"{option[2:]}.json"), cwd=tmp_path)
        assert result.returncode == 0, result.stderr
    models = [json.loads((tmp_path / f"{name}.json").read_text()) for name in ("iterations", "cycles")]
    assert models[0]["cycles"] == models[1]["cycles"] == 25 and models[0]["value_functions"] == models[1]["value_functions"]


def test_a_file_that_cannot_be_written_is_named_not_its_temporary(tmp_path, monkeypatch):
    import errno
    import tempfile

    from icarus_lang.models import write_atomically

    def refused(prefix, suffix, dir):
        raise PermissionError(errno.EACCES, "Permission denied", str(Path(dir) / f"{prefix}k4baxc9b{suffix}"))

    monkeypatch.setattr(tempfile, "mkstemp", refused)
    with pytest.raises(OSError) as raised:
        write_atomically(tmp_path / "model.json", "{}")
    assert raised.value.filename == str(tmp_path / "model.json") and raised.value.errno == errno.EACCES
    assert str(raised.value.strerror) == "cannot be written (Permission denied)"
    assert not list(tmp_path.iterdir())
