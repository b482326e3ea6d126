"""``icarus train --against``: the trained run's window reward beside fixed policies' on its own world and seed.

Every figure printed is checked against the experiment's own runs of the same job (``run_job``,
``run_world_job``), which reach it another way: the mean of each reward feature over the window, weighed.
"""

from __future__ import annotations

import re

import pytest
from test_cli import DRIVE, ROOT, icarus

from icarus_lang.against import Against, fixed_earnings, fixed_reward, policies_option
from icarus_lang.errors import ConfigError
from icarus_lang.experiments.policies import window_reward
from icarus_lang.rewards import reward_table
from icarus_lang.world import World

AIRPORT = str(ROOT / "rewards" / "airport.toml")
ROOM = ROOT / "examples" / "room"
ROW = re.compile(r"│ (\S+)\s+│\s+([+-]\d+\.\d{4}) │")


def printed(out: str) -> dict[str, float]:
    """The against table's rows: policy -> reward per cycle, as printed (four decimals)."""
    return {name: float(value) for name, value in ROW.findall(out)}


def freeway_runs(cycles: int, window: int, seed: int, policies: tuple[str, ...]) -> dict[str, float]:
    from icarus_lang.experiments.protocol import Job
    from icarus_lang.experiments.runner import run_job

    base = dict(study="paper", plan=str(DRIVE), density="low", seed=seed, cycles=cycles, window=window)
    trained = run_job(Job(reward=AIRPORT, driver="airport", **base))
    found = {"trained": trained["window_reward"]}
    for policy in policies:
        run = run_job(Job(reward="", driver=f"policy-{policy}", policy=policy, **base))
        found[policy] = window_reward(trained["weights"], run["feature_means"])
    return found


def assert_same(shown: dict[str, float], expected: dict[str, float]) -> None:
    assert shown.keys() == expected.keys()
    for name, value in expected.items():
        assert shown[name] == pytest.approx(value, abs=6e-5), name


def verdict_matches(result, expected: dict[str, float]) -> None:
    """The warning names exactly the policies that out-earned the trained one."""
    losers = [p for p, v in expected.items() if p != "trained" and v > expected["trained"]]
    warned = re.search(r"earns less than (.*?): training did not beat", result.stderr)
    assert (warned is not None) == bool(losers), result.stderr
    if warned:
        assert sorted(re.split(r", | and ", warned.group(1))) == sorted(losers), result.stderr


