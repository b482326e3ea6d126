"""``icarus check/run/train PLAN --world module:factory``: a user's world from the command line."""

from __future__ import annotations

import json

import pytest
from test_cli import ROOT, icarus

from icarus_lang.world_loader import load_world

ROOM = ROOT / "examples" / "room"
PLAN, WORLD = str(ROOM / "thermostat.icarus"), f"{ROOM / 'room.py'}:Room"
THRIFTY, LEARNER = str(ROOM / "thrifty.toml"), str(ROOM / "learner.toml")


def test_check_reads_the_names_of_the_users_world(tmp_path):
    result = icarus("check", PLAN, "--world", WORLD, cwd=tmp_path)
    assert result.returncode == 0 and "ok" in result.stdout and "1 choice point" in result.stdout, result.stderr
    misspelt = tmp_path / "cold.icarus"
    misspelt.write_text("Top ()\n  :requires [ temprature() < 18 ]\n  :means [ burner() ]\n")
    result = icarus("check", str(misspelt), "--world", WORLD, cwd=tmp_path)
    assert result.returncode == 1 and "unknown" in result.stderr and "temperature" in result.stderr


def test_a_factory_module_is_imported_from_the_current_folder(tmp_path):
    (tmp_path / "mine.py").write_text("import icarus_lang\n\ndef world():\n    w = icarus_lang.World()\n"
                                      "    w.add_sensor('light', lambda: 1.0)\n    w.add_action('blink')\n    return w\n")
    (tmp_path / "blink.icarus").write_text("Top ()\n  :requires [ light() > 0 ]\n  :means [ blink() ]\n")
    result = icarus("check", "blink.icarus", "--world", "mine:world", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    result = icarus("run", "blink.icarus", "--world", "mine:world", "--cycles", "3", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "action:blink" in result.stdout and "episodes" in result.stdout


BROKEN = {
    "syntax.py": "def world(:\n",
    "raises.py": "import icarus_lang\n\ndef world():\n    return {}['sensors']\n",
    "imports.py": "import no_such_package_here\n",
    "notaworld.py": "def world():\n    return 42\n\nvalue = 3\n",
}


@pytest.mark.parametrize("spec, says", [
    ("no_such_module:world", "--world: no module named no_such_module"),
    ("{tmp}/missing.py:world", "missing.py: no such file"),
    ("{tmp}/notaworld.py:wrold", "notaworld.py has no wrold; did you mean world?"),
    ("{tmp}/notaworld.py:value", "notaworld.py:value is an int, not a function returning a World"),
    ("{tmp}/notaworld.py:world", "notaworld.py:world() returned int, not an icarus_lang.World"),
    ("{tmp}/raises.py:world", "raises.py:world() failed: KeyError: 'sensors' (at raises.py:4)"),
    ("{tmp}/syntax.py:world", "importing {tmp}/syntax.py failed: SyntaxError:"),
    ("{tmp}/imports.py:world", "failed: ModuleNotFoundError: No module named 'no_such_package_here' (at imports.py:1)"),
    ("thermostat", "expected freeway, sumo (sumo:high, sumo:CARS), module:factory or file.py:factory, not 'thermostat'"),
    ("room:smile:", "not 'room:smile:'"),  # printed as typed, not as rich's emoji code for :smile:
])
def test_a_bad_world_is_a_clear_error_without_a_traceback(tmp_path, spec, says):
    for name, text in BROKEN.items():
        (tmp_path / name).write_text(text)
    spec, says = spec.format(tmp=tmp_path), says.format(tmp=tmp_path)
    for command in (("check", PLAN), ("run", PLAN, "--cycles", "2"), ("train", PLAN, "--reward", THRIFTY)):
        result = icarus(*command, "--world", spec, cwd=tmp_path)
        assert result.returncode == 1, (command, result.stdout)
        assert says in result.stderr and "Traceback" not in result.stderr, (command, result.stderr)


def test_load_world_passes_the_seed_to_a_factory_that_takes_one():
    first, again, other = (load_world(f"{ROOM / 'room.py'}:Room", seed) for seed in (3, 3, 4))
    assert first.temperature == again.temperature != other.temperature


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    folder = tmp_path_factory.mktemp("room")
    result = icarus("train", PLAN, "--world", WORLD, "--reward", THRIFTY, "--iterations", "6000", "--window", "2000",
                    "--config", LEARNER, "--checkpoint", "2000", cwd=folder)
    return folder, folder / "models" / "thrifty-seed0.json", result


def test_train_in_a_users_world_saves_a_model_diagnostics_and_reports_behaviour(trained):
    folder, model, result = trained
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "learned values" in out and "Too-cold › pump" in out
    assert "thrifty, behaviour over the last 2,000 cycles" in out and "action:pump" in out and "mean:energy" in out
    assert "model saved to models/thrifty-seed0.json (6,000 cycles trained)" in out
    data = json.loads(model.read_text())
    assert data["world"] == {"factory": WORLD, "seed": 0} and data["cycles"] == 6000
    assert data["reward"]["weights"] == {"comfort": 1.0, "energy": -5.0}
    assert data["learner"]["epsilon"]["cycles"] == 4000  # from the --config file's [learner] table
    assert 0.6 < data["metrics"]["action:pump"] and data["metrics"]["episodes"] == 34  # ending at cycles 4,020, 4,080, ... 6,000
    for suffix in (".choices.csv", ".curve.csv", ".flips.csv", ".diagnostics.png"):
        assert (folder / "models" / f"thrifty-seed0{suffix}").is_file()
    # The room keeps its state (state() and restore()): the run's checkpoint is beside the model
    saved = json.loads((folder / "models" / "thrifty-seed0.state.json").read_text())
    assert saved["format"] == "icarus-agent-checkpoint" and saved["cycles"] == 6000


def test_run_with_the_model_prefers_the_pump_that_the_untrained_skill_never_takes(trained, tmp_path):
    folder, model, _ = trained
    untrained = icarus("run", PLAN, "--world", WORLD, "--cycles", "1200", "--seed", "99", "--reward", THRIFTY,
                       cwd=tmp_path)
    learned = icarus("run", PLAN, "--world", WORLD, "--cycles", "1200", "--seed", "99", "--model", str(model),
                     cwd=tmp_path)
    assert untrained.returncode == learned.returncode == 0, untrained.stderr + learned.stderr

    def shares(out):
        rows = [line.split("│")[1:3] for line in out.splitlines() if line.startswith("│ ")]
        return {name.strip(): value.strip() for name, value in rows}

    before, after = shares(untrained.stdout), shares(learned.stdout)
    assert "action:pump" not in before and before["episodes"] == after["episodes"] == "20"
    assert float(after["action:pump"]) > 0.6 and float(after["return"]) > float(before["return"]) + 20
    # Without FILE and --world: the plan file and the world the model was trained on (paths as given to train)
    alone = icarus("run", "--cycles", "1200", "--seed", "99", "--model", str(model), cwd=folder)
    assert alone.returncode == 0, alone.stderr
    assert shares(alone.stdout) == after
    # With FILE and no --world: still the world the model was trained in, not the freeway
    planned = icarus("run", PLAN, "--cycles", "1200", "--seed", "99", "--model", str(model), cwd=folder)
    assert planned.returncode == 0, planned.stderr
    assert shares(planned.stdout) == after
    shown = icarus("show", PLAN, "--model", str(model), cwd=folder)
    assert shown.returncode == 0 and "Too-cold" in shown.stdout, shown.stderr


def test_a_users_world_model_without_value_functions_says_it_chooses_as_the_first_option_does(trained, tmp_path):
    _, model, _ = trained
    empty = json.loads(model.read_text())
    empty["value_functions"] = {}
    path = tmp_path / "empty.json"
    path.write_text(json.dumps(empty))
    ran = icarus("run", PLAN, "--world", WORLD, "--cycles", "50", "--model", str(path), cwd=tmp_path)
    resumed = icarus("train", PLAN, "--world", WORLD, "--reward", THRIFTY, "--iterations", "6050", "--resume",
                     str(path), "--out", str(tmp_path / "more.json"), "--config", LEARNER, cwd=tmp_path)
    for result in (ran, resumed):
        assert result.returncode == 0 and "empty.json holds no value functions" in result.stderr, result.stderr
    full = icarus("run", PLAN, "--world", WORLD, "--cycles", "50", "--model", str(model), cwd=tmp_path)
    assert full.returncode == 0 and "holds no value functions" not in full.stderr, full.stderr


def test_resume_trains_a_models_values_on(trained, tmp_path):
    _, model, _ = trained
    out = tmp_path / "more.json"
    result = icarus("train", PLAN, "--world", WORLD, "--reward", THRIFTY, "--iterations", "6500", "--resume",
                    str(model), "--out", str(out), "--config", LEARNER, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "new run" not in result.stderr and json.loads(out.read_text())["cycles"] == 6500  # it goes on exactly
    # Its diagnostics go on from the model's: training counts add up over both runs, the curve goes on
    from icarus_lang.learning.diagnostics_report import rows_by_point
    from icarus_lang.models import load_diagnostics

    before, after = load_diagnostics(model), load_diagnostics(out)
    first = {r.option: r for r in before.choices if r.period == "training"}
    for row in (r for r in after.choices if r.period == "training"):
        assert (row.first_cycle, row.last_cycle) == (1, 6500)
        assert row.greedy + row.exploring >= first[row.option].greedy + first[row.option].exploring
    assert sum(rows[0].met for rows in rows_by_point(after, "training").values()) > \
        sum(rows[0].met for rows in rows_by_point(before, "training").values())
    assert [r.cycle for r in after.curve][:len(before.curve)] == [r.cycle for r in before.curve]
    assert after.curve[-1].cycle == 6500
    assert "start again at zero" not in result.stderr  # the model's bins (none) kept
    binned = tmp_path / "binned.toml"
    binned.write_text(ROOM.joinpath("learner.toml").read_text() + "feature_bins = [0]\n")
    rebinned = icarus("train", PLAN, "--world", WORLD, "--reward", THRIFTY, "--iterations", "6100", "--resume",
                      str(model), "--out", str(tmp_path / "binned.json"), "--config", str(binned), cwd=tmp_path)
    assert rebinned.returncode == 0, rebinned.stderr
    assert "trained with feature_bins = [], the learner now has [0.0]: they start again at zero" in \
        " ".join(rebinned.stderr.split())
    again = icarus("train", PLAN, "--world", WORLD, "--reward", THRIFTY, "--iterations", "6000", "--resume",
                   str(model), "--out", str(out), cwd=tmp_path)
    assert again.returncode == 1 and "has trained 6,000 cycles already" in again.stderr


@pytest.mark.parametrize("command, says", [
    (("run", PLAN, "--density", "high"), "--density sets up the freeway"),
    (("run", PLAN, "--watch"), "--watch sets up the freeway"),
    (("train", PLAN, "--reward", THRIFTY, "--density", "low"), "--density sets up the freeway"),
    (("experiment", PLAN, "--reward", THRIFTY, "--densities", "low"), "--densities is the freeway experiment's"),
])
def test_freeway_options_are_refused_for_a_users_world(tmp_path, command, says):
    result = icarus(*command, "--world", WORLD, cwd=tmp_path)
    assert result.returncode == 2 and says in result.stderr, result.stderr


def test_a_freeway_reward_table_is_checked_against_the_users_features(tmp_path):
    result = icarus("train", PLAN, "--world", WORLD, "--reward", str(ROOT / "rewards" / "safe.toml"), cwd=tmp_path)
    assert result.returncode == 1
    assert "unknown reward feature; the features are comfort, energy" in result.stderr


def test_a_module_of_the_users_named_sumo_is_still_a_world_of_theirs(tmp_path):
    (tmp_path / "sumo.py").write_text("import icarus_lang\n\ndef factory():\n    w = icarus_lang.World()\n"
                                      "    w.add_action('noop', lambda: None)\n    return w\n")
    (tmp_path / "p.icarus").write_text("Top ()\n  :means [ noop() ]\n")
    result = icarus("check", "p.icarus", "--world", "sumo:factory", cwd=tmp_path)
    assert result.returncode == 0 and "ok p.icarus" in result.stdout, result.stderr


def test_a_world_that_fails_mid_run_is_a_clear_error_and_keeps_the_last_checkpoint(tmp_path):
    (tmp_path / "bad.py").write_text(f"import sys\nsys.path.insert(0, {str(ROOM)!r})\nfrom room import Room\n\n\n"
                                     "class Bad(Room):\n    def advance(self):\n        if self.minute == 30:\n"
                                     "            raise RuntimeError('boom')\n        super().advance()\n")
    model = tmp_path / "b.json"
    result = icarus("train", PLAN, "--world", "bad.py:Bad", "--reward", THRIFTY, "--iterations", "600",
                    "--checkpoint", "20", "--out", str(model), cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert ("training stopped at cycle 30: the world failed in cycle 31: RuntimeError: boom (at bad.py:9); "
            "the model saved at cycle 20 is kept") in " ".join(result.stderr.split())
    assert json.loads(model.read_text())["cycles"] == 20


def test_a_model_of_another_skill_and_world_is_not_resumed_over(tmp_path):
    cartpole = tmp_path / "cartpole.json"
    trained = icarus("train", str(ROOT / "plans" / "cartpole.icarus"), "--binding", str(ROOT / "bindings" / "cartpole.toml"),
                     "--iterations", "300", "--window", "100", "--out", str(cartpole), cwd=tmp_path)
    assert trained.returncode == 0, trained.stderr
    before = cartpole.read_bytes()
    for command in (["--world", WORLD, "--reward", THRIFTY],
                    ["--binding", str(ROOT / "bindings" / "mountaincar.toml")]):
        plan = PLAN if command[0] == "--world" else str(ROOT / "plans" / "mountaincar.icarus")
        result = icarus("train", plan, *command, "--resume", str(cartpole), "--iterations", "600", "--window", "100",
                        cwd=tmp_path)
        stderr = " ".join(result.stderr.split())
        assert result.returncode == 1 and "Traceback" not in stderr
        assert f"{cartpole} was trained in the env CartPole-v1; its values that fit {plan} train on in" in stderr
        assert f"{cartpole}: none of its" in stderr and f"value functions fits {plan}" in stderr
        assert cartpole.read_bytes() == before  # the model it was asked to continue is kept as it was
    room = tmp_path / "room.json"
    icarus("train", PLAN, "--world", WORLD, "--reward", THRIFTY, "--iterations", "300", "--window", "100",
           "--config", LEARNER, "--out", str(room), cwd=tmp_path)
    # The same world given another way is the same world: no warning, and the checkpoint resumes exactly
    again = icarus("train", PLAN, "--world", f"{ROOM}/./room.py:Room", "--reward", THRIFTY, "--resume", str(room),
                   "--iterations", "600", "--window", "100", "--config", LEARNER, cwd=tmp_path)
    assert again.returncode == 0 and "was trained in" not in again.stderr, again.stderr
    assert "resuming exactly from" in again.stderr and again.stderr.count("holds no value functions") == 0


def test_a_reward_feature_that_fails_before_the_first_cycle_is_a_world_error(tmp_path):
    (tmp_path / "rw.py").write_text("import icarus_lang\n\n\ndef make():\n    w = icarus_lang.World()\n"
                                    "    w.add_action('go', lambda: None)\n    w.add_feature('f', lambda: {}['k'])\n"
                                    "    return w\n")
    (tmp_path / "z.icarus").write_text("Top () :means [ go() ]\n")
    (tmp_path / "r.toml").write_text('name = "r"\n[weights]\nf = 1.0\n')
    for command in (["run", "z.icarus", "--world", "rw.py:make", "--cycles", "3"],
                    ["train", "z.icarus", "--world", "rw.py:make", "--reward", "r.toml", "--iterations", "10"]):
        result = icarus(*command, cwd=tmp_path)
        assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
        assert "the world failed before the first cycle: KeyError: 'k' (at rw.py:7)" in result.stderr


def test_a_model_run_in_another_world_says_where_it_was_trained(tmp_path):
    cartpole = tmp_path / "cartpole.json"
    icarus("train", str(ROOT / "plans" / "cartpole.icarus"), "--binding", str(ROOT / "bindings" / "cartpole.toml"),
           "--iterations", "200", "--window", "100", "--out", str(cartpole), cwd=tmp_path)
    result = icarus("run", PLAN, "--world", WORLD, "--model", str(cartpole), "--cycles", "10", cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert (f"{cartpole}: reward.weights.failure: unknown reward feature; the features are comfort, energy (it was "
            "trained in the env CartPole-v1)") in " ".join(result.stderr.split())


def test_a_world_given_two_ways_has_one_key(tmp_path, monkeypatch):
    from icarus_lang.world_loader import world_key

    assert world_key("sumo") == world_key("sumo:low") == world_key("sumo:8") == "icarus_lang.sumo:low"
    assert world_key("sumo:high") == world_key("sumo:25") != world_key("sumo:12")
    assert world_key("sumo:99") == "sumo:99"  # not a ring: left as given, for the loader to refuse
    monkeypatch.chdir(tmp_path)
    assert world_key("room.py:Room") == world_key("./room.py:Room") == f"{tmp_path / 'room.py'}:Room"
    assert world_key("mine:world") == "mine:world"  # a module is named as imported
