"""``icarus experiment PLAN --world MODULE:FACTORY --reward ...`` (and ``--env``): the real command on examples/room."""

from __future__ import annotations

import csv
import json
import shutil

import pytest
from test_cli import ROOT, icarus

from icarus_lang.agent import Agent, Tally
from icarus_lang.settings import load_settings
from icarus_lang.world_loader import load_world

ROOM = ROOT / "examples" / "room"
PLAN, WORLD, LEARNER = str(ROOM / "thermostat.icarus"), f"{ROOM / 'room.py'}:Room", str(ROOM / "learner.toml")
COSY, THRIFTY = str(ROOM / "cosy.toml"), str(ROOM / "thrifty.toml")
CYCLES, WINDOW = 3000, 1200


def experiment(tmp_path, *args, rewards=(COSY, THRIFTY)):
    options = [a for r in rewards for a in ("--reward", r)]
    return icarus("experiment", PLAN, "--world", WORLD, *options, "--runs", "3", "--cycles", str(CYCLES), "--window",
                  str(WINDOW), "--config", LEARNER, "--out", str(tmp_path / "out"), "--workers", "2", *args,
                  cwd=tmp_path)


def window_tally(seed: int, reward: str | None = None, policy: str | None = None) -> dict:
    """A run computed here with the Agent API: the last WINDOW of CYCLES cycles in Room(seed)."""
    from icarus_lang.experiments.policies import chooser

    world = load_world(WORLD, seed)
    if policy:
        agent = Agent(PLAN, world, chooser=chooser(policy, seed))
    else:
        agent = Agent(PLAN, world, reward=reward, learner=load_settings(LEARNER, ("learner",)).learner, seed=seed)
    tally = Tally(world.reward_features)
    for cycle in range(CYCLES):
        step = agent.step()
        if cycle >= CYCLES - WINDOW:
            tally.record(step)
    return tally.summary()


def rows(tmp_path) -> dict[tuple[str, int], dict]:
    with open(tmp_path / "out" / "runs.csv") as f:
        return {(r["driver"], int(r["seed"])): r for r in csv.DictReader(f)}


def test_every_run_is_the_agent_apis_and_the_tables_agents_differ(tmp_path):
    result = experiment(tmp_path)
    assert result.returncode == 0, result.stderr
    found = rows(tmp_path)
    assert set(found) == {(d, s) for d in ("cosy", "thrifty", "policy-first", "policy-random") for s in range(3)}
    for (driver, seed), reward, policy in [(("thrifty", 1), THRIFTY, None), (("cosy", 2), COSY, None),
                                           (("policy-random", 0), None, "random"), (("policy-first", 1), None, "first")]:
        mine = window_tally(seed, reward, policy)
        row = found[(driver, seed)]
        for key in ("action:burner", "mean:energy", "mean:comfort"):
            assert float(row[key] or 0) == pytest.approx(mine.get(key, 0.0), abs=1e-12), (driver, key)
        if reward:
            assert float(row["window_reward"]) == pytest.approx(mine["reward"], abs=1e-9)
            assert float(row["return"]) == pytest.approx(mine["return"], abs=1e-9)
    pump = {d: sorted(float(found[(d, s)]["action:pump"] or 0) for s in range(3)) for d in ("cosy", "thrifty")}
    assert pump["thrifty"][0] > pump["cosy"][-1] + 0.2  # every thrifty run pumps more than every cosy one
    assert all(float(found[("policy-first", s)]["action:pump"] or 0) == 0 for s in range(3))  # the burner comes first
    out = result.stdout
    assert "reward per cycle over the last 1,200 cycles" in out and "behaviour over the last 1,200 cycles" in out
    assert "policy quality" in out and "reward table identified from one run: 100% (6/6, chance 50%)" in out
    assert "nearest centroid, leave one out, over action shares and feature means" in out
    confusion = [line for line in out.splitlines() if line.startswith("│ cosy ")][-1]  # the last table's
    assert len(confusion) < 40, confusion  # two counts, no column stretched
    assert "12 runs made" in out
    # Titles and captions are not padded out to their table's width (Rich's "left" justify would).
    assert not [line for line in out.splitlines() if line.endswith("  ")]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    thrifty = next(r for r in summary["quality"] if r["driver"] == "thrifty")
    assert thrifty["fixed"]["first"]["trained_wins"] == 3  # thrifty's pump beats the burner on its own reward
    assert "experiment in" in result.stderr and "run 12/12" in result.stderr  # progress on stderr


def test_a_rerun_reuses_the_saved_runs_and_redoes_an_edited_tables(tmp_path):
    cosy, thrifty = tmp_path / "cosy.toml", tmp_path / "thrifty.toml"
    shutil.copy(COSY, cosy)
    shutil.copy(THRIFTY, thrifty)
    tables = (str(cosy), str(thrifty))
    first = experiment(tmp_path, "--runs", "2", "--policies", "first", rewards=tables)
    assert first.returncode == 0 and "6 runs made" in first.stdout, first.stderr
    again = experiment(tmp_path, "--runs", "2", "--policies", "first", rewards=tables)
    assert "0 runs made" in again.stdout and "6 reused" in again.stdout
    cosy.write_text(cosy.read_text().replace("energy = -0.1", "energy = -0.2"))
    edited = experiment(tmp_path, "--runs", "2", "--policies", "first", rewards=tables)
    assert "2 runs made" in edited.stdout and "4 reused" in edited.stdout


