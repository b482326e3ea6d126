"""The learner's documented rules, each against a value computed here by hand.

Normalisation is (x - mean) / population sd per feature, clipped, with the
bias left at 1; exploration rates are measured over many choices and
compared with epsilon or the softmax probabilities; commit mode values an
option by its callee's arguments alone and learns as SARSA(lambda) does.
Every test sets the settings it relies on, so the defaults may change.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import make_world

import icarus_lang
from icarus_lang.errors import ConfigError
from icarus_lang.learning import Learner, Schedule, SharshaSettings
from icarus_lang.learning.values import REFRESH, ValueFunction
from icarus_lang.settings import load_settings


def by_hand(rows: np.ndarray, x: list[float], clip: float) -> list[float]:
    """The documented normalisation of ``x`` by the statistics of ``rows`` (bias in column 0)."""
    mean, sd = rows.mean(axis=0), rows.std(axis=0)  # population sd (ddof 0), as documented
    out = [1.0]
    for xi, m, s in zip(x[1:], mean[1:], sd[1:]):
        z = (xi - m) / s if s > 1e-9 else 0.0  # a feature that never varied contributes nothing
        out.append(min(clip, max(-clip, z)))
    return out


def observed(rows: np.ndarray) -> ValueFunction:
    vf = ValueFunction("Top", ["bias", "a", "b", "c"])
    for row in rows:
        vf.observe(row.tolist())
    return vf


def sample_rows(n: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([np.ones(n), rng.normal(3.0, 2.0, n), rng.normal(-40.0, 0.5, n), np.full(n, 7.0)])


@pytest.mark.parametrize("clip", [5.0, 2.5])
def test_a_normalised_feature_is_its_distance_from_the_mean_in_sds_clipped(clip):
    rows = sample_rows(45)
    vf = observed(rows)
    assert vf.count == 45
    assert vf.mean[1:] == pytest.approx(rows.mean(axis=0)[1:], rel=1e-12)
    assert vf.std()[1:] == pytest.approx(rows.std(axis=0)[1:], rel=1e-9)
    assert vf.m2[1:] == pytest.approx(((rows - rows.mean(axis=0)) ** 2).sum(axis=0)[1:], rel=1e-9)
    # within the clip, far above it ([1, 6] sds) and far below it; the constant feature gives 0
    for x in ([1.0, 4.0, -40.2, 7.0], [1.0, 3.0 + 12 * rows[:, 1].std(), -35.0, 9.0], [1.0, -30.0, -60.0, 0.0]):
        assert vf.normalise(x, clip) == pytest.approx(by_hand(rows, x, clip), rel=1e-9, abs=1e-12)


def test_the_applied_normalisation_is_refreshed_every_refresh_observations():
    rows = sample_rows(2 * REFRESH + 5, seed=8)
    first = REFRESH + 3
    vf = observed(rows[:first])
    x = [1.0, 5.0, -40.5, 7.0]
    assert vf.normalise(x, 5.0) == pytest.approx(by_hand(rows[:first], x, 5.0))
    for row in rows[first:first + REFRESH - 1]:
        vf.observe(row.tolist())
    assert vf.normalise(x, 5.0) == pytest.approx(by_hand(rows[:first], x, 5.0))  # not yet refreshed
    vf.observe(rows[first + REFRESH - 1].tolist())
    assert vf.normalise(x, 5.0) == pytest.approx(by_hand(rows[:first + REFRESH], x, 5.0))


def test_one_observation_has_no_spread():
    vf = observed(sample_rows(1))
    assert vf.std() == [0.0, 0.0, 0.0, 0.0]
    assert vf.normalise([1.0, 9.0, 9.0, 9.0], 5.0) == [1.0, 0.0, 0.0, 0.0]


def test_a_model_file_round_trip_and_its_errors():
    rows = sample_rows(40)
    vf = observed(rows)
    vf.weights = [0.5, -1.0, 2.0, 0.25]
    x = [1.0, 2.0, -40.0, 7.0]
    expected = vf.normalise(x, 5.0)
    data = vf.to_json()
    assert data["normalization"]["count"] == 40
    assert data["normalization"]["std"][1:] == pytest.approx(rows.std(axis=0)[1:])
    loaded = ValueFunction.from_json("Top", data)
    assert loaded.weights == vf.weights and loaded.count == 40
    assert loaded.normalise(x, 5.0) == expected
    # A model saved before it was ever valued gets its applied normalisation from its statistics.
    fresh = ValueFunction.from_json("Top", observed(rows).to_json())
    assert fresh.normalise(x, 5.0) == pytest.approx(by_hand(rows, x, 5.0))

    def broken(change):
        copy = __import__("json").loads(__import__("json").dumps(data))
        change(copy)
        with pytest.raises(ValueError):
            ValueFunction.from_json("Top", copy)

    broken(lambda d: d["weights"].pop())
    broken(lambda d: d["normalization"]["mean"].pop())
    broken(lambda d: d["normalization"]["m2"].append(0.0))
    broken(lambda d: d["normalization"]["m2"].__setitem__(2, float("inf")))
    broken(lambda d: d["weights"].__setitem__(1, float("nan")))
    broken(lambda d: d["normalization"]["applied"]["scale"].pop())


# -- exploration ---------------------------------------------------------------------

CHOOSE = "Top () :means [ go(1) go(2) go(3) go(4) ]"
N = 4000


def run_choices(source: str, settings: SharshaSettings, cycles: int, seed: int = 5, fallback: float = 0.0,
                scale: float = 1.0):
    """The decisions of a learner that values ``go(v)`` and ``A(v)`` at ``scale`` v, and a ``go`` option
    of Top called with 0 at ``fallback``."""
    world = make_world({}, ("go",))
    learner = Learner(settings, seed=seed)
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, learner)
    interpreter.decide()  # meets every calling path, creating its value function
    for vf in learner.functions.values():
        if vf.names in (["bias", "go.arg1"], ["bias", "A.?x"]):
            vf.weights = [0.0, scale]
    decisions = []
    for _ in range(cycles):
        decision = interpreter.decide()
        decisions.append(decision)
        learner.observe(decision.stack, None)
        if decision.action.args == (0,):
            for vf in learner.functions.values():
                if vf.names == ["bias", "go.arg1"]:
                    vf.weights = [fallback, scale]
    return decisions, learner


def explore(exploration: str, **schedules) -> SharshaSettings:
    return SharshaSettings(exploration=exploration, normalize=False, learn=False, **schedules)


def constant(value: float) -> Schedule:
    return Schedule(value, value, shape="constant")


def within(rate: float, p: float, n: int) -> bool:
    return abs(rate - p) <= 4 * math.sqrt(p * (1 - p) / n) + 1e-12


@pytest.mark.parametrize("commit", [False, True])
@pytest.mark.parametrize("epsilon", [0.0, 0.2])
def test_epsilon_greedy_explores_at_the_rate_epsilon_says(commit, epsilon):
    source = CHOOSE.replace(":means", ":means commit") if commit else CHOOSE
    decisions, _ = run_choices(source, explore("epsilon-greedy", epsilon=constant(epsilon)), N)
    picks = [d.action.args[0] for d in decisions]
    # A random pick is uniform over the four options, so it takes a worse one 3 times in 4.
    for option in (1, 2, 3):
        assert within(picks.count(option) / N, epsilon / 4, N), (option, picks.count(option))
    assert within(picks.count(4) / N, 1 - 3 * epsilon / 4, N)


def test_epsilon_follows_its_schedule_as_the_learner_counts_cycles():
    settings = SharshaSettings(exploration="epsilon-greedy", normalize=False, epsilon=Schedule(1.0, 0.0, cycles=2000),
                               alpha=constant(0.0))
    decisions, learner = run_choices(CHOOSE, settings, 4000)
    assert learner.cycle == 4000
    # epsilon falls linearly from 1 to 0 over the first 2,000 cycles: mean 0.5 there, 0 after
    early = [d.action.args[0] != 4 for d in decisions[:2000]]
    assert within(sum(early) / 2000, 0.5 * 3 / 4, 2000)
    assert not any(d.action.args[0] != 4 for d in decisions[2001:])


def softmax(values, temperature):
    top = max(values)
    weights = [math.exp((v - top) / temperature) for v in values]
    return [w / sum(weights) for w in weights]


@pytest.mark.parametrize("temperature", [1.0, 2.5])
def test_softmax_picks_each_option_with_its_boltzmann_probability(temperature):
    decisions, _ = run_choices(CHOOSE, explore("softmax", temperature=constant(temperature)), N)
    picks = [d.action.args[0] for d in decisions]
    for option, p in zip((1, 2, 3, 4), softmax([1, 2, 3, 4], temperature)):
        assert within(picks.count(option) / N, p, N), (option, picks.count(option) / N, p)


def test_greedy_and_a_zero_temperature_take_the_best_option_always():
    for settings in (explore("greedy"), explore("softmax", temperature=constant(0.0))):
        for source in (CHOOSE, CHOOSE.replace(":means", ":means commit")):
            decisions, _ = run_choices(source, settings, 200)
            assert {d.action.args[0] for d in decisions} == {4}


def test_softmax_over_values_in_the_hundreds_does_not_overflow():
    # exp(value / T) alone overflows past about 709: the probabilities are computed relative to the best.
    for source in (CHOOSE, CHOOSE.replace(":means", ":means commit")):
        decisions, _ = run_choices(source, explore("softmax", temperature=constant(1.0)), 50, scale=400.0)
        assert {d.action.args[0] for d in decisions} == {4}


# Every A fails, so commit mode tries the As in their ranked order before the fallback go(0) (valued
# -50, so that softmax as good as never ranks it before an A; a shuffle puts it anywhere).
RANKED = """
Top () :means commit [ A(1) A(2) A(3) A(4) go(0) ]
A (?x) :requires [ ?x > 10 ] :means [ go(?x) ]
"""


def ranked_orders(settings: SharshaSettings, cycles: int) -> list[tuple]:
    decisions, _ = run_choices(RANKED, settings, cycles + 1, fallback=-50.0)
    orders = []
    for d in decisions[1:]:
        top = d.action.parent
        assert repr(d.action) == "go(0)" and top.name == "Top"
        orders.append(tuple(c.args[0] for c in top.candidates))
    return orders


def test_commit_ranks_by_value_and_epsilon_shuffles_the_whole_order():
    assert set(ranked_orders(explore("greedy"), 50)) == {(4, 3, 2, 1, 0)}
    orders = ranked_orders(explore("epsilon-greedy", epsilon=constant(0.3)), N)
    # A shuffled order is uniform over the 5! orders: the ranked one comes up 1 time in 120.
    assert within(sum(o != (4, 3, 2, 1, 0) for o in orders) / N, 0.3 * 119 / 120, N)
    for v in (4, 3, 2, 1, 0):
        first = 0.3 / 5 + (0.7 if v == 4 else 0.0)
        assert within(sum(o[0] == v for o in orders) / N, first, N), v
    # The fallback applies, so the order tried ends there: it comes last unless shuffled elsewhere.
    assert within(sum(len(o) == 5 for o in orders) / N, 0.7 + 0.3 / 5, N)


def test_softmax_ranking_samples_without_replacement_in_proportion_to_exp_value():
    temperature = 0.8
    orders = ranked_orders(explore("softmax", temperature=constant(temperature)), N)
    assert all(len(o) == 5 and o[-1] == 0 for o in orders)
    # Exact Plackett-Luce probabilities of each A at each position, by enumeration.
    exact = {}
    for order in itertools.permutations((1, 2, 3, 4)):
        p, remaining = 1.0, list(order)
        for pick in order:
            p *= softmax(remaining, temperature)[remaining.index(pick)]
            remaining.remove(pick)
        for position, v in enumerate(order):
            exact[(position, v)] = exact.get((position, v), 0.0) + p
    for (position, v), p in exact.items():
        assert within(sum(o[position] == v for o in orders) / N, p, N), (position, v, p)


# -- commit mode's values and learning ---------------------------------------------------

UNKNOWN = """
Top () :means commit [ Sub(1) Sub(2) Sub(3) ]
Sub (?x) :requires [ bind (?y, 10 * ?x) bind (?z, ?x + 100) ] :means [ go(?x) ]
"""


def commit_options(settings: SharshaSettings, weights):
    """UNKNOWN's three Sub options offered in commit mode, each option's path with statistics of its own
    (400 observations) and the weights ``weights(vf, rng)`` gives it: the decision, the options offered
    with their values, the paths' value functions and their observations."""
    world = make_world({}, ("go",))
    learner = Learner(settings)
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(UNKNOWN, world.vocabulary), world, learner)
    learner.observe(interpreter.decide().stack, None)
    subs = sorted((vf for vf in learner.functions.values() if vf.names[1:] == ["Sub.?x", "Sub.?y", "Sub.?z"]),
                  key=lambda vf: vf.key)
    assert len(subs) == 3
    rng = np.random.default_rng(4)
    stats = []
    for vf in subs:
        rows = np.column_stack([np.ones(400), rng.uniform(0, 5, 400), rng.uniform(-3, 9, 400), rng.uniform(2, 4, 400)])
        for row in rows:
            vf.observe(row.tolist())
        vf.weights = weights(vf, rng)
        stats.append(rows)
    decision = interpreter.decide()
    (offered,) = learner.last_values.values()
    return decision, offered, subs, stats


