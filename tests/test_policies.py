"""Fixed policies and the policy-quality check: window rewards from feature means, choosers, pairing by seed."""

from __future__ import annotations

import dataclasses
import random
from collections import Counter

import pytest
from test_cli import ROOT

from icarus_lang.choice import FirstChooser
from icarus_lang.experiments.policies import PreferChooser, RandomChooser, check_policy, chooser, quality, window_reward
from icarus_lang.experiments.protocol import Job
from icarus_lang.experiments.runner import run_job


def job(**changes) -> Job:
    trained = Job("paper", "plans/drive.icarus", "rewards/reckless.toml", "reckless", "high", 3, 500, 180)
    return dataclasses.replace(trained, **changes)


def test_the_window_reward_from_feature_means_is_the_reward_the_table_sums_over_the_window():
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward

    result = run_job(job(), str(ROOT))
    reward = load_reward(ROOT / "rewards" / "reckless.toml", FEATURES)
    training = Training(ROOT / "plans" / "drive.icarus", reward=reward, freeway=FreewaySettings().with_density("high"),
                        seed=3, cycles=500, window=180)
    rewards = []
    for _ in range(500):
        training.step()
        rewards.append(training.drive.reward)  # the table's own reward of the cycle just driven
    assert result["window_reward"] == pytest.approx(sum(rewards[-180:]) / 180, rel=1e-9, abs=1e-12)
    assert result["reward_mean"] == pytest.approx(sum(rewards) / 500, rel=1e-9)
    assert result["window_reward"] != pytest.approx(result["reward_mean"])  # the window is not the whole run
    assert set(result["feature_means"]) == set(FEATURES) and result["weights"] == reward.weights


def test_a_fixed_policy_run_drives_the_trained_runs_world_and_serves_every_driver():
    from icarus_lang import load
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.freeway.run import Drive
    from icarus_lang.freeway.world import FreewayWorld

    fixed = run_job(job(reward="", driver="policy-first", policy="first"), str(ROOT))
    assert "window_reward" not in fixed and fixed["metrics"]["cycles"] == 180
    world = FreewayWorld(FreewaySettings().with_density("high"), 3)
    drive = Drive(load(ROOT / "plans" / "drive.icarus", world.vocabulary), world, chooser=FirstChooser())
    weights = {"speed-deviation": -1.0, "nearby-cars": 0.5, "lane-change": -3.0}
    rewards = []
    for _ in range(500):
        features = drive.step().features
        rewards.append(sum(w * features[f] for f, w in weights.items()))
    assert window_reward(weights, fixed["feature_means"]) == pytest.approx(sum(rewards[-180:]) / 180, rel=1e-9)
    again = run_job(job(reward="", driver="policy-random", policy="random"), str(ROOT))
    assert again["feature_means"] == run_job(job(reward="", driver="policy-random", policy="random"),
                                             str(ROOT))["feature_means"]  # seeded: the same run twice


class Site:
    def __init__(self, index):
        self.index = index


class Option:
    def __init__(self, index):
        self.site = Site(index)


def test_the_random_policy_is_uniform_over_applicable_options_in_both_modes():
    options = [Option(i) for i in (0, 2, 3)]
    picker = RandomChooser(seed=5)
    chosen = Counter(picker.choose(None, None, options).site.index for _ in range(30_000))
    assert set(chosen) == {0, 2, 3} and all(abs(n / 30_000 - 1 / 3) < 0.015 for n in chosen.values())
    # Commit mode: the first applicable option of the shuffled order; only 1 and 3 of 4 apply.
    applicable = {1, 3}
    first = Counter(next(c.site.index for c in picker.rank(None, None, [Option(i) for i in range(4)])
                         if c.site.index in applicable) for _ in range(30_000))
    assert set(first) == applicable and abs(first[1] / 30_000 - 0.5) < 0.015
    def picks(seed):
        fresh = RandomChooser(seed)
        return [fresh.choose(None, None, options).site.index for _ in range(40)]

    assert picks(1) == picks(1) and picks(1) != picks(2)  # its own stream, fixed by the run's seed


def test_prefer_k_takes_option_k_whenever_it_applies_and_the_first_otherwise():
    prefer = PreferChooser(2)
    assert prefer.choose(None, None, [Option(0), Option(2), Option(3)]).site.index == 2
    assert prefer.choose(None, None, [Option(1), Option(3)]).site.index == 1
    assert [c.site.index for c in prefer.rank(None, None, [Option(i) for i in range(4)])] == [2, 0, 1, 3]
    assert isinstance(chooser("first", 0), FirstChooser) and isinstance(chooser("prefer-1", 0), PreferChooser)
    from icarus_lang.errors import ConfigError

    with pytest.raises(ConfigError, match="unknown fixed policy 'greedy'"):
        check_policy("greedy")