def test_freeway_figures_are_the_experiments(tmp_path):
    policies = ("first", "random", "prefer-2")
    result = icarus("train", str(DRIVE), "--reward", AIRPORT, "--iterations", "2500", "--window", "1000",
                    "--seed", "3", "--against", ",".join(policies), "--out", str(tmp_path / "m.json"), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "airport driver against fixed policies, seed 3" in result.stdout
    assert "reward per cycle, last 1,000 cycles" in result.stdout
    expected = freeway_runs(2500, 1000, 3, policies)
    assert_same(printed(result.stdout), expected)
    verdict_matches(result, expected)
    assert result.stdout.rstrip().splitlines()[-1].startswith("model saved to")


def test_an_exact_resume_compares_the_cycles_it_ran(tmp_path):
    """Resumed from its checkpoint at 1,500, a run to 2,500 compares cycles 1,501-2,500 of the seed's one world,
    as the uninterrupted run's last 1,000; the fixed policies drive that world from its start."""
    model = str(tmp_path / "m.json")
    first = icarus("train", str(DRIVE), "--reward", AIRPORT, "--iterations", "1500", "--seed", "3", "--out", model,
                   cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    result = icarus("train", str(DRIVE), "--reward", AIRPORT, "--iterations", "2500", "--window", "2000",
                    "--resume", model, "--against", "first", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "reward per cycle, last 1,000 cycles" in result.stdout
    assert_same(printed(result.stdout), freeway_runs(2500, 1000, 3, ("first",)))


def test_an_exact_resume_of_a_run_begun_from_a_model_drives_as_many_cycles_as_its_world(tmp_path):
    """A run begun from a 1,000-cycle model, in a new world at high density, checkpointed at 2,000 and resumed to
    3,000: its world ran 2,000 cycles, and so do the fixed policies, compared over the last 1,000."""
    from icarus_lang.experiments.protocol import Job
    from icarus_lang.experiments.runner import run_job
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.rewards import load_reward

    first, second = str(tmp_path / "m1.json"), str(tmp_path / "m2.json")
    for options in (("--iterations", "1000", "--out", first),
                    ("--iterations", "2000", "--density", "high", "--window", "1000", "--resume", first,
                     "--out", second)):
        done = icarus("train", str(DRIVE), "--reward", AIRPORT, "--seed", "3", *options, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
    result = icarus("train", str(DRIVE), "--reward", AIRPORT, "--iterations", "3000", "--resume", second,
                    "--against", "prefer-2", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "reward per cycle, last 1,000 cycles" in result.stdout
    # (The first option's window reward at this seed is the same after 2,000 and 3,000 cycles; prefer-2's is not.)
    run = run_job(Job(reward="", driver="policy-prefer-2", policy="prefer-2", study="paper", plan=str(DRIVE),
                      density="high", seed=3, cycles=2000, window=1000))
    expected = window_reward(load_reward(AIRPORT, FEATURES).weights, run["feature_means"])
    assert printed(result.stdout)["prefer-2"] == pytest.approx(expected, abs=6e-5)


def test_a_user_world_and_a_gym_env(tmp_path):
    from icarus_lang.experiments.any_world import WorldJob, run_world_job

    world = f"{ROOM / 'room.py'}:Room"
    cases = [(("--world", world, "--reward", str(ROOM / "cosy.toml")),
              dict(plan=str(ROOM / "thermostat.icarus"), world=world, env="", binding="", reward=str(ROOM / "cosy.toml"))),
             (("--env", "CartPole-v1", "--binding", str(ROOT / "bindings" / "cartpole.toml")),
              dict(plan=str(ROOT / "plans" / "cartpole.icarus"), world="", env="CartPole-v1",
                   binding=str(ROOT / "bindings" / "cartpole.toml"), reward=""))]
    for options, job in cases:
        plan = job.pop("plan")
        result = icarus("train", plan, *options, "--iterations", "2000", "--window", "800", "--seed", "1",
                        "--against", "first,random", "--out", str(tmp_path / "m.json"), cwd=tmp_path)
        assert result.returncode == 0, result.stderr
        base = dict(plan=plan, seed=1, cycles=2000, window=800, **job)
        trained = run_world_job(WorldJob(driver="trained", **base))
        expected = {"trained": trained["window_reward"]}
        for policy in ("first", "random"):
            run = run_world_job(WorldJob(driver=f"policy-{policy}", policy=policy, **{**base, "reward": ""}))
            expected[policy] = window_reward(trained["weights"], run["feature_means"])
        assert_same(printed(result.stdout), expected)
        verdict_matches(result, expected)


@pytest.mark.parametrize("given, says", [
    ("first,bogus", "unknown fixed policy 'bogus'"),
    ("prefer-4", "prefer-4: the skill's choice points have at most 4 options (0-3)"),
    ("first,,random", "expected fixed policies separated by commas"),
])
def test_bad_policies_stop_before_training(tmp_path, given, says):
    """A policy the skill cannot drive is refused before anything else is said (here, that 200 cycles end
    exploration early): a name no policy has at once, an option the skill lacks once the skill is loaded."""
    model = tmp_path / "m.json"
    result = icarus("train", str(DRIVE), "--reward", AIRPORT, "--iterations", "200", "--against", given,
                    "--out", str(model), cwd=tmp_path)
    assert result.returncode == 1 and f"error: --against: {says}" in result.stderr, result.stderr
    assert "Traceback" not in result.stderr and not model.exists()
    assert "warning" not in result.stderr, result.stderr


def test_policies_are_named_once_and_checked_against_the_skill():
    from icarus_lang import load
    from icarus_lang.freeway.vocabulary import freeway_vocabulary

    program = load(DRIVE, freeway_vocabulary())
    assert policies_option(" first, random,first ,prefer-3", [program]) == ("first", "random", "prefer-3")
    assert policies_option("prefer-1,prefer-01", [program]) == ("prefer-1",)  # one policy, driven once
    assert policies_option("prefer-99", None) == ("prefer-99",)  # the names alone, before the skill is loaded
    with pytest.raises(ConfigError, match="at most 4 options"):
        policies_option("prefer-4", [program])


def test_a_tie_is_not_a_win_nor_a_loss():
    found = Against(0.0, {"first": 0.0, "random": -0.5, "prefer-1": 0.25}, 100, 7)
    assert found.losses() == ["prefer-1"] and found.ties() == ["first"]


class Clock(World):
    """A world whose reward feature is the number of cycles it has run."""

    def __init__(self):
        super().__init__()
        self.ticks = 0
        self.add_action("tick", lambda: None)
        self.add_feature("tick", lambda: float(self.ticks))

    def advance(self):
        self.ticks += 1


class Laps(Clock):
    """The clock in episodes of 4 cycles: the feature counts the cycles of the episode."""

    def episode_over(self):
        return self.ticks == 4

    def reset(self):
        self.ticks = 0


def ticking(tmp_path, world):
    plan = tmp_path / "clock.icarus"
    plan.write_text("Run ()\n  :means [ tick() ]\n")
    return plan, reward_table({"tick": 1.0}, world.reward_features)


def test_fixed_reward_is_the_windows_mean(tmp_path):
    """A world whose reward is the cycle's number: the mean over the last 3 of 10 cycles is (8 + 9 + 10) / 3."""
    world = Clock()
    plan, reward = ticking(tmp_path, world)
    assert fixed_reward(plan, world, "first", 0, reward, 10, 3) == pytest.approx(9.0)
    with pytest.raises(ValueError):
        fixed_reward(plan, Clock(), "first", 0, reward, 10, 11)


def test_in_a_world_whose_episodes_end_the_fixed_policys_return_per_episode_is_the_tallys(tmp_path):
    """Episodes of 4 cycles rewarded by the cycle's number within its episode (1, 2, 3, 4: a return of 10); over the
    last 7 of 14 cycles, cycles 8-14, only the episode of cycles 9-12 begins and ends in the window."""
    world = Laps()
    plan, reward = ticking(tmp_path, world)
    per_cycle, per_episode = fixed_earnings(plan, world, "first", 0, reward, 14, 7)
    # Cycles 8-14 earn 4, 1, 2, 3, 4, 1, 2.
    assert per_cycle == pytest.approx(17 / 7) and per_episode == pytest.approx(10.0)
    assert fixed_earnings(plan, Laps(), "first", 0, reward, 14, 3)[1] is None  # no episode begun and ended in it


def test_where_the_returns_per_episode_read_otherwise_than_the_reward_per_cycle_both_are_kept():
    """MountainCar's case: -1 every cycle whatever the policy, and -119 per episode against -200."""
    found = Against(-1.0, {"first": -1.0, "random": -1.0}, 100, 0, -119.0, {"first": -200.0, "random": None})
    assert found.per_cycle() == {"first": "tie", "random": "tie"} and found.episodic
    assert found.per_episode() == {"first": "more"}  # random ended no episode in the window: nothing to compare
    assert Against(-1.0, {"first": -1.0}, 100, 0).per_episode() == {} and not Against(-1.0, {}, 100, 0).episodic
