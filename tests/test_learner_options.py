"""Reward centering and least-tried exploration, checked against values computed independently."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from conftest import make_world
from test_learning import ALPHA, CONTINUOUS, GAMMA, Line, state_features, train

import icarus_lang
from icarus_lang.learning import Learner, Schedule, SharshaSettings
from icarus_lang.models import load_model

BETA = 0.05


def centred_run(lam: float, optimism: float = 0.0):
    settings = SharshaSettings(alpha=Schedule(ALPHA, ALPHA, shape="constant"), gamma=GAMMA, lam=lam, normalize=False,
                               epsilon=Schedule(0.3, 0.3, shape="constant"), reward_centering=BETA, optimism=optimism)
    record: list = []
    _, learner, _ = train(CONTINUOUS, settings, 3000, seed=4, record=record)
    return learner, record


def recency_weighted_mean(rewards: list[float], beta: float) -> float:
    """The closed form of the unbiased constant-step average: weights beta (1 - beta)^(n - i), normalised."""
    n = len(rewards)
    weights = [beta * (1 - beta) ** (n - 1 - i) for i in range(n)]
    return sum(w * r for w, r in zip(weights, rewards)) / sum(weights)


def test_the_mean_reward_is_the_recency_weighted_mean_with_no_pull_toward_zero():
    learner, record = centred_run(0.7)
    rewards = [reward for _, _, reward in record[1:]]  # the reward that followed each cycle but the last
    assert learner.rewards.mean == pytest.approx(recency_weighted_mean(rewards, BETA), abs=1e-12)
    first = Learner(SharshaSettings(reward_centering=BETA))
    world = Line()
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(CONTINUOUS, world.vocabulary), world, first)
    first.observe(interpreter.decide().stack, None)
    first.observe(interpreter.decide().stack, 3.0)
    assert first.rewards.mean == 3.0  # the first reward sets the mean: it starts from no guess


def recency_weighted_sd(rewards: list[float], beta: float) -> float:
    n = len(rewards)
    weights = np.array([beta * (1 - beta) ** (n - 1 - i) for i in range(n)])
    values = np.array(rewards)
    mean = weights @ values / weights.sum()
    return float(np.sqrt(weights @ (values - mean) ** 2 / weights.sum()))


@pytest.mark.parametrize("lam, optimism", [(0.7, 0.0), (0.0, 0.0), (0.7, 0.5)])
def test_centred_learning_is_plain_sarsa_lambda_on_the_reward_minus_its_running_mean(lam, optimism):
    """With optimism, the centred reward is also lowered by that many recency-weighted standard deviations."""
    learner, record = centred_run(lam, optimism)
    w = {a: np.zeros(3) for a in ("left", "right")}
    z = {a: np.zeros(3) for a in ("left", "right")}
    rewards = []
    for t in range(len(record) - 1):
        state, action, _ = record[t]
        next_state, next_action, reward = record[t + 1]
        rewards.append(reward)
        centred = reward - recency_weighted_mean(rewards, BETA) - optimism * recency_weighted_sd(rewards, BETA)
        x = state_features(state)
        delta = centred + GAMMA * w[next_action] @ state_features(next_state) - w[action] @ x
        for a in z:
            z[a] *= GAMMA * lam
        z[action] = z[action] + ALPHA / max(1.0, x @ x) * x
        for a in w:
            w[a] += delta * z[a]
    learner.finite()
    for action in ("left", "right"):
        (vf,) = [f for k, f in learner.functions.items() if k.split(">")[-1].startswith(action + "@")]
        assert vf.weights == pytest.approx(list(w[action]), abs=1e-9)


def test_a_checkpointed_centring_learner_continues_exactly():
    settings = SharshaSettings(reward_centering=BETA, optimism=0.5, epsilon=Schedule(0.3, 0.3, shape="constant"))
    _, learner, _ = train(CONTINUOUS, settings, 300, seed=2)
    copy = Learner(settings)
    copy.restore(json.loads(json.dumps(learner.state())))
    assert copy.rewards.state() == learner.rewards.state()
    assert learner.rewards.variance > 0
    assert learner.rewards.weight > 0.99


CHOOSE = "Top () :means [ go(1) go(2) go(3) go(4) ]"


def picks(settings: SharshaSettings, cycles: int, commit: bool = False) -> list[int]:
    """Which go(v) is taken each cycle by a learner that values go(v) at v (alpha 0): go(4) is best."""
    world = make_world({}, ("go",))
    source = CHOOSE.replace(":means", ":means commit") if commit else CHOOSE
    learner = Learner(settings, seed=5)
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, learner)
    interpreter.decide()  # meets every calling path, creating its value function
    options = sorted((vf for vf in learner.functions.values() if vf.names == ["bias", "go.arg1"]),
                     key=lambda vf: int(vf.key.rsplit("/", 1)[1]))  # go(1) .. go(4) by option position
    for value, vf in enumerate(options, 1):
        vf.weights = [float(value), 0.0]  # the bias: normalisation leaves it alone
    taken = []
    for _ in range(cycles):
        decision = interpreter.decide()
        taken.append(decision.action.args[0])
        learner.observe(decision.stack, 0.0)
    return taken


def explore(epsilon: float, pick: str) -> SharshaSettings:
    # normalize stays on (its counts are what least-tried reads); alpha 0 keeps the values as set.
    return SharshaSettings(alpha=Schedule(0.0, 0.0, shape="constant"), epsilon=Schedule(epsilon, epsilon, shape="constant"),
                           exploring_pick=pick)


@pytest.mark.parametrize("commit", [False, True])
def test_least_tried_keeps_every_option_within_one_take_of_the_others(commit):
    taken = picks(explore(1.0, "least-tried"), 400, commit)
    for t in range(1, len(taken) + 1):
        counts = [taken[:t].count(v) for v in (1, 2, 3, 4)]
        assert max(counts) - min(counts) <= 1, (t, counts)
    uniform = picks(explore(1.0, "uniform"), 400, commit)
    counts = [uniform.count(v) for v in (1, 2, 3, 4)]
    assert max(counts) - min(counts) > 1  # uniform picks do not balance: the test can tell them apart


def test_least_tried_spends_every_exploring_pick_away_from_the_most_taken_greedy_option():
    n, epsilon = 4000, 0.2
    balanced, uniform = picks(explore(epsilon, "least-tried"), n), picks(explore(epsilon, "uniform"), n)
    # Greedy takes go(4) 80% of the time, so it is always the most taken and an exploring pick never is.
    bound = 4 * (epsilon * (1 - epsilon) / n) ** 0.5
    assert abs(balanced.count(4) / n - (1 - epsilon)) < bound
    assert abs(uniform.count(4) / n - (1 - 3 * epsilon / 4)) < bound
    counts = [balanced.count(v) for v in (1, 2, 3)]
    assert max(counts) - min(counts) <= 1


def test_least_tried_needs_the_normalisation_counts():
    problem = SharshaSettings(exploring_pick="least-tried", normalize=False).check()
    assert problem and "normalize" in problem
    assert SharshaSettings(exploring_pick="widest").check().startswith("exploring_pick must be one of")
    assert SharshaSettings(reward_centering=1.5).check() == "reward_centering must lie in [0, 1]"


def test_a_model_saved_before_these_settings_loads_with_the_old_behaviour(tmp_path):
    from icarus_lang.freeway.train import Training  # noqa: F401 (the saved model below is a plain file)
    from icarus_lang.models import Model, save_model

    path = tmp_path / "old.json"
    save_model(Model("plan.icarus", "0" * 64, SharshaSettings(reward_centering=0.01, exploring_pick="least-tried"), {}), path)
    data = json.loads(path.read_text())
    del data["learner"]["reward_centering"], data["learner"]["exploring_pick"]
    path.write_text(json.dumps(data))
    learner = load_model(path).learner
    assert (learner.reward_centering, learner.exploring_pick) == (0.0, "uniform")


@pytest.mark.parametrize("commit", [False, True])
def test_greedy_choice_keeps_the_first_option_until_a_better_one_has_enough_updates(commit):
    # go(v) is valued v; exploring picks (epsilon 1 -> 0 over 800 cycles) give each option about 100 takes.
    settings = dataclasses.replace(explore(0.0, "uniform"), epsilon=Schedule(1.0, 0.0, cycles=800))
    untrusting = picks(dataclasses.replace(settings, trust_updates=50), 1000, commit)
    assert set(untrusting[800:]) == {4}  # go(4) was taken more than 50 times while exploring
    never = picks(dataclasses.replace(settings, trust_updates=10_000), 1000, commit)
    assert set(never[800:]) == {1}  # no option is trusted: the first applicable one, the skill's own order
    greedy_from_start = picks(dataclasses.replace(explore(0.0, "uniform"), trust_updates=50), 200, commit)
    assert set(greedy_from_start) == {1}  # untried options never beat the baseline
    assert set(picks(explore(0.0, "uniform"), 200, commit)) == {4}  # off: the highest value, as always


def test_trust_updates_is_a_count_over_the_normalisation():
    assert SharshaSettings(trust_updates=-1).check() == "trust_updates must be a non-negative whole number"
    assert SharshaSettings(trust_updates=1.5).check() == "trust_updates must be a non-negative whole number"
    assert "normalize" in SharshaSettings(trust_updates=100, normalize=False).check()


def counted_steps(counts: str, cycles: int) -> tuple[dict[str, list[float]], Learner]:
    """Weights after ``cycles`` cycles of random picks, the alpha schedule reaching 0 at 400 (of cycles or of
    updates); lam 0, so that no trace carries earlier steps on."""
    settings = SharshaSettings(alpha=Schedule(0.1, 0.0, cycles=400), alpha_counts=counts, lam=0.0, gamma=GAMMA,
                               epsilon=Schedule(1.0, 1.0, shape="constant"))  # uniformly random picks
    _, learner, _ = train(CONTINUOUS, settings, cycles, seed=4)
    learner.finite()
    return {key: list(vf.weights) for key, vf in learner.functions.items()}, learner


def test_alpha_by_cycles_stops_every_value_function_when_the_schedule_ends():
    early, _ = counted_steps("cycles", 401)
    late, _ = counted_steps("cycles", 1200)
    assert early == late


def test_alpha_by_updates_keeps_an_option_learning_until_its_own_count_ends_the_schedule():
    """Each option is taken in about half the cycles, so its own count reaches 400 near cycle 800: it still
    learns after cycle 400, and stops once its count has passed 400, as the frame met every cycle does."""
    early, _ = counted_steps("updates", 401)
    middle, learner = counted_steps("updates", 1200)
    late, _ = counted_steps("updates", 1600)
    options = [key for key in early if key.split(">")[-1].startswith(("left@", "right@"))]
    assert len(options) == 2
    assert all(learner.functions[key].count > 400 for key in options)
    assert all(early[key] != middle[key] for key in options)
    assert middle == late


def test_alpha_by_updates_needs_the_counts_and_separate_values():
    assert SharshaSettings(alpha_counts="updates").check() is None
    assert "normalize" in SharshaSettings(alpha_counts="updates", normalize=False).check()
    assert "separate" in SharshaSettings(alpha_counts="updates", values="additive").check()
    assert "alpha_counts" in SharshaSettings(alpha_counts="visits").check()


BIAS_ONLY = """
Top ()
  :means [ left() right() ]