def test_commit_values_an_option_by_its_arguments_with_its_other_features_at_their_mean():
    weights = [0.5, 1.0, -2.0, 3.0]
    settings = SharshaSettings(exploration="greedy", normalize=True, clip=100.0, learn=False)
    decision, offered, _, stats = commit_options(settings, lambda vf, rng: list(weights))
    for (candidate, value), rows in zip(offered, stats):
        (x,) = candidate.args
        z = (x - rows[:, 1].mean()) / rows[:, 1].std()
        # ?y and ?z are not bound before investigation: 0 once normalised, whatever their raw 0 would give
        assert value == pytest.approx(weights[0] + weights[1] * z, rel=1e-9)
    best = max(offered, key=lambda cv: cv[1])[0]
    assert decision.action.args == best.args


def test_a_statement_option_ranks_at_value_zero_in_commit_mode():
    world = make_world({}, ("go",))
    source = "Top () :means commit [ go(5) sequence [ go(7) ] ]"
    learner = Learner(SharshaSettings(exploration="greedy", normalize=False, learn=False))
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, learner)
    learner.observe(interpreter.decide().stack, None)
    for vf in learner.functions.values():
        if vf.names == ["bias", "go.arg1"]:
            vf.weights = [-1.0, 0.0]  # go(5) is worth -1, below the statement's 0
    assert repr(interpreter.decide().action) == "go(7)"
    (offered,) = learner.last_values.values()
    assert [value for _, value in offered] == [-1.0, 0.0]


