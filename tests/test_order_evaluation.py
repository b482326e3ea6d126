"""benchmarks/order_evaluation.py, trajectory_noise.py and rollout_improvement.py: an order valued by SHARSHA,
the spread of one fixed policy's window reward over perturbed trajectories, and one step of policy improvement
from randomized choices."""

from __future__ import annotations

import math
import random
import statistics
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
from conftest import FakePoint as Point
from conftest import benchmark
from conftest import offered as candidates

from icarus_lang.learning.settings import Schedule

ROOT = Path(__file__).resolve().parent.parent
order_evaluation = benchmark("order_evaluation")
trajectory_noise = benchmark("trajectory_noise")
OrderChooser = benchmark("order_policies").OrderChooser


class ValuingLearner:
    """Values option i at values[i] and records them as the learner does; its own pick is never used."""

    def __init__(self, values, epsilon):
        self.values, self.last_values, self.cycle = values, {}, 0
        self.settings = SimpleNamespace(epsilon=epsilon)

    def choose(self, point, frame, options):
        self.last_values[id(frame)] = [(c, self.values[c.site.index]) for c in options]
        return options[0]


def test_following_an_order_takes_its_option_and_counts_where_greedy_would_differ():
    ahead = Point("Ahead", 4)
    learner = ValuingLearner({0: 1.0, 1: 5.0, 2: 3.0, 3: 0.0}, Schedule(0.0, 0.0, shape="constant"))
    follow = order_evaluation.FollowOrder(learner, OrderChooser({"Ahead": (2, 0, 1, 3)}), seed=1)
    frame = object()
    assert follow.choose(ahead, frame, candidates(ahead, [0, 1, 2])).site.index == 2  # greedy: 1
    assert follow.choose(ahead, frame, candidates(ahead, [0, 2])).site.index == 2  # greedy: 2 as well
    assert follow.choose(ahead, frame, candidates(ahead, [3])).site.index == 3  # one option: no choice counted
    assert (follow.choices, follow.disagreements) == (2, 1)


def test_while_epsilon_lasts_following_an_order_explores_uniformly_and_counts_nothing():
    ahead = Point("Ahead", 4)
    learner = ValuingLearner({0: 1.0, 1: 5.0, 2: 3.0, 3: 0.0}, Schedule(1.0, 1.0, shape="constant"))
    follow = order_evaluation.FollowOrder(learner, OrderChooser({"Ahead": (2,)}), seed=3)
    picks = [follow.choose(ahead, object(), candidates(ahead, [0, 1, 2])).site.index for _ in range(600)]
    assert {i: picks.count(i) for i in range(3)} == pytest.approx({0: 200, 1: 200, 2: 200}, abs=45)
    assert follow.choices == 0


def test_an_exploring_order_is_the_order_once_epsilon_has_run_out():
    ahead = Point("Ahead", 4)
    chooser = trajectory_noise.ExploringOrder({"Ahead": (3, 1)}, seed=5)
    early = [chooser.choose(ahead, None, candidates(ahead, [0, 1, 3])).site.index for _ in range(2000)]
    # ε starts at 0.2: a random pick (a third of them the order's own) in about 0.2 of the choices
    assert 1 - early.count(3) / 2000 == pytest.approx(0.2 * 2 / 3, abs=0.03)
    chooser.cycle = 12_000
    assert {chooser.choose(ahead, None, candidates(ahead, [0, 1, 3])).site.index for _ in range(200)} == {3}


def test_an_exploring_order_explores_only_among_the_options_it_is_given():
    ahead, behind = Point("Ahead", 4), Point("Behind", 3)
    chooser = trajectory_noise.ExploringOrder({"Ahead": (3, 1)}, seed=6, among={"Ahead": (0, 1)})
    picks = {chooser.choose(ahead, None, candidates(ahead, [0, 1, 2, 3])).site.index for _ in range(2000)}
    assert picks == {0, 1, 3}  # 3 the order's, 0 and 1 explored; 2 never
    assert {chooser.choose(behind, None, candidates(behind, [1, 2])).site.index for _ in range(500)} == {1}