"""


def test_sample_average_start_values_each_option_at_the_mean_of_its_targets():
    """gamma 0 and lam 0: each target is the reward alone; alpha 0.0001 is below 1/n for all 3,000 cycles,
    so every value function (the bias its only feature) holds the plain mean of the rewards after it."""
    settings = SharshaSettings(alpha=Schedule(1e-4, 1e-4, shape="constant"), gamma=0.0, lam=0.0,
                               epsilon=Schedule(1.0, 1.0, shape="constant"), sample_average_start=True,
                               reward_centering=0.0)
    record: list = []
    _, learner, _ = train(BIAS_ONLY, settings, 3000, seed=4, record=record)
    after = {"left": [], "right": []}
    for (_, action, _), (_, _, reward) in zip(record, record[1:]):
        after[action].append(reward)
    values = {key.split(">")[-1].split("@")[0]: vf.weights[0] for key, vf in learner.functions.items()}
    assert values["left"] == pytest.approx(np.mean(after["left"]), abs=1e-12)
    assert values["right"] == pytest.approx(np.mean(after["right"]), abs=1e-12)
    assert values["Top"] == pytest.approx(np.mean(after["left"] + after["right"]), abs=1e-12)
    assert values["left"] == 0 and values["right"] > 0.6 and values["Top"] > 0.3  # a move left never lands in 2
    _, plain, _ = train(BIAS_ONLY, dataclasses.replace(settings, sample_average_start=False), 3000, seed=4)
    assert all(abs(vf.weights[0]) < 0.1 for vf in plain.functions.values())  # without it: 3,000 steps of 1e-4 from 0


def test_sample_average_start_needs_the_counts_and_separate_values():
    assert SharshaSettings(sample_average_start=True).check() is None
    assert "normalize" in SharshaSettings(sample_average_start=True, normalize=False).check()
    assert "separate" in SharshaSettings(sample_average_start=True, values="additive").check()


class DoubledLine(Line):
    def reward(self) -> float:
        return 2.0 * super().reward()


def softmax_picks(world_class, unit: str) -> tuple[list[str], Learner, list[float]]:
    settings = SharshaSettings(exploration="softmax", temperature=Schedule(0.5, 0.5, shape="constant"),
                               temperature_unit=unit)
    world, learner = world_class(), Learner(settings, seed=9)
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(CONTINUOUS, world.vocabulary), world, learner)
    picks, errors, reward = [], [], None
    for _ in range(2000):
        decision = interpreter.decide()
        picks.append(decision.action.name)
        learner.observe(decision.stack, reward)
        if learner.td_error is not None and reward is not None:
            errors.append(learner.td_error)
        world.execute(decision.action)
        reward = world.reward()
    return picks, learner, errors


def test_a_temperature_in_td_errors_is_the_same_policy_whatever_the_rewards_scale():
    """Doubling every reward doubles every value and TD error exactly (a power of two), so in units of the
    TD error's root mean square the choices are the same, pick for pick; in units of value they are not."""
    picks, learner, errors = softmax_picks(Line, "td-error")
    doubled, _, _ = softmax_picks(DoubledLine, "td-error")
    assert picks == doubled
    assert softmax_picks(Line, "value")[0] != softmax_picks(DoubledLine, "value")[0]
    step = 0.002  # the unbiased recency-weighted mean of the squared errors, computed in closed form
    weights = [step * (1 - step) ** (len(errors) - 1 - i) for i in range(len(errors))]
    mean_square = sum(w * e * e for w, e in zip(weights, errors)) / sum(weights)
    assert learner.td_squares.mean == pytest.approx(mean_square, rel=1e-9)
    assert learner._explore() == ("softmax", pytest.approx(0.5 * mean_square ** 0.5, rel=1e-9))
    assert "temperature_unit" in SharshaSettings(temperature_unit="reward").check()