class Line(icarus_lang.World):
    """States 0, 1, 2; left and right move one step; reward 1 for landing in state 2."""

    X = ((0.3, 1.5), (-1.2, 0.4), (2.0, -0.7))

    def __init__(self):
        super().__init__()
        self.state = 0
        self.add_sensor("x1", lambda: self.X[self.state][0])
        self.add_sensor("x2", lambda: self.X[self.state][1])
        self.add_action("left", lambda: setattr(self, "state", max(0, self.state - 1)))
        self.add_action("right", lambda: setattr(self, "state", min(2, self.state + 1)))


# lam 0.001: gamma lam is under the rescaling threshold, so the traces are rescaled every cycle.
@pytest.mark.parametrize("traces, lam", [("accumulating", 0.7), ("replacing", 0.7), ("accumulating", 0.001)])
def test_commit_mode_on_a_one_level_plan_learns_exactly_what_sarsa_lambda_learns(traces, lam):
    source = "Top () :requires [ bind (?a, x1()) bind (?b, x2()) ] :means commit [ left() right() ]"
    alpha, gamma = 0.3, 0.9
    settings = SharshaSettings(alpha=constant(alpha), gamma=gamma, lam=lam, traces=traces, normalize=False,
                               exploration="epsilon-greedy", epsilon=constant(0.3), reward_centering=0.0)
    world = Line()
    learner = Learner(settings, seed=2)
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, learner)
    record, reward = [], None
    for _ in range(2000):
        decision = interpreter.decide()
        record.append((world.state, decision.action.name, reward))
        learner.observe(decision.stack, reward)
        world.execute(decision.action)
        reward = 1.0 if world.state == 2 else 0.0
    assert {name for _, name, _ in record} == {"left", "right"}

    def features(state):
        return np.array([1.0, *Line.X[state]])

    w = {a: np.zeros(3) for a in ("left", "right")}
    z = {a: np.zeros(3) for a in ("left", "right")}
    for (state, action, _), (next_state, next_action, r) in zip(record, record[1:]):
        x = features(state)
        delta = r + gamma * w[next_action] @ features(next_state) - w[action] @ x
        for a in z:
            z[a] *= gamma * lam
        step = alpha / max(1.0, x @ x) * x
        z[action] = step if traces == "replacing" else z[action] + step
        for a in w:
            w[a] += delta * z[a]
    assert learner.finite()
    for action in ("left", "right"):
        (vf,) = [f for k, f in learner.functions.items() if k.split(">")[-1].startswith(action + "@")]
        assert vf.weights == pytest.approx(list(w[action]), abs=1e-9)