def test_the_noise_figures_are_the_spread_between_and_within_seeds():
    rng = random.Random(2)
    rewards = {seed: [rng.gauss(seed, 0.3) for _ in range(4)] for seed in range(5)}
    found = trajectory_noise.noise(rewards)
    pooled = math.sqrt(sum(statistics.variance(v) for v in rewards.values()) / 5)
    assert found["within"] == pytest.approx(pooled)
    assert found["between"] == pytest.approx(statistics.stdev([statistics.fmean(v) for v in rewards.values()]))
    assert found["needed"] == pytest.approx(0.9945 * math.sqrt(2) * pooled, rel=1e-3)  # the 0.84 quantile
    assert found["range"] == pytest.approx(max(max(v) - min(v) for v in rewards.values()))


@pytest.mark.parametrize("script, extra", [
    ("order_evaluation.py", ["--order", "crowd-hater=Avoid-trouble-ahead:1"]),
    ("trajectory_noise.py", ["--perturbations", "2", "--drivers", "crowd-hater"]),
    ("rollout_improvement.py", ["--drivers", "crowd-hater", "--explore", "300", "--horizon", "50", "--with-lane",
                                "--order", "crowd-hater=Avoid-trouble-ahead:1"]),
])
def test_the_scripts_print_their_tables(script, extra):
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--seed", "5", "--runs", "1",
                          "--cycles", "500", "--window", "200", "--workers", "1", *extra],
                         capture_output=True, text=True, check=True, cwd=ROOT).stdout
    rows = [line for line in out.splitlines() if line.startswith("| low | crowd-hater |")]
    assert len(rows) == 1
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    first_figure = cells[3] if script == "order_evaluation.py" else cells[2]  # following the order / the mean
    assert math.isfinite(float(first_figure.split()[0]))


rollout = benchmark("rollout_improvement")


class Frame:
    def __init__(self, *env):
        self.env = list(env)


def test_randomized_improvement_fits_each_options_return_and_then_takes_the_best():
    point = Point("Ahead", 2)
    chooser = rollout.RandomizedImprovement(seed=4, epsilon=1.0)
    rng = random.Random(8)
    rewards = []
    for cycle in range(4000):
        chooser.cycle = cycle
        x = rng.uniform(-1, 1)
        pick = chooser.choose(point, Frame(None, x), candidates(point, [0, 1])).site.index
        # option 1 pays where x > 0, option 0 where x < 0, with noise; the horizon is 1 cycle
        rewards.append((x if pick == 1 else -x) + rng.gauss(0, 0.1))
    chooser.fit(rewards, horizon=1)
    assert set(chooser.models) == {("Ahead", 0), ("Ahead", 1)}
    assert chooser.choose(point, Frame(None, 0.8), candidates(point, [0, 1])).site.index == 1
    assert chooser.choose(point, Frame(None, -0.8), candidates(point, [0, 1])).site.index == 0
    # a return predicted for one option only: the first applicable one is kept
    assert chooser.choose(point, Frame(None, 0.8), candidates(point, [1])).site.index == 1
    other = Point("Behind", 2)
    assert chooser.choose(other, Frame(5.0), candidates(other, [1, 0])).site.index == 1  # never met: the first


def test_randomized_improvement_keeps_its_base_order_where_it_has_no_model():
    point = Point("Ahead", 3)
    chooser = rollout.RandomizedImprovement(seed=4, epsilon=0.0, base=OrderChooser({"Ahead": (2, 0)}))
    assert chooser.choose(point, Frame(1.0), candidates(point, [0, 1, 2])).site.index == 2  # exploring: the base
    chooser.fit([0.0] * 10, horizon=1)  # no picks recorded: no model
    assert chooser.choose(point, Frame(1.0), candidates(point, [0, 1])).site.index == 0


def test_a_situation_is_the_bias_the_numbers_of_the_frame_and_the_lane():
    assert rollout.situation(Frame(None, 2, True, 1.5)) == [1.0, 0.0, 2.0, 0.0, 1.5]
    assert rollout.situation(Frame(3.0), lane=2) == [1.0, 3.0, 0.0, 1.0, 0.0]


@pytest.mark.parametrize("script, extra", [
    ("order_evaluation.py", ["--order", "crowd-hater=Avoid-trouble-ahead:1"]),
    ("choice_margins.py", []),
])
def test_a_bad_density_is_refused_before_any_run(script, extra):
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--densities", "low,medium", *extra],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert done.returncode == 2 and "--densities: expected low or high" in done.stderr, done.stderr
