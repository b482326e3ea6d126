"""benchmarks/held_out_choice.py: a kept model is judged on a held-out seed's drive, never on the drive it was
chosen by."""

from __future__ import annotations

from conftest import benchmark

from icarus_lang.experiments.protocol import Job

held_out_choice = benchmark("held_out_choice")
frozen_policy = benchmark("frozen_policy")


def test_its_own_seeds_drive_is_the_frozen_policy_benchmarks_and_the_held_out_one_another():
    job = Job("paper", "plans/drive.icarus", "rewards/airport.toml", "airport", "low", seed=7, cycles=2000, window=1000)
    result = held_out_choice.run(job, held_out=50)
    assert result["held_out_seed"] == 57
    assert result["own"] == frozen_policy.run(job)["frozen"]
    assert result["own_metrics"] != result["held_out_metrics"]  # another seed's traffic


def test_each_choice_is_judged_on_the_held_out_drive_alone():
    """One driver, four seeds in two groups; the fixed policies earn 1 (first) and 0 (random) on every held-out
    seed. Training windows 5, 1, 1, 5; own-seed drives 0, 3, 3, 0; held-out drives 0, 2, 2, 0."""
    metrics = {"speed_deviation": 1.0}

    def trained(seed, window, own, held):
        return {"job": {"study": "paper", "density": "low", "driver": "a", "seed": seed}, "weights": {"f": 1.0},
                "held_out_seed": seed + 100, "trained": window, "own": own, "held_out": held,
                "held_out_metrics": metrics}

    results = [trained(0, 5, 0, 0), trained(1, 1, 3, 2), trained(2, 1, 3, 2), trained(3, 5, 0, 0)]
    results += [{"job": {"density": "low", "policy": policy, "seed": s + 100}, "feature_means": {"f": value}}
                for s in range(4) for policy, value in (("first", 1.0), ("random", 0.0))]
    table = [[cell.strip() for cell in line.strip("|").split("|")] for line in
             held_out_choice.read(results, 2).splitlines()[2:]]
    wins = {row[0]: row[1] for row in table}
    # The first: seeds 0 and 2; by the training window: 0 and 3; by the own drive: 1 and 2; its worst: 0 and 3.
    assert wins == {"first": "1 of 2", "best by its training window": "0 of 2", "best by its frozen drive": "2 of 2",
                    "worst by its frozen drive": "0 of 2"}
