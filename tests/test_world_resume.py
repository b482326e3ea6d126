"""Exact resume in a world of one's own: a world that defines ``state()`` and ``restore()`` (the room example)
lets ``icarus train --world`` checkpoint the whole run, and ``--resume`` continue it as the run never stopped.

Each resumed run is compared, file for file, with the same command run once without a stop.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest
from test_cli import ROOT, icarus, icarus_command

from icarus_lang.checkpoint import state_path
from icarus_lang.models import load_diagnostics

ROOM = ROOT / "examples" / "room"
PLAN, WORLD = str(ROOM / "thermostat.icarus"), f"{ROOM / 'room.py'}:Room"
TRAIN = ["train", PLAN, "--world", WORLD, "--reward", str(ROOM / "thrifty.toml"), "--config", str(ROOM / "learner.toml"),
         "--seed", "4"]
# The room without its state() and restore(): a world that keeps no state.
STATELESS = (f"import sys\nsys.path.insert(0, {str(ROOM)!r})\nfrom room import Room\n\n\n"
             "class Plain(Room):\n    state = restore = None\n")


def behaviour(out: str) -> list[str]:
    """The tables printed, without the lines that say where the model went or how fast it trained."""
    return [line for line in out.splitlines() if line.startswith(("│", "┃")) or "behaviour over" in line]


def stopped_and_resumed(agent, cycles: int, at: int):
    """Three agents from ``agent()``: one trained ``cycles`` cycles, one stopped at ``at``, and a new one given the
    stopped one's state through JSON and trained on to ``cycles``."""
    whole, half, rest = agent(), agent(), agent()
    whole.train(cycles)
    half.train(at)
    rest.restore(json.loads(json.dumps(half.state())))
    rest.train(cycles - at)
    return whole, half, rest