# -- settings ------------------------------------------------------------------------


def test_schedules_at_their_ends_and_between():
    assert Schedule(1.0, 0.0, cycles=1).at(1) == 0.0
    assert Schedule(1.0, 0.0, cycles=1).at(0) == 1.0
    assert Schedule(0.8, 0.2, cycles=0).at(50) == 0.8  # no length: stays at its start
    assert Schedule(0.8, 0.2, cycles=40).at(10) == pytest.approx(0.2 + 0.6 * 0.75)
    assert Schedule(0.8, 0.2, cycles=40, shape="exponential").at(10) == pytest.approx(0.2 + 0.6 * math.exp(-0.25))
    assert Schedule(0.8, 0.2, cycles=40, shape="constant").at(10) == 0.8


@pytest.mark.parametrize("change, message", [
    ({"exploration": "boltzmann"}, "exploration must be one of"),
    ({"traces": "dutch"}, "traces must be one of"),
    ({"alpha": Schedule(0.1, 0.0, shape="cubic")}, "alpha.shape must be one of"),
    ({"temperature": Schedule(-0.1, 0.0)}, "temperature.start must not be negative"),
    ({"epsilon": Schedule(0.1, -0.1)}, "epsilon.end must not be negative"),
    ({"alpha": Schedule(0.1, 0.0, cycles=-5)}, "alpha.cycles must not be negative"),
    ({"gamma": 1.01}, "gamma must lie in [0, 1]"),
    ({"gamma": -0.01}, "gamma must lie in [0, 1]"),
    ({"lam": 1.5}, "lam must lie in [0, 1]"),
    ({"lam": -0.5}, "lam must lie in [0, 1]"),
    ({"epsilon": Schedule(1.01, 0.0)}, "epsilon.start must lie in [0, 1]"),
    ({"epsilon": Schedule(1.0, 1.5)}, "epsilon.end must lie in [0, 1]"),
    ({"clip": 0.0}, "clip must be positive"),
])
def test_each_bad_setting_is_named(change, message):
    base = dict(exploration="epsilon-greedy", traces="accumulating", gamma=0.9, lam=0.5, clip=5.0,
                alpha=constant(0.1), epsilon=constant(0.1), temperature=constant(0.5))
    assert SharshaSettings(**base).check() is None
    assert SharshaSettings(**{**base, "gamma": 1.0, "lam": 0.0, "epsilon": Schedule(1.0, 1.0)}).check() is None
    assert SharshaSettings(**{**base, "gamma": 0.0, "lam": 1.0, "epsilon": Schedule(0.0, 0.0)}).check() is None
    problem = SharshaSettings(**{**base, **change}).check()
    assert problem is not None and problem.startswith(message), problem