def test_an_experiment_on_a_gymnasium_env_trains_by_the_bindings_reward(tmp_path):
    result = icarus("experiment", str(ROOT / "plans" / "cartpole.icarus"), "--binding",
                    str(ROOT / "bindings" / "cartpole.toml"), "--runs", "2", "--cycles", "800", "--window", "400",
                    "--policies", "first", "--out", str(tmp_path / "out"), "--workers", "2", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    found = rows(tmp_path)
    assert set(found) == {("cartpole", 0), ("cartpole", 1), ("policy-first", 0), ("policy-first", 1)}
    assert found[("policy-first", 0)]["mean:reward"] == "1.0"  # CartPole's reward: 1 a step
    assert float(found[("policy-first", 0)]["episode:reward"]) > 5  # the env's return: steps balanced
    # Episodes end, so the report compares each run's mean return per episode as well, paired by seed.
    assert "policy quality per episode" in result.stdout
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    (row,) = summary["episode_quality"]
    # A run that ended no episode in the window has no return (trained seed 1 balances all 400 cycles).
    ended = {key: float(r["return:cartpole"]) for key, r in found.items() if r["return:cartpole"]}
    seeds = [s for s in (0, 1) if ("cartpole", s) in ended and ("policy-first", s) in ended]
    assert seeds and row["fixed"]["first"]["n"] == len(seeds)
    mine = [ended[("cartpole", s)] for s in seeds]
    assert row["trained"]["mean"] == pytest.approx(sum(v for (d, _), v in ended.items() if d == "cartpole")
                                                   / sum(d == "cartpole" for d, _ in ended))
    assert row["fixed"]["first"]["mean"] == pytest.approx(sum(ended[("policy-first", s)] for s in seeds) / len(seeds))
    assert row["fixed"]["first"]["trained_wins"] == sum(m > ended[("policy-first", s)] for m, s in zip(mine, seeds))
    missing = [d for d, _ in set(found) - set(ended)]
    assert summary["no_episode"] == {d: missing.count(d) for d in set(missing)}
    if missing:
        assert "left out, with no episode begun and ended in the window" in result.stdout


@pytest.mark.parametrize("args, code, message", [
    (("--world", WORLD), 2, "missing option --reward"),
    (("--world", WORLD, "--reward", COSY, "--drivers", "safe"), 2, "--drivers is the freeway experiment's"),
    (("--world", WORLD, "--reward", COSY, "--backend", "ray"), 2, "--backend ray"),
    (("--reward", COSY), 2, "PLAN and --reward are for an experiment in a world of yours"),
    (("--world", WORLD, "--reward", str(ROOT / "rewards" / "safe.toml")), 1, "safe.toml"),
    (("--world", WORLD, "--reward", COSY, "--reward", COSY), 1, "two reward tables are named cosy"),
    (("--world", WORLD, "--reward", COSY, "--policies", "worst"), 1, "unknown fixed policy 'worst'"),
    (("--world", WORLD, "--reward", COSY, "--policies", "first,prefer-9"), 2,
     "prefer-9: the skill's choice points have at most 2 options"),
    (("--world", WORLD, "--env", "CartPole-v1", "--reward", COSY), 2, "--env and --world name two worlds"),
])
def test_a_mistake_is_one_clear_line(tmp_path, args, code, message):
    result = icarus("experiment", PLAN, *args, "--cycles", "10", "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert result.returncode == code, result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "o" / "runs").exists()


def test_the_readmes_experiment_gives_the_numbers_it_shows(tmp_path):
    readme = (ROOT / "README.md").read_text()
    command = readme.split("    icarus experiment examples/room/", 1)[1].split("\n\n", 1)[0]
    args = ("examples/room/" + command).replace("\\\n", " ").split()
    args[args.index("--out") + 1] = str(tmp_path / "room")
    result = icarus("experiment", *args, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    quality = next(line for line in result.stdout.splitlines() if line.startswith("│ thrifty") and "wins" in line)
    assert "-2.68 (" in quality and "-3.8 (wins 3/3)" in quality and "-3.48 (wins 3/3)" in quality
    cosy = next(line for line in result.stdout.splitlines() if line.startswith("│ cosy") and "wins" in line)
    assert "(wins 0/3, ties 3)" in cosy and "(wins 3/3)" in cosy
    pump = next(line for line in result.stdout.splitlines() if line.startswith("│ action:pump"))
    assert "0.785 (0.763 to 0.796)" in pump  # the README's 76-80%
    assert "identified from one run: 100% (6/6" in result.stdout
    for claim in ("76-80%", "-2.68 per cycle against -3.8", "-3.48 for random", "6 of 6 runs"):
        assert claim in readme


def test_a_count_in_the_tables_reads_as_a_count_even_as_a_median_of_two_runs():
    from icarus_lang.experiments.world_tables import _range

    # statistics.median of an even number of counts is a float: 1,000 cycles, not 1e+03
    assert _range({"n": 2, "median": 1000.0, "min": 1000, "max": 1000}) == "1,000"
    assert _range({"n": 2, "median": 0.25, "min": 0.125, "max": 0.5}) == "0.25 (0.125 to 0.5)"
    assert _range({"n": 2, "median": 1000.5, "min": 1000, "max": 1001}) == "1,000 (1,000 to 1,001)"
    assert _range({"n": 2, "median": -2000.5, "min": -2001.0, "max": -2000.0}) == "-2,000 (-2,001 to -2,000)"
