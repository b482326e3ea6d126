"""``icarus train PLAN --env ID --binding FILE``: the real command on a Gymnasium env, and its user errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_cli import ROOT, icarus

from icarus_lang.envs import GymAgent, GymWorld

PLAN, BINDING = str(ROOT / "plans" / "cartpole.icarus"), str(ROOT / "bindings" / "cartpole.toml")


def test_train_on_cartpole_saves_a_model_that_evaluates(tmp_path):
    out = tmp_path / "cartpole.json"
    result = icarus("train", PLAN, "--env", "CartPole-v1", "--binding", BINDING, "--iterations", "3000",
                    "--window", "1000", "--out", str(out), "--checkpoint", "1000", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "CartPole-v1: mean episode return" in result.stdout and "(the env's reward)" in result.stdout
    assert "action:push-left" in result.stdout and "Steer" in result.stdout
    model = json.loads(out.read_text())
    assert model["world"] == {"env": "CartPole-v1", "binding": BINDING, "seed": 0}
    assert model["reward"]["weights"] == {"failure": -1.0}  # the binding's [reward]
    assert model["cycles"] == 3000  # the bootstraps where CartPole's time ran out are not cycles
    world = GymWorld("CartPole-v1", BINDING, seed=50)
    frozen = GymAgent.load(out, world).greedy()
    assert type(frozen) is GymAgent and frozen.learner.settings.learn is False
    frozen.run(500)
    assert world.returns  # the model drives the env again, from the Python API
    assert "reward_centering" not in result.stderr
    # icarus show checks the plan against the env's names: those of the model's world, or of --env
    for args in (["show", "--model", str(out)], ["show", PLAN, "--env", "CartPole-v1", "--binding", BINDING,
                                                   "--model", str(out)]):
        shown = icarus(*args, cwd=tmp_path)
        assert shown.returncode == 0, shown.stderr
        assert "choice point" in shown.stdout and "Push-toward" in shown.stdout and "coefficient" in shown.stdout
        assert "choices: training" in shown.stdout  # the diagnostics saved beside the model
    # With FILE too: the model's world, unless --world names another (the freeway has no pole-angle sensor)
    planned = icarus("show", PLAN, "--model", str(out), cwd=tmp_path)
    assert planned.returncode == 0 and "Push-toward" in planned.stdout, planned.stderr
    freeway = icarus("show", PLAN, "--world", "freeway", "--model", str(out), cwd=tmp_path)
    assert freeway.returncode == 1 and "unknown plan or function pole-angle" in freeway.stderr
    assert "note:" not in freeway.stderr  # the world was asked for, not the model's
    # Another world's plan with the model: checked in the model's world, and the errors end by saying so
    drive = str(ROOT / "plans" / "drive.icarus")
    for command in ("show", "run"):
        other = icarus(command, drive, "--model", str(out), cwd=tmp_path)
        assert other.returncode == 1 and "unknown plan or function time-to-impact" in other.stderr
        assert other.stderr.strip().splitlines()[-1] == (
            f"note: {out} was trained in the env CartPole-v1, so the plan was checked against its names; --world, "
            "--env or --binding names another world")
    # icarus run without FILE: the plan and env the model was trained on; its plan and binding moved beside it
    data = json.loads(out.read_text())
    data["plan"]["file"], data["world"]["binding"] = "gone/cartpole.icarus", "gone/cartpole.toml"
    moved = tmp_path / "moved"
    moved.mkdir()
    (moved / "cartpole.json").write_text(json.dumps(data))
    for source in (PLAN, BINDING):
        (moved / Path(source).name).write_text(Path(source).read_text())
    driven = icarus("run", "--model", str(moved / "cartpole.json"), "--cycles", "300", "--seed", "4", cwd=tmp_path)
    assert driven.returncode == 0, driven.stderr
    assert driven.stdout == icarus("run", PLAN, "--binding", BINDING, "--model", str(out), "--cycles", "300",
                                   "--seed", "4", cwd=tmp_path).stdout


def test_reward_centring_asked_for_in_an_episodic_env_is_said_not_to_apply(tmp_path):
    config = tmp_path / "centred.toml"
    config.write_text("[learner]\nreward_centering = 0.01\n")
    result = icarus("train", PLAN, "--env", "CartPole-v1", "--binding", BINDING, "--iterations", "300",
                    "--window", "100", "--out", str(tmp_path / "m.json"), "--config", str(config), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert f"{config}: reward_centering is not applied: CartPole-v1 ends episodes" in result.stderr


def test_the_binding_names_its_env_and_a_reward_table_overrides_the_bindings(tmp_path):
    table = tmp_path / "upright.toml"
    table.write_text('name = "keep it up"\n[weights]\nreward = 1.0\n')
    out = tmp_path / "m.json"
    result = icarus("train", PLAN, "--binding", BINDING, "--reward", str(table), "--iterations", "600",
                    "--window", "300", "--out", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(out.read_text())["reward"]["weights"] == {"reward": 1.0}


@pytest.mark.parametrize("args, code, message", [
    (("--env", "CartPole-v1"), 1, "--env needs a binding file"),
    (("--env", "NoSuchEnv-v0", "--binding", BINDING), 1, "--env: Environment `NoSuchEnv` doesn't exist"),
    (("--env", "Pendulum-v1", "--binding", BINDING), 1, "not Discrete"),
    (("--env", "CartPole-v1", "--binding", BINDING, "--world", "x.py:make"), 2, "--env and --world name two worlds"),
    (("--env", "CartPole-v1", "--binding", BINDING, "--density", "high"), 2, "--density sets up the freeway"),
])
def test_a_mistake_is_one_clear_line(tmp_path, args, code, message):
    result = icarus("train", PLAN, *args, "--iterations", "10", cwd=tmp_path)
    assert result.returncode == code, result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr


def test_the_freeway_still_needs_a_reward_table(tmp_path):
    result = icarus("train", str(ROOT / "plans" / "drive.icarus"), "--iterations", "10", cwd=tmp_path)
    assert result.returncode == 2 and "missing option --reward" in result.stderr


def test_an_env_id_that_gymnasium_lacks_is_named_where_it_was_given(tmp_path):
    binding = tmp_path / "typo.toml"
    text = Path(BINDING).read_text()
    assert '\nenv = "CartPole-v1"' in text
    binding.write_text(text.replace('\nenv = "CartPole-v1"', '\nenv = "CartPol-v1"'))
    from_binding = icarus("run", PLAN, "--binding", str(binding), "--cycles", "10", cwd=tmp_path)
    assert from_binding.returncode == 1 and f"error: {binding}: env: Environment `CartPol` doesn't exist" in \
        " ".join(from_binding.stderr.split())
    from_option = icarus("run", PLAN, "--binding", BINDING, "--env", "CartPol-v1", "--cycles", "10", cwd=tmp_path)
    assert from_option.returncode == 1 and "error: --env: Environment `CartPol` doesn't exist" in from_option.stderr


def test_a_freeway_option_with_an_env_says_what_sets_the_env_up(tmp_path):
    result = icarus("train", PLAN, "--binding", BINDING, "--density", "high", cwd=tmp_path)
    assert result.returncode == 2 and result.stderr.strip() == (
        "error: --density sets up the freeway; a Gymnasium env is set up by gymnasium.make and its binding")


def test_ctrl_c_on_an_env_resumes_to_the_run_never_stopped_and_an_edited_binding_starts_a_new_run(tmp_path):
    import shutil

    from test_world_resume import behaviour, interrupted

    from icarus_lang.checkpoint import state_path
    from icarus_lang.models import load_diagnostics

    binding = tmp_path / "cartpole.toml"
    shutil.copy(BINDING, binding)
    command = ["train", PLAN, "--binding", str(binding), "--iterations", "30000", "--window", "9000",
               "--checkpoint", "1000", "--seed", "3"]
    whole = icarus(*command, "--out", str(tmp_path / "whole.json"), cwd=tmp_path)
    assert whole.returncode == 0, whole.stderr
    out = tmp_path / "stopped.json"
    assert "to continue the run" in interrupted(command, out, tmp_path)
    reached = json.loads(out.read_text())["cycles"]
    assert 0 < reached < 30000
    resumed = icarus(*command, "--resume", str(out), cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming exactly from {state_path(out)} at cycle {reached:,}" in " ".join(resumed.stderr.split())
    assert json.loads(out.read_text()) == json.loads((tmp_path / "whole.json").read_text())
    assert load_diagnostics(out) == load_diagnostics(tmp_path / "whole.json")
    returns = [line for line in whole.stdout.splitlines() if line.startswith("CartPole-v1: mean episode return")]
    assert returns and behaviour(resumed.stdout) == behaviour(whole.stdout)
    assert [line for line in resumed.stdout.splitlines() if line.startswith("CartPole-v1: mean")] == returns
    # An edited binding is another world (its sensors, actions and features may differ, its reward not): the
    # checkpoint is not this run's.
    binding.write_text(binding.read_text() + "# edited\n")
    other = icarus(*command, "--iterations", "31000", "--resume", str(out), cwd=tmp_path)
    assert other.returncode == 0, other.stderr
    said = " ".join(other.stderr.split())
    assert "this run's settings differ from the checkpoint's (world:" in said, said
    assert "values train on in a new run of CartPole-v1" in said


def test_train_against_fixed_policies_on_an_env_compares_the_returns_per_episode_too(tmp_path):
    """MountainCar pays -1 a step whatever the policy: per cycle every policy ties, per episode they do not."""
    out = tmp_path / "mc.json"
    result = icarus("train", str(ROOT / "plans" / "mountaincar.icarus"), "--binding",
                    str(ROOT / "bindings" / "mountaincar.toml"), "--iterations", "3000", "--window", "1000",
                    "--against", "first", "--out", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    rows = {line.split("│")[1].strip(): line.split("│")[2:-1] for line in result.stdout.splitlines()
            if line.startswith("│ trained") or line.startswith("│ first")}
    trained, first = (float(rows[name][-1]) for name in ("trained", "first"))
    assert trained == json.loads(out.read_text())["metrics"]["return"]  # the window's return per episode
    assert first == -200  # heading straight for the goal never reaches it: every episode cut at 200 steps
    assert "earns exactly as much as first (a tie, not a win)" in result.stdout
    assert (trained > first) == ("per episode ended in the window it returns more than first" in result.stdout)


# Two envs of CartPole's spaces, registered as module:id for gymnasium.make: one drawing from a random stream of
# its own, which no world state can replay, and one whose observation holds an infinity, which JSON cannot hold,
# and whose reward is infinite at its seventh step.
ENVS = '''
import gymnasium, numpy as np

class Base(gymnasium.Env):
    observation_space, action_space = gymnasium.make("CartPole-v1").observation_space, gymnasium.spaces.Discrete(2)
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.steps = 0
        return np.zeros(4, dtype=np.float32), {}

class Gusty(Base):
    def __init__(self):
        self.gusts = np.random.default_rng()
    def step(self, action):
        self.steps += 1
        return np.full(4, self.gusts.random(), dtype=np.float32), 1.0, False, self.steps == 50, {}

class Infinite(Base):
    def step(self, action):
        self.steps += 1
        return np.array([np.inf, 0, 0, 0], dtype=np.float32), np.inf if self.steps == 7 else 0.0, False, False, {}

gymnasium.register("Gusty-v0", entry_point=Gusty)
gymnasium.register("Infinite-v0", entry_point=Infinite)
'''


def envs_command(tmp_path, *args):
    import os
    import subprocess

    from test_cli import icarus_command

    (tmp_path / "myenvs.py").write_text(ENVS)
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "COLUMNS": "200"}
    return subprocess.run([icarus_command(), *args], cwd=tmp_path, capture_output=True, text=True, env=env,
                          timeout=180)


def test_an_env_that_cannot_be_resumed_exactly_trains_its_values_on_and_an_infinite_reward_is_said(tmp_path):
    train = ["train", PLAN, "--binding", BINDING, "--iterations", "600", "--window", "200", "--checkpoint", "100"]
    # Stopped 25 steps into an episode: the gusts since its reset are what cannot be replayed.
    first = envs_command(tmp_path, *train, "--env", "myenvs:Gusty-v0", "--iterations", "625", "--out", "gusty.json")
    assert first.returncode == 0 and (tmp_path / "gusty.state.json").exists(), first.stderr
    more = envs_command(tmp_path, *train, "--env", "myenvs:Gusty-v0", "--iterations", "700", "--resume", "gusty.json")
    said = " ".join(more.stderr.split())
    assert more.returncode == 0 and "Traceback" not in said, said
    assert "Gusty-v0 did not come back to the observation it had" in said and "resuming exactly" not in said
    assert "gusty.json's values train on in a new run of myenvs:Gusty-v0, not as one uninterrupted run" in said
    # An infinite observation is kept by its digest: checkpoints as any env's. An infinite reward (at step 7) is the
    # env's mistake, said with its cycle, and the model of the last checkpoint is kept.
    inf = [*train, "--env", "myenvs:Infinite-v0", "--checkpoint", "5", "--out", "inf.json"]
    before = envs_command(tmp_path, *inf, "--iterations", "6", "--window", "6")
    assert before.returncode == 0 and (tmp_path / "inf.state.json").exists(), before.stderr
    infinite = envs_command(tmp_path, *inf)
    said = " ".join(infinite.stderr.split())
    assert infinite.returncode == 1 and "Traceback" not in said, said
    assert "in cycle 7: ValueError: the env's reward for the step was inf: an env's rewards must be finite" in said
    assert "the model saved at cycle 5 is kept in inf.json" in said


def test_a_binding_of_the_same_contents_elsewhere_resumes_the_same_run(tmp_path):
    import shutil

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.copy(BINDING, elsewhere / "cartpole.toml")
    train = ["train", PLAN, "--iterations", "600", "--window", "200"]
    assert icarus(*train, "--binding", BINDING, "--out", str(tmp_path / "m.json"), cwd=tmp_path).returncode == 0
    more = icarus(*train, "--binding", str(elsewhere / "cartpole.toml"), "--iterations", "700", "--resume",
                  str(tmp_path / "m.json"), cwd=tmp_path)
    assert more.returncode == 0 and "resuming exactly" in " ".join(more.stderr.split()), more.stderr
    # A damaged world state is the checkpoint's error, said before anything claims an exact resume.
    state = tmp_path / "m.state.json"
    data = json.loads(state.read_text())
    data["agent"]["world"]["obs"] = [0.0, 0.0, 0.0, 0.0]
    state.write_text(json.dumps(data))
    damaged = icarus(*train, "--binding", BINDING, "--iterations", "800", "--resume", str(tmp_path / "m.json"),
                     cwd=tmp_path)
    said = " ".join(damaged.stderr.split())
    assert damaged.returncode == 1 and "resuming exactly" not in said and "Traceback" not in said, said
    assert f"{state}: agent.world: malformed training checkpoint: obs: expected the observation's digest" in said
