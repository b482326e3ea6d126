"""``icarus check`` and ``icarus run`` with ``--env ID --binding FILE``: the real command, as ``train --env``."""

from __future__ import annotations

import re

import pytest
from test_cli import ROOT, icarus

from icarus_lang.agent import Agent
from icarus_lang.envs import GymWorld

PLAN, BINDING = str(ROOT / "plans" / "cartpole.icarus"), str(ROOT / "bindings" / "cartpole.toml")


def test_check_reads_the_names_the_binding_gives_the_env(tmp_path):
    result = icarus("check", PLAN, "--env", "CartPole-v1", "--binding", BINDING, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "ok" in result.stdout and "1 choice point" in result.stdout and "top plan Balance" in result.stdout
    result = icarus("check", str(ROOT / "plans" / "drive.icarus"), "--binding", BINDING, cwd=tmp_path)
    assert result.returncode == 1 and "unknown" in result.stderr  # the freeway's sensors are not CartPole's


def test_run_reports_the_untrained_skills_behaviour_and_the_envs_returns(tmp_path):
    result = icarus("run", PLAN, "--env", "CartPole-v1", "--binding", BINDING, "--cycles", "1500", "--window",
                    "1000", "--seed", "4", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    # The same skill, world and seed from the Python API: the first applicable option, returns counted
    # from the episodes ended in the last 1,000 cycles.
    world = GymWorld("CartPole-v1", BINDING, seed=4)
    agent = Agent(PLAN, world, reward=world.default_reward).greedy()
    agent.run(500)
    first = len(world.returns)
    agent.run(1000)
    returns = world.returns[first:]
    assert f"over the {len(returns):,} episodes ended in the last 1,000 cycles" in result.stdout
    assert f"mean episode return {sum(returns) / len(returns):,.1f} (the env's reward)" in result.stdout
    assert re.search(r"action:push-left\s*│", result.stdout) and "behaviour over 1,000 cycles" in result.stdout


def test_run_drives_a_trained_model_greedily(tmp_path):
    model = tmp_path / "m.json"
    trained = icarus("train", PLAN, "--binding", BINDING, "--iterations", "800", "--window", "400", "--out",
                     str(model), cwd=tmp_path)
    assert trained.returncode == 0, trained.stderr
    result = icarus("run", PLAN, "--binding", BINDING, "--model", str(model), "--cycles", "600", "--seed", "9",
                    cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    world = GymWorld("CartPole-v1", BINDING, seed=9)
    Agent.load(model, world, program=PLAN).greedy().run(600)
    mean = sum(world.returns) / len(world.returns)
    assert f"mean episode return {mean:,.1f} (the env's reward) over the {len(world.returns):,} episodes" in result.stdout


@pytest.mark.parametrize("command", [("check", PLAN), ("run", PLAN, "--cycles", "10")])
@pytest.mark.parametrize("args, code, message", [
    (("--env", "CartPole-v1"), 1, "--env needs a binding file"),
    (("--env", "NoSuchEnv-v0", "--binding", BINDING), 1, "--env: Environment `NoSuchEnv` doesn't exist"),
    (("--env", "Pendulum-v1", "--binding", BINDING), 1, "not Discrete"),
    (("--env", "CartPole-v1", "--binding", BINDING, "--world", "x.py:make"), 2, "--env and --world name two worlds"),
])
def test_a_mistake_is_one_clear_line(tmp_path, command, args, code, message):
    result = icarus(*command, *args, cwd=tmp_path)
    assert result.returncode == code, result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr


def test_freeway_options_are_refused_with_an_env(tmp_path):
    result = icarus("run", PLAN, "--binding", BINDING, "--density", "high", cwd=tmp_path)
    assert result.returncode == 2 and "--density sets up the freeway" in result.stderr
    vocabulary = tmp_path / "v.toml"
    vocabulary.write_text("")
    result = icarus("check", PLAN, "--binding", BINDING, "--vocabulary", str(vocabulary), cwd=tmp_path)
    assert result.returncode == 2 and "--env and --vocabulary name two vocabularies" in result.stderr