def test_the_documented_defaults_are_the_codes():
    # docs/learning.md's settings table: "0.1 → 0.01 linear over 32,000 cycles", "0.99", "true", ...
    doc = (Path(__file__).resolve().parent.parent / "docs" / "learning.md").read_text(encoding="utf-8")
    rows = dict(re.findall(r"^\| `(\w+)` \| ([^|]+?) \|", doc, re.M))
    defaults = SharshaSettings()
    assert set(rows) == {f.name for f in dataclasses.fields(SharshaSettings)}
    for name, text in rows.items():
        value = getattr(defaults, name)
        if isinstance(value, Schedule):
            start, end, shape, cycles = re.fullmatch(r"([\d.]+) → ([\d.]+) (\w+)(?: over ([\d,]+) cycles)?",
                                                     text).groups()
            assert (value.start, value.end, value.shape) == (float(start), float(end), shape), name
            if cycles:
                assert value.cycles == int(cycles.replace(",", "")), name
        elif isinstance(value, tuple):  # an array, as a TOML file writes it
            assert json.loads(text.split()[0]) == list(value), name
        elif isinstance(value, bool):
            assert text == str(value).lower(), name
        elif isinstance(value, str):
            assert text.split()[0] == value, name
        else:
            assert float(text.split()[0]) == value, name


