"""benchmarks/varied_traffic.py: training that puts the car into fresh traffic during exploration."""

from __future__ import annotations

import sys
from pathlib import Path

from conftest import benchmark

from icarus_lang.experiments.protocol import Job

varied_traffic = benchmark("varied_traffic")
held_out_choice = benchmark("held_out_choice")


def job(seed=7):
    return Job("paper", "plans/drive.icarus", "rewards/crowd-lover.toml", "crowd-lover", "low", seed=seed,
               cycles=2000, window=1000)


def test_the_tests_load_a_benchmark_as_the_module_its_fellow_benchmarks_import():
    assert benchmark("frozen_policy") is sys.modules["frozen_policy"]
    assert benchmark("frozen_policy").setup_of is varied_traffic.setup_of
    assert benchmark("held_out_choice").judged is varied_traffic.judged is held_out_choice.judged


def test_without_restarts_it_is_the_protocols_training_judged_as_the_held_out_benchmark_judges_it():
    ours, theirs = varied_traffic.run(job(), restarts=0, explore=1000, held_out=50), held_out_choice.run(job(), held_out=50)
    assert ours["jumps"] == {}
    assert [ours[k] for k in ("trained", "own", "held_out")] == [theirs[k] for k in ("trained", "own", "held_out")]
    assert ours["trained_metrics"] == theirs["trained_metrics"]


def test_a_run_with_a_restart_trains_in_the_fresh_traffic_and_says_so():
    plain, jumped = varied_traffic.run(job(), restarts=0, explore=1000), varied_traffic.run(job(), restarts=1, explore=1000)
    assert jumped["jumps"] == {"500": 100_007} and jumped["restarts"] == 1
    assert jumped["trained_metrics"] != plain["trained_metrics"]  # its window in seed 100,007's traffic


def test_the_table_pairs_each_frozen_drive_with_the_fixed_policies_on_its_own_traffic():
    """Two drivers, one seed (3) and its held-out seed (53). The fixed policies earn 1 and 0 on seed 3 and 5 and 0
    on seed 53; driver a's frozen drives earn 2 (own) and 4 (held out), driver b's 0 and 6. A cell has one seed, so
    a cell that wins is a driver at 9 of 10."""
    def trained(driver, own, held, restarts):
        metrics = {"speed_deviation": own}
        return {"job": {"study": "paper", "density": "low", "driver": driver, "seed": 3}, "weights": {"f": 1.0},
                "restarts": restarts, "held_out_seed": 53, "trained": 9.0, "own": own, "held_out": held,
                "trained_metrics": metrics, "own_metrics": metrics, "held_out_metrics": metrics}

    fixed = [{"job": {"density": "low", "policy": policy, "seed": seed}, "feature_means": {"f": value}}
             for seed, values in ((3, (1.0, 0.0)), (53, (5.0, 0.0))) for policy, value in zip(("first", "random"), values)]
    for restarts, window in ((0, "2 of 2 | 2 of 2"), (3, "- | -")):
        rows = {row[0]: row[1:3] for row in ([c.strip() for c in line.strip("|").split("|")] for line in
                varied_traffic.read([trained("a", 2.0, 4.0, restarts), trained("b", 0.0, 6.0, restarts), *fixed])
                .splitlines()[2:])}
        assert " | ".join(rows["training window"]) == window
        assert rows["frozen, own seed"] == ["1 of 2", "1 of 2"]  # a's 2 beats 1; b's 0 does not
        assert rows["frozen, held-out seed"] == ["1 of 2", "1 of 2"]  # b's 6 beats 5; a's 4 does not


def test_the_jumps_share_out_the_exploration_and_take_seeds_far_from_the_runs():
    assert varied_traffic.jumps(1100, 3, 12_000) == {3000: 101_100, 6000: 201_100, 9000: 301_100}


def test_a_jump_puts_the_car_into_a_fresh_world_of_its_seed():
    from icarus_lang.freeway.world import FreewayWorld

    frozen_policy = sys.modules["frozen_policy"]
    setup = frozen_policy.setup_of(job())
    settings = setup.settings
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


def test_the_jumps_share_out_the_exploration_the_learner_has():
    from icarus_lang.learning import SharshaSettings
    from icarus_lang.learning.settings import Schedule

    assert varied_traffic.exploration_end(SharshaSettings()) == SharshaSettings().epsilon.cycles == 12_000
    assert varied_traffic.exploration_end(SharshaSettings(epsilon=Schedule(0.2, 0.0, cycles=5000))) == 5000
    assert varied_traffic.exploration_end(SharshaSettings(epsilon=Schedule(0.2, 0.01, cycles=5000))) is None
    assert varied_traffic.exploration_end(SharshaSettings(exploration="softmax")) is None


def test_without_explore_the_benchmark_reads_the_learner_its_runs_read(tmp_path, monkeypatch):
    import subprocess

    config = tmp_path / "learner.toml"
    config.write_text("[freeway]\ndensity = 12\n[learner]\nexploration = \"softmax\"\n")  # as --config allows
    done = subprocess.run([sys.executable, str(Path(varied_traffic.__file__)), "--config", str(config), "--runs", "1"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "give --explore" in done.stderr, done.stderr
    # Without --config, the default learner's: the benchmark starts its runs (stopped here before any)
    started = []
    monkeypatch.setattr(varied_traffic, "run_saving", lambda *a, **k: started.append(a[2].keywords) or ([], 0, 0.0))
    monkeypatch.setattr(varied_traffic, "read", lambda results: "")
    monkeypatch.setattr(sys, "argv", ["varied_traffic.py", "--runs", "1"])
    varied_traffic.main()
    assert started == [{"restarts": 3, "explore": 12_000, "held_out": 1000}]