def synthetic(seed_rewards: dict[str, list[float]], fixed_features: dict[str, list[float]]):
    """Trained runs of one driver (weight 1 on nearby-cars) and fixed runs whose nearby-cars means are given."""
    trained = [{"job": job(driver="crowd-lover", seed=s, density="low").to_json(), "window_reward": v,
                "weights": {"nearby-cars": 1.0}} for s, v in enumerate(seed_rewards["crowd-lover"])]
    fixed = [{"job": job(driver=f"policy-{p}", policy=p, seed=s, density="low", reward="").to_json(),
              "feature_means": {"nearby-cars": v, "speed-deviation": 9.0}}
             for p, values in fixed_features.items() for s, v in enumerate(values)]
    return trained, fixed


def test_quality_pairs_by_seed_and_reports_the_best_prefer_policy():
    rng = random.Random(0)
    mine = [rng.uniform(0, 3) for _ in range(6)]
    first = [rng.uniform(0, 3) for _ in range(6)]
    rand = [rng.uniform(0, 3) for _ in range(6)]
    prefer1, prefer2 = [0.1] * 6, [2.0] * 6
    first[4] = mine[4]  # a seed in which the fixed policy earns exactly what the trained one does
    trained, fixed = synthetic({"crowd-lover": mine}, {"first": first, "random": rand, "prefer-1": prefer1,
                                                        "prefer-2": prefer2})
    (row,) = quality(trained, fixed)
    assert row["trained"]["mean"] == pytest.approx(sum(mine) / 6)
    assert row["trained"]["median"] == pytest.approx(sorted(mine)[2] / 2 + sorted(mine)[3] / 2)
    assert row["fixed"]["first"]["trained_wins"] == sum(m > f for m, f in zip(mine, first))
    assert row["fixed"]["first"]["ties"] == 1 and row["fixed"]["random"]["ties"] == 0
    # Probability of improvement, unpaired: over all 36 (trained run, fixed run) pairs, ties counting half.
    pairs = [(m > f) + 0.5 * (m == f) for m in mine for f in first]
    assert row["fixed"]["first"]["improvement"] == pytest.approx(sum(pairs) / 36)
    assert row["fixed"]["random"]["mean"] == pytest.approx(sum(rand) / 6)
    assert set(row["fixed"]) == {"first", "random", "best prefer"} and row["best_prefer"] == "prefer-2"
    assert row["beats_all"] == sum(m > max(f, r, 2.0) for m, f, r in zip(mine, first, rand))
    assert row["matches_all"] == sum(m >= max(f, r, 2.0) for m, f, r in zip(mine, first, rand))
    assert row["seeds"] == 6


def test_a_tie_at_every_fixed_policys_reward_is_counted_apart_from_a_win():
    """The safe driver's case: 0, its table's best, earned by the trained and the first applicable policy alike."""
    from icarus_lang.experiments.policies import quality_markdown

    trained, fixed = synthetic({"crowd-lover": [0.0, 0.0, 1.0, -1.0]},
                               {"first": [0.0, -0.5, 0.0, 0.0], "random": [-2.0, -2.0, -2.0, -2.0]})
    (row,) = quality(trained, fixed)
    assert (row["beats_all"], row["matches_all"]) == (2, 3)
    assert "| 2 of 4 seeds, 3 with ties |" in "\n".join(quality_markdown([row]))
    trained, fixed = synthetic({"crowd-lover": [1.0]}, {"first": [0.0], "random": [0.0]})
    assert "| 1 of 1 seeds |" in "\n".join(quality_markdown(quality(trained, fixed)))
    # The table icarus experiment prints says the same.
    from rich.console import Console

    from icarus_lang.experiments.tables import fixed_policy_table

    console = Console(width=200, record=True)
    console.print(fixed_policy_table([row], "quality", {"driver": "driver"}))
    assert "2/4, 3 with ties" in console.export_text()