def test_learner_settings_from_toml(tmp_path):
    base = SharshaSettings(gamma=0.9, lam=0.5)  # a resumed model's
    assert load_settings(None).learner_over(base) is base
    path = tmp_path / "settings.toml"
    path.write_text("[freeway]\ndensity = 12\n")
    assert load_settings(path).learner_over(base) == base and load_settings(path).learner == SharshaSettings()
    path.write_text("[learner]\ngamma = 0.5\nepsilon = { start = 0.3, end = 0.1, cycles = 100 }\n")
    settings = load_settings(path)
    loaded = settings.learner_over(base)
    assert (loaded.gamma, loaded.lam, loaded.epsilon) == (0.5, 0.5, Schedule(0.3, 0.1, cycles=100))
    assert (settings.learner.gamma, settings.learner.lam) == (0.5, SharshaSettings().lam)  # a new run: the defaults
    path.write_text('[learner]\nexploration = "boltzmann"\n')
    with pytest.raises(ConfigError, match="learner.exploration: must be one of"):
        load_settings(path)
    path.write_text("[learner]\nalpha = 0.1\n")  # a plain number: a step size that stays put
    assert load_settings(path).learner.alpha == Schedule(0.1, 0.1, shape="constant")
    assert all(load_settings(path).learner.alpha.at(cycle) == 0.1 for cycle in (0, 10_000, 10**9))
    path.write_text("[learner]\nalpha = true\n")
    with pytest.raises(ConfigError, match="learner.alpha: expected a number or a table"):
        load_settings(path)
    path.write_text("[learner]\nepsilon = 2\n")  # the key the file wrote, not the schedule's start
    with pytest.raises(ConfigError) as raised:
        load_settings(path)
    assert (raised.value.key, raised.value.expected) == ("learner.epsilon", "must lie in [0, 1], found 2.0")
    # Over a resumed model's settings, a problem with one the file did not give is the combination's
    path.write_text("[learner]\nnormalize = false\n")
    with pytest.raises(ConfigError) as raised:
        load_settings(path).learner_over(SharshaSettings(trust_updates=5))
    assert raised.value.key == "learner" and raised.value.expected.startswith("trust_updates counts the options'")
    path.write_text("[learner]\nnormalize = false\ntrust_updates = 3\n")
    with pytest.raises(ConfigError) as raised:
        load_settings(path).learner_over(SharshaSettings())
    assert raised.value.key == "learner.trust_updates"


def test_frozen_settings_learn_nothing_choose_greedily_and_keep_the_rest():
    settings = SharshaSettings(gamma=0.9, lam=0.5, exploration="softmax", epsilon=Schedule(0.3, 0.1, cycles=100),
                               state_features=True)
    frozen = settings.frozen()
    assert (frozen.learn, frozen.exploration) == (False, "greedy")
    assert dataclasses.replace(frozen, learn=True, exploration="softmax") == settings
    assert settings.learn and settings.exploration == "softmax"  # a copy: the settings trained with are unchanged