class ShiftedLine(Line):
    def reward(self) -> float:
        return super().reward() + 3.0


def test_with_centring_a_constant_added_to_every_reward_changes_no_choice():
    """A constant on every reward changes no policy's ranking in a continuing task; centred, the learner
    makes the same choices pick for pick. Without centring its values start at 0, which the constant moves
    nearer to or further from every return, and its choices differ (benchmarks/reward_shift.py)."""
    def picks(world_class, centering: float) -> list[str]:
        settings = SharshaSettings(epsilon=Schedule(0.2, 0.0, cycles=1000), reward_centering=centering)
        world, learner = world_class(), Learner(settings, seed=3)
        interpreter = icarus_lang.Interpreter(icarus_lang.loads(CONTINUOUS, world.vocabulary), world, learner)
        made, reward = [], None
        for _ in range(3000):
            decision = interpreter.decide()
            made.append(decision.action.name)
            learner.observe(decision.stack, reward)
            world.execute(decision.action)
            reward = world.reward()
        return made

    assert picks(Line, 0.01) == picks(ShiftedLine, 0.01)
    assert picks(Line, 0.0) != picks(ShiftedLine, 0.0)


def test_optimism_needs_centring_and_is_not_negative():
    assert SharshaSettings(reward_centering=0.001, optimism=0.5).check() is None
    assert "reward_centering" in SharshaSettings(optimism=0.5, reward_centering=0.0).check()
    assert "negative" in SharshaSettings(reward_centering=0.001, optimism=-1.0).check()