def interrupted(command: list[str], out, cwd) -> str:
    """Run ``icarus`` with ``command --out out``, Ctrl-C it once its first checkpoint is written, and return its
    stderr, checking it stopped as Ctrl-C stops it: exit 130 and no traceback."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    process = subprocess.Popen([icarus_command(), *command, "--out", str(out)], cwd=cwd, env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not state_path(out).exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)  # until the training loop is under way
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in err, err
    return err


def test_ctrl_c_in_a_world_that_keeps_state_resumes_to_the_run_never_stopped(tmp_path):
    command = [*TRAIN, "--iterations", "80000", "--window", "30000", "--checkpoint", "5000"]
    whole = icarus(*command, "--out", str(tmp_path / "whole.json"), cwd=tmp_path)
    assert whole.returncode == 0, whole.stderr
    out = tmp_path / "stopped.json"
    err = interrupted(command, out, tmp_path)
    assert "rerun with --resume" in err and "to continue the run" in err
    reached = json.loads(out.read_text())["cycles"]
    assert json.loads(state_path(out).read_text())["cycles"] == reached and 0 < reached < 80000
    # Without --window: the checkpoint's, which the run's last checkpoint records again
    resumed = icarus(*[a for a in command if a not in ("--window", "30000")], "--resume", str(out), cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert "new run" not in resumed.stderr and "warning: this run" not in resumed.stderr
    assert (f"resuming exactly from {state_path(out)} at cycle {reached:,}: the run goes on as one uninterrupted "
            "run would") in " ".join(resumed.stderr.split())
    # The model (values and the window's behaviour), the checkpoint, the diagnostics and the tables printed
    assert json.loads(out.read_text()) == json.loads((tmp_path / "whole.json").read_text())
    assert json.loads(state_path(out).read_text()) == json.loads(state_path(tmp_path / "whole.json").read_text())
    assert load_diagnostics(out) == load_diagnostics(tmp_path / "whole.json")
    assert behaviour(resumed.stdout) == behaviour(whole.stdout) and "behaviour over the last 30,000" in resumed.stdout


def test_a_finished_run_trained_on_is_the_longer_run(tmp_path):
    """Trained to 2,000 cycles and on to 3,000, the window of 500 wholly after the first run's end: the model and
    the behaviour are those of one 3,000-cycle run; its diagnostics, joined, count every choice once."""
    whole = icarus(*TRAIN, "--iterations", "3000", "--window", "500", "--out", str(tmp_path / "whole.json"),
                   cwd=tmp_path)
    first = icarus(*TRAIN, "--iterations", "2000", "--window", "500", "--out", str(tmp_path / "part.json"),
                   cwd=tmp_path)
    more = icarus(*TRAIN, "--iterations", "3000", "--resume", str(tmp_path / "part.json"), cwd=tmp_path)
    assert whole.returncode == first.returncode == more.returncode == 0, whole.stderr + first.stderr + more.stderr
    assert json.loads((tmp_path / "part.json").read_text()) == json.loads((tmp_path / "whole.json").read_text())
    assert behaviour(more.stdout) == behaviour(whole.stdout)
    assert load_diagnostics(tmp_path / "part.json").choices == load_diagnostics(tmp_path / "whole.json").choices


def test_resuming_without_a_seed_continues_the_models_own(tmp_path):
    whole = icarus(*TRAIN, "--iterations", "1500", "--window", "300", "--out", str(tmp_path / "whole.json"),
                   cwd=tmp_path)
    first = icarus(*TRAIN, "--iterations", "1000", "--window", "300", "--out", str(tmp_path / "part.json"),
                   cwd=tmp_path)
    unseeded = TRAIN[:TRAIN.index("--seed")]
    more = icarus(*unseeded, "--iterations", "1500", "--resume", str(tmp_path / "part.json"), cwd=tmp_path)
    assert whole.returncode == first.returncode == more.returncode == 0, whole.stderr + first.stderr + more.stderr
    assert "new run" not in more.stderr, more.stderr
    assert json.loads((tmp_path / "part.json").read_text()) == json.loads((tmp_path / "whole.json").read_text())


def test_a_window_the_checkpoint_did_not_record_is_cut_to_what_it_can_cover(tmp_path):
    part = tmp_path / "part.json"
    assert icarus(*TRAIN, "--iterations", "2000", "--window", "1000", "--out", str(part), cwd=tmp_path).returncode == 0
    more = icarus(*TRAIN, "--iterations", "2500", "--resume", str(part), cwd=tmp_path)
    assert more.returncode == 0, more.stderr
    assert "a window of 1,000 cycles would start at cycle 1,501" in " ".join(more.stderr.split())
    assert "behaviour over the last 500 cycles" in more.stdout
    assert json.loads(part.read_text())["cycles"] == 2500


def test_a_world_that_keeps_no_state_trains_the_values_on_in_a_new_run(tmp_path):
    (tmp_path / "plain.py").write_text(STATELESS)
    command = [*TRAIN[:3], "plain.py:Plain", *TRAIN[4:], "--window", "500"]
    model = tmp_path / "plain.json"
    assert icarus(*command, "--iterations", "1000", "--out", str(model), cwd=tmp_path).returncode == 0
    assert not state_path(model).exists()
    more = icarus(*command, "--iterations", "1500", "--resume", str(model), cwd=tmp_path)
    assert more.returncode == 0, more.stderr
    said = " ".join(more.stderr.split())
    assert "plain.json's values train on in a new run of plain.py:Plain, not as one uninterrupted run" in said
    assert "keeps no state" in said and not state_path(model).exists()


def test_a_checkpoint_of_other_settings_or_a_damaged_one_is_said(tmp_path):
    model = tmp_path / "m.json"
    assert icarus(*TRAIN, "--iterations", "1000", "--window", "500", "--out", str(model), cwd=tmp_path).returncode == 0
    other = icarus(*TRAIN[:-1], "5", "--iterations", "1500", "--resume", str(model), "--out", str(tmp_path / "o.json"),
                   cwd=tmp_path)
    assert other.returncode == 0 and "seed: 5 (checkpoint: 4)" in other.stderr and "new run" in other.stderr
    saved = json.loads(state_path(model).read_text())
    for damage, says in ((lambda s: s["agent"]["world"].pop("minute"), "malformed training checkpoint: 'minute'"),
                         (lambda s: s["agent"]["learner"].update(cycle="late"), "malformed training checkpoint"),
                         (lambda s: s["tally"].update(cycles=-1), "malformed training checkpoint"),
                         (lambda s: s.update(window_from="x"), "window_from: expected a whole number")):
        state = json.loads(json.dumps(saved))
        damage(state)
        state_path(model).write_text(json.dumps(state))
        result = icarus(*TRAIN, "--iterations", "1500", "--resume", str(model), "--out", str(tmp_path / "d.json"),
                        cwd=tmp_path)
        assert result.returncode == 1 and says in result.stderr and "Traceback" not in result.stderr, result.stderr


def test_a_world_whose_state_json_cannot_hold_is_a_clear_error(tmp_path):
    (tmp_path / "odd.py").write_text(f"import sys\nsys.path.insert(0, {str(ROOM)!r})\nfrom room import Room\n\n\n"
                                     "class Odd(Room):\n    def state(self):\n        return {1, 2}\n")
    result = icarus(*TRAIN[:3], "odd.py:Odd", *TRAIN[4:], "--iterations", "600", "--out", str(tmp_path / "m.json"),
                    cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "the world's state() returned what JSON cannot hold" in result.stderr, result.stderr
    assert "training thrifty" not in result.stderr  # said before the first cycle


def test_an_agents_state_restored_in_a_new_agent_goes_on_as_the_agent_would(monkeypatch):
    """In Python: Agent.state() at cycle 1,234 of 3,000, through JSON, restored in a new agent of the same
    program, world, reward and seed: the same model, rewards, episode returns and diagnostics at the end."""
    from icarus_lang.agent import Agent, Tally

    monkeypatch.syspath_prepend(str(ROOM))
    from room import Room

    def agent(world=None):
        made = Agent(PLAN, world or Room(seed=2), reward=str(ROOM / "cosy.toml"), seed=2)
        made.record_diagnostics(None, 1000)
        return made

    whole, half, rest = stopped_and_resumed(agent, 3000, 1234)
    assert rest.model().to_json() == whole.model().to_json() and rest.report() == whole.report()
    assert (rest.reward_sum, rest.returns, rest.cycle) == (whole.reward_sum, whole.returns, 3000)

    class Plain(Room):
        state = restore = None

    with pytest.raises(ValueError, match="Plain defines no state"):
        agent(Plain(seed=2)).state()
    tally = Tally(Room().reward_features)
    with pytest.raises(ValueError, match="a tally of the features"):
        tally.restore({**tally.state(), "sums": {"warmth": 0.0}})


def test_a_checkpoint_ahead_of_its_model_or_out_of_step_with_itself_is_refused(tmp_path):
    """Killed between the checkpoint's write and the model's, the checkpoint is the newer: it decides how far the
    run has come. Counts that disagree with each other are a damaged checkpoint."""
    ahead, behind = tmp_path / "a.json", tmp_path / "b.json"
    assert icarus(*TRAIN, "--iterations", "2000", "--out", str(ahead), cwd=tmp_path).returncode == 0
    assert icarus(*TRAIN, "--iterations", "1000", "--out", str(behind), cwd=tmp_path).returncode == 0
    ahead.write_text(behind.read_text())  # the model of cycle 1,000 beside the checkpoint of 2,000
    result = icarus(*TRAIN, "--iterations", "1500", "--resume", str(ahead), cwd=tmp_path)
    assert result.returncode == 1 and "a.state.json has trained 2,000 cycles already" in result.stderr, result.stderr
    saved = json.loads(state_path(ahead).read_text())
    for key, value in (("cycles", 1000), ("start", -3), ("window", 0)):
        state_path(ahead).write_text(json.dumps({**saved, key: value}))
        result = icarus(*TRAIN, "--iterations", "3000", "--resume", str(ahead), cwd=tmp_path)
        assert result.returncode == 1 and "Traceback" not in result.stderr and f"a.state.json: {key}:" in result.stderr
    assert json.loads(ahead.read_text())["cycles"] == 1000  # nothing written


@pytest.mark.parametrize("late, said", [
    ("raise OSError('disk gone')",
     "the world's state() failed: OSError: disk gone (at late.py:12) at cycle 2,000: the run goes on"),
    # Checked before the first cycle, a state() may still return a tuple later: restore() would get a list.
    ("return {**super().state(), 'late': (1, 2)}",
     "the world's state() returned values that JSON gives back otherwise (tuples come back as lists, number keys "
     "as strings); return lists, string keys and plain numbers at cycle 2,000: the run goes on"),
])
def test_a_world_state_that_fails_late_stops_the_checkpoints_and_the_run_goes_on(tmp_path, late, said):
    (tmp_path / "late.py").write_text(
        f"import sys\nsys.path.insert(0, {str(ROOM)!r})\nfrom room import Room\n\n\n"
        "class Late(Room):\n    calls = 0\n\n    def state(self):\n        Late.calls += 1\n"
        f"        if Late.calls > 2:\n            {late}\n        return super().state()\n")
    model = tmp_path / "m.json"
    result = icarus(*TRAIN[:3], "late.py:Late", *TRAIN[4:], "--iterations", "3000", "--checkpoint", "1000",
                    "--out", str(model), cwd=tmp_path)
    assert result.returncode == 0 and "Traceback" not in result.stderr, result.stderr
    assert said in " ".join(result.stderr.split())
    assert json.loads(model.read_text())["cycles"] == 3000 and not state_path(model).exists()


def test_what_the_checkpoints_need_of_a_world_is_said_before_training(tmp_path):
    base = f"import sys\nsys.path.insert(0, {str(ROOM)!r})\nfrom room import Room\nfrom icarus_lang.agent import Tally\n\n\n"
    (tmp_path / "tuples.py").write_text(base + "class Tuples(Room):\n    def state(self):\n"
                                               "        return {'minute': (self.minute,)}\n")
    (tmp_path / "tallied.py").write_text(base + "class Counts:\n    def __init__(self):\n        self.t = Tally({})\n"
                                                "    def __getattr__(self, name):\n        if name in ('state', 'restore'):\n"
                                                "            raise AttributeError(name)\n        return getattr(self.t, name)\n\n\n"
                                                "class Tallied(Room):\n    def tally(self):\n        return Counts()\n")
    tuples = icarus(*TRAIN[:3], "tuples.py:Tuples", *TRAIN[4:], "--iterations", "500", cwd=tmp_path)
    assert tuples.returncode == 1 and "JSON gives back otherwise (tuples come back as lists" in tuples.stderr
    tallied = icarus(*TRAIN[:3], "tallied.py:Tallied", *TRAIN[4:], "--iterations", "500", "--out",
                     str(tmp_path / "t.json"), cwd=tmp_path)
    assert tallied.returncode == 0, tallied.stderr
    assert "its tally() gives a Counts without state() and restore()" in " ".join(tallied.stderr.split())
    assert not state_path(tmp_path / "t.json").exists()


def test_the_same_world_file_named_another_way_is_the_same_run(tmp_path):
    model = tmp_path / "m.json"
    assert icarus(*TRAIN, "--iterations", "1000", "--out", str(model), cwd=tmp_path).returncode == 0
    relative = os.path.relpath(ROOM / "room.py", tmp_path) + ":Room"
    more = icarus(*TRAIN[:3], relative, *TRAIN[4:], "--iterations", "1500", "--resume", str(model), cwd=tmp_path)
    assert more.returncode == 0 and "new run" not in more.stderr, more.stderr


def test_a_resumed_runs_exploration_warning_is_about_the_window_it_reports(tmp_path):
    """Exploration ends at cycle 4,000 (the room's learner.toml); resumed without --window, the run reports the
    checkpoint's window of 500 cycles, and the warning asks for 4,500 cycles, not 4,000 plus the default's."""
    model = tmp_path / "m.json"
    assert icarus(*TRAIN, "--iterations", "2000", "--window", "500", "--out", str(model), cwd=tmp_path).returncode == 0
    more = icarus(*TRAIN, "--iterations", "2500", "--resume", str(model), cwd=tmp_path)
    assert more.returncode == 0 and "behaviour over the last 500 cycles" in more.stdout, more.stderr
    assert "use at least 4,500 cycles for this window" in " ".join(more.stderr.split()), more.stderr


def test_a_checkpoint_older_than_its_model_is_not_resumed(tmp_path):
    """A run that writes no checkpoint (its world keeps no state) removes the one beside the model it replaces;
    a checkpoint older than the model beside it (left by an earlier run) is not continued either."""
    (tmp_path / "plain.py").write_text(STATELESS)
    model = tmp_path / "m.json"
    assert icarus(*TRAIN, "--iterations", "1000", "--out", str(model), cwd=tmp_path).returncode == 0
    older = state_path(model).read_text()
    plain = icarus(*TRAIN[:3], "plain.py:Plain", *TRAIN[4:], "--iterations", "1500", "--resume", str(model),
                   cwd=tmp_path)
    assert plain.returncode == 0 and not state_path(model).exists(), plain.stderr
    state_path(model).write_text(older)  # the checkpoint of cycle 1,000 beside the model of 1,500
    again = icarus(*TRAIN, "--iterations", "2000", "--resume", str(model), cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "is of cycle 1,000, older than the model's 1,500" in " ".join(again.stderr.split())
    assert json.loads(model.read_text())["cycles"] == 2000


def test_a_checkpoint_at_an_episodes_end_keeps_its_last_update_for_the_diagnostics(monkeypatch):
    """The room's evenings are 60 cycles: at cycle 3,000 one has just ended, and its terminal update's TD error
    is counted by the diagnostics in the next cycle. Saved there and restored, the learning curve is the run's."""
    from icarus_lang.agent import Agent

    monkeypatch.syspath_prepend(str(ROOM))
    from room import Room

    def agent():
        made = Agent(PLAN, Room(seed=5), reward=str(ROOM / "thrifty.toml"), seed=5)
        made.record_diagnostics(None, 2000)
        return made

    whole, half, rest = stopped_and_resumed(agent, 5000, 3000)
    assert half.learner.td_error is not None  # the terminal update's, not yet counted when it was saved
    assert rest.report() == whole.report()


def test_a_tally_whose_state_fails_is_said_before_training(tmp_path):
    (tmp_path / "bad_tally.py").write_text(
        f"import sys\nsys.path.insert(0, {str(ROOM)!r})\nfrom room import Room\nfrom icarus_lang.agent import Tally\n\n\n"
        "class Broken(Tally):\n    def state(self):\n        raise RuntimeError('no')\n\n\n"
        "class Tallied(Room):\n    def tally(self):\n        return Broken(self.reward_features)\n")
    result = icarus(*TRAIN[:3], "bad_tally.py:Tallied", *TRAIN[4:], "--iterations", "500", cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert "the tally's state() failed: RuntimeError: no (at bad_tally.py:9)" in result.stderr
    assert "training thrifty" not in result.stderr


@pytest.mark.parametrize("world, tally, said", [
    ({"minute": (1,)}, {"n": 1}, "--world: state: the world's state() returned values that JSON gives back otherwise"),
    ({"minute": 1}, {"n": (1,)}, "--world: tally: the tally's state() returned values that JSON gives back otherwise"),
    ({"minute": 1}, {"n": object()}, "--world: tally: the tally's state() returned what JSON cannot hold"),
    ({"minute": float("nan")}, {"n": 1}, "--world: state: the world's state() returned what JSON cannot hold"),
])
def test_a_checkpoint_that_json_cannot_keep_names_whose_state_it_is(tmp_path, world, tally, said):
    from types import SimpleNamespace

    from icarus_lang.agent_checkpoint import Where, save
    from icarus_lang.errors import ConfigError

    agent = SimpleNamespace(state=lambda: {"world": world, "cycle": 5})
    with pytest.raises(ConfigError) as raised:
        save(agent, SimpleNamespace(state=lambda: tally), {}, Where(0, 5, 10, 0), tmp_path / "m.json")
    assert str(raised.value).startswith(said)
    assert not state_path(tmp_path / "m.json").exists()
