"""benchmarks/varied_traffic.py: training that puts the car into fresh traffic during exploration."""

from __future__ import annotations

import sys

from conftest import benchmark

from icarus_lang.experiments.protocol import Job

varied_traffic = benchmark("varied_traffic")
held_out_choice = benchmark("held_out_choice")


def job(seed=7):
    return Job("paper", "plans/drive.icarus", "rewards/crowd-lover.toml", "crowd-lover", "low", seed=seed,
               cycles=2000, window=1000)


def test_the_benchmarks_share_one_module_each_as_their_imports_do():
    assert sys.modules["frozen_policy"].drive_frozen is varied_traffic.drive_frozen is held_out_choice.drive_frozen


def test_without_restarts_it_is_the_protocols_training_judged_as_the_held_out_benchmark_judges_it():
    ours, theirs = varied_traffic.run(job(), restarts=0, explore=1000, held_out=50), held_out_choice.run(job(), held_out=50)
    assert ours["jumps"] == {}
    assert [ours[k] for k in ("trained", "own", "held_out")] == [theirs[k] for k in ("trained", "own", "held_out")]
    assert ours["trained_metrics"] == theirs["trained_metrics"]


def test_the_jumps_share_out_the_exploration_and_take_seeds_far_from_the_runs():
    assert varied_traffic.jumps(1100, 3, 12_000) == {3000: 101_100, 6000: 201_100, 9000: 301_100}


def test_a_jump_puts_the_car_into_a_fresh_world_of_its_seed():
    from icarus_lang.experiments.runner import job_settings
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.world import FreewayWorld
    from icarus_lang.rewards import load_reward

    frozen_policy = sys.modules["frozen_policy"]
    settings, learner = job_settings(job(), ".")

    setup = frozen_policy.Setup(settings, learner, load_reward("rewards/crowd-lover.toml", FEATURES))
    training = frozen_policy.new_training(job(), setup)
    step = varied_traffic.jumping(training, {5: 123}, settings)
    for _ in range(5):
        step()
    before = training.world.state()
    seen = []
    real = training.step
    training.step = lambda: (seen.append((training.world.state(), dict(training.drive.features))), real())[1]
    step()
    fresh = FreewayWorld(settings, 123)
    assert seen == [(fresh.state(), fresh.feature_values())] and seen[0][0] != before
    assert training.cycle == 6