def test_quality_over_another_measure_compares_it_and_leaves_out_runs_it_cannot_read():
    """An episodic world's return per episode: the same pairing by seed over whatever the measure reads."""
    trained, fixed = synthetic({"crowd-lover": [0.0, 0.0, 0.0]}, {"first": [0.0, 0.0, 0.0], "random": [0.0] * 3})
    episode = {("crowd-lover", 0): -119.0, ("crowd-lover", 1): -150.0, ("crowd-lover", 2): None,
               ("policy-first", 0): -200.0, ("policy-first", 1): -120.0, ("policy-first", 2): -200.0,
               ("policy-random", 0): None, ("policy-random", 1): -200.0, ("policy-random", 2): -200.0}
    measure = lambda weights, r: episode[(r["job"]["driver"], r["job"]["seed"])]  # noqa: E731
    (row,) = quality(trained, fixed, measure=measure)
    assert row["trained"]["n"] == 2 and row["trained"]["mean"] == pytest.approx(-134.5)  # seed 2 has no episode
    assert row["fixed"]["first"]["n"] == 2 and row["fixed"]["first"]["trained_wins"] == 1  # -119 > -200, -150 < -120
    assert row["fixed"]["random"]["n"] == 1 and row["fixed"]["random"]["trained_wins"] == 1  # seed 1 only
    assert row["seeds"] == 1 and row["beats_all"] == 0  # seed 1, the only one both read, loses to first
    assert "by_feature" not in row["fixed"]["first"]
    (by_cycle,) = quality(trained, fixed)  # without the measure: every reward 0, ties everywhere
    assert by_cycle["fixed"]["first"]["ties"] == 3 and by_cycle["beats_all"] == 0 and by_cycle["matches_all"] == 3


def test_the_gap_to_a_fixed_policy_is_split_by_reward_feature_and_the_shortfalls_are_listed():
    from icarus_lang.experiments.policies import shortfall_markdown

    weights = {"nearby-cars": 1.0, "speed-deviation": -0.5, "cutoff": 0.0}
    mine = [{"nearby-cars": 2.0, "speed-deviation": 4.0, "cutoff": 1.0}, {"nearby-cars": 1.0, "speed-deviation": 2.0, "cutoff": 0.0}]
    first = [{"nearby-cars": 3.0, "speed-deviation": 1.0, "cutoff": 0.0}, {"nearby-cars": 2.0, "speed-deviation": 1.0, "cutoff": 0.0}]
    rand = [{"nearby-cars": 0.0, "speed-deviation": 9.0, "cutoff": 0.0}] * 2
    reward = lambda means: sum(w * means[f] for f, w in weights.items())  # noqa: E731
    trained = [{"job": job(driver="crowd-lover", seed=s, density="low").to_json(), "window_reward": reward(m),
                "weights": weights, "feature_means": m} for s, m in enumerate(mine)]
    fixed = [{"job": job(driver=f"policy-{p}", policy=p, seed=s, density="low", reward="").to_json(), "feature_means": m}
             for p, runs in (("first", first), ("random", rand)) for s, m in enumerate(runs)]
    (row,) = quality(trained, fixed)
    # By hand: nearby-cars (2-3 + 1-2)/2 = -1; speed-deviation -0.5 (4-1 + 2-1)/2 = -1; the zero weight is left out.
    assert row["fixed"]["first"]["by_feature"] == pytest.approx({"nearby-cars": -1.0, "speed-deviation": -1.0})
    assert sum(row["fixed"]["first"]["by_feature"].values()) == pytest.approx(row["trained"]["mean"] - row["fixed"]["first"]["mean"])
    assert row["fixed"]["random"]["by_feature"] == pytest.approx({"nearby-cars": 1.5, "speed-deviation": 3.0})
    lines = shortfall_markdown([row], shown=1)
    # Only the policy the trained one trails is listed: its costliest feature, then what the rest add.
    assert [line for line in lines if line.startswith("- ")] == [
        "- paper, low, crowd-lover, against first: nearby-cars -1, the other features -1 (gap -2 a cycle)"]


def test_an_unknown_fixed_policy_is_a_clean_error_naming_where_it_came_from(tmp_path):
    from test_cli import icarus

    result = icarus("experiment", "--policies", "first,greedy", "--out", str(tmp_path / "out"), cwd=ROOT)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "--policies: experiment.policies: unknown fixed policy 'greedy'" in result.stderr
    config = tmp_path / "study.toml"
    config.write_text('[experiment]\npolicies = ["first", "prefer-x"]\n')
    result = icarus("experiment", "--config", str(config), "--out", str(tmp_path / "out"), cwd=ROOT)
    assert result.returncode == 1 and f"{config}: experiment.policies: unknown fixed policy 'prefer-x'" in result.stderr
    assert not (tmp_path / "out").exists()  # refused before any run
