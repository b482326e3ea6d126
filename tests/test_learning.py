"""SHARSHA on small worlds whose answers are known: analytic values, plain SARSA(lambda), a clear choice."""

from __future__ import annotations

import random

import numpy as np
import pytest

import icarus_lang
from icarus_lang.learning import Divergence, Learner, Schedule, SharshaSettings

GAMMA = 0.9


class Line(icarus_lang.World):
    """States 0, 1, 2 on a line; left and right move one step (walls at the ends).

    Reward 1 for each move that lands in state 2, else 0.
    """

    def __init__(self, start: int = 0):
        super().__init__()
        self.state = start
        self.add_sensor("state", lambda: self.state)
        self.add_sensor("x1", lambda: (0.3, -1.2, 2.0)[self.state])
        self.add_sensor("x2", lambda: (1.5, 0.4, -0.7)[self.state])
        self.add_action("left", self.left)
        self.add_action("right", self.right)

    def left(self):
        self.state = max(0, self.state - 1)

    def right(self):
        self.state = min(2, self.state + 1)

    def reward(self) -> float:
        return 1.0 if self.state == 2 else 0.0


ONE_HOT = """
Top ()
  :requires [ bind (?s0, state() = 0)
              bind (?s1, state() = 1)
              bind (?s2, state() = 2) ]
  :means [ left() right() ]
"""

CONTINUOUS = """
Top ()
  :requires [ bind (?a, x1())
              bind (?b, x2()) ]
  :means [ left() right() ]
"""


def train(source: str, settings: SharshaSettings, cycles: int, seed: int = 1, record=None):
    world = Line()
    learner = Learner(settings, seed=seed)
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, learner)
    reward = None
    for _ in range(cycles):
        decision = interpreter.decide()
        if record is not None:
            record.append((world.state, decision.action.name, reward))
        learner.observe(decision.stack, reward)
        world.execute(decision.action)
        reward = world.reward()
    return world, learner, interpreter


def learned_values(source: str, learner: Learner) -> dict[tuple[int, str], float]:
    learner.finite()  # fold the traces, so that the weights can be shared with a frozen learner
    values = {}
    for state in range(3):
        world = Line(state)
        frozen = Learner(learner.settings.frozen(), functions=learner.functions)
        icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, frozen).decide()
        (offered,) = frozen.last_values.values()
        for candidate, value in offered:
            values[(state, candidate.site.callee)] = value
    return values


def q_random_policy(gamma: float) -> dict[tuple[int, str], float]:
    """Q^pi for the uniformly random policy, by solving the Bellman equations."""
    pairs = [(s, a) for s in range(3) for a in ("left", "right")]
    index = {p: i for i, p in enumerate(pairs)}
    A, b = np.eye(6), np.zeros(6)
    for (s, a), i in index.items():
        nxt = max(0, s - 1) if a == "left" else min(2, s + 1)
        b[i] = 1.0 if nxt == 2 else 0.0
        for a2 in ("left", "right"):
            A[i, index[(nxt, a2)]] -= gamma * 0.5
    q = np.linalg.solve(A, b)
    return {p: float(q[index[p]]) for p in pairs}


def test_converges_to_the_analytic_values_of_the_policy_it_follows():
    # The policy: uniformly random (epsilon 1), fixed, so Q^pi is well defined; one-hot state
    # features make the linear values able to represent it exactly.
    gamma = 0.6
    settings = SharshaSettings(alpha=Schedule(0.5, 0.0005, cycles=80_000), gamma=gamma, lam=0.5, normalize=False,
                               exploration="epsilon-greedy", epsilon=Schedule(1.0, 1.0, shape="constant"),
                               reward_centering=0.0)  # the discounted values of the rewards themselves
    _, learner, _ = train(ONE_HOT, settings, 80_000)
    learned, exact = learned_values(ONE_HOT, learner), q_random_policy(gamma)
    # Tolerance: over 8 seeds the largest error seen was 0.048; the values differ by 0.33 or more.
    for pair, value in exact.items():
        assert learned[pair] == pytest.approx(value, abs=0.08), (pair, learned[pair], value)
    distinct = sorted({round(v, 9) for v in exact.values()})
    assert len(distinct) == 3 and min(b - a for a, b in zip(distinct, distinct[1:])) > 0.3


ALPHA = 0.3


def one_level_run(traces: str, lam: float, values: str):
    """The CONTINUOUS plan trained 3,000 cycles at a constant step, random 30% of the time: (learner, record)."""
    settings = SharshaSettings(alpha=Schedule(ALPHA, ALPHA, shape="constant"), gamma=GAMMA, lam=lam, traces=traces,
                               normalize=False, epsilon=Schedule(0.3, 0.3, shape="constant"), values=values,
                               reward_centering=0.0)  # plain Sarsa(lambda); centring: test_learner_options.py
    record: list = []
    _, learner, _ = train(CONTINUOUS, settings, 3000, seed=4, record=record)
    return learner, record


def state_features(state: int) -> np.ndarray:
    """Bias, x1 and x2 of a state: what the CONTINUOUS plan binds."""
    return np.array([1.0, (0.3, -1.2, 2.0)[state], (1.5, 0.4, -0.7)[state]])


@pytest.mark.parametrize("traces, lam", [("accumulating", 0.7), ("accumulating", 0.0), ("replacing", 0.7)])
def test_a_one_level_plan_learns_exactly_what_plain_sarsa_lambda_learns(traces, lam):
    learner, record = one_level_run(traces, lam, "separate")
    # Independent linear Sarsa(lambda) on the same features: bias, x1, x2 of the state.
    features = state_features

    w = {a: np.zeros(3) for a in ("left", "right")}
    z = {a: np.zeros(3) for a in ("left", "right")}
    for t in range(len(record) - 1):
        state, action, _ = record[t]
        next_state, next_action, reward = record[t + 1]
        x, x_next = features(state), features(next_state)
        delta = reward + GAMMA * w[next_action] @ x_next - w[action] @ x
        step = ALPHA / max(1.0, x @ x) * x  # SHARSHA's step is normalised by the features' squared length
        for a in z:
            z[a] *= GAMMA * lam
        z[action] = step if traces == "replacing" else z[action] + step
        for a in w:
            w[a] += delta * z[a]
    learner.finite()  # fold pending trace contributions into the weights
    for action in ("left", "right"):
        (vf,) = [f for k, f in learner.functions.items() if k.split(">")[-1].startswith(action + "@")]
        assert vf.names == ["bias", "Top.?a", "Top.?b"]
        assert vf.weights == pytest.approx(list(w[action]), abs=1e-9)


@pytest.mark.parametrize("traces, lam", [("accumulating", 0.7), ("replacing", 0.7)])
def test_additive_values_are_plain_sarsa_lambda_over_the_frames_features_side_by_side(traces, lam):
    # Q(s, a) = w_top . x + w_a . x: one linear function of [x, x if a is left, x if a is right].
    learner, record = one_level_run(traces, lam, "additive")

    def features(state, action):
        x = state_features(state)
        return np.concatenate([x, x * (action == "left"), x * (action == "right")])

    w, z = np.zeros(9), np.zeros(9)
    for t in range(len(record) - 1):
        (state, action, _), (next_state, next_action, reward) = record[t], record[t + 1]
        x = features(state, action)
        delta = reward + GAMMA * w @ features(next_state, next_action) - w @ x
        step = ALPHA / max(1.0, x @ x) * x
        if traces == "replacing":  # the two frames' traces are replaced: the stack's blocks of z
            z *= GAMMA * lam
            for block in (slice(0, 3), slice(3, 6) if action == "left" else slice(6, 9)):
                z[block] = step[block]
        else:
            z = GAMMA * lam * z + step
        w += delta * z
    learner.finite()
    assert learner.functions["Top"].weights == pytest.approx(list(w[:3]), abs=1e-9)
    for action, block in (("left", w[3:6]), ("right", w[6:])):
        (vf,) = [f for k, f in learner.functions.items() if k.split(">")[-1].startswith(action + "@")]
        assert vf.weights == pytest.approx(list(block), abs=1e-9)


TWO_CHOICES = """
Top ()
  :requires [ bind (?s, state()) ]
  :means [ Go-left() Go-right() ]
Go-left () :means [ left() ]
Go-right () :means [ right() ]
"""


def test_a_clearly_better_option_is_learned():
    settings = SharshaSettings(gamma=0.8, epsilon=Schedule(0.3, 0.05, cycles=4000))
    _, learner, _ = train(TWO_CHOICES, settings, 4000)
    learner.finite()
    # Moving right always gets closer to the reward; greedy choice must now take it everywhere.
    for state in range(3):
        world = Line(state)
        greedy = Learner(settings.frozen(), functions=learner.functions)
        decision = icarus_lang.Interpreter(icarus_lang.loads(TWO_CHOICES, world.vocabulary), world, greedy).decide()
        assert repr(decision.action) == "right()", state
        assert [f.name for f in decision.stack] == ["Top", "Go-right", "right"]


def test_every_frame_of_the_stack_has_a_value_function():
    _, learner, _ = train(TWO_CHOICES, SharshaSettings(), 500)
    keys = set(learner.functions)
    # Calling paths name each call site by callee and its place in the caller: an option by its position.
    assert keys == {"Top", "Top>Go-left@means/0", "Top>Go-right@means/1", "Top>Go-left@means/0>left@means/0",
                    "Top>Go-right@means/1>right@means/0"}
    assert learner.functions["Top>Go-right@means/1>right@means/0"].names == ["bias", "Top.?s"]


def test_same_seed_same_learning():
    settings = SharshaSettings(exploration="softmax", temperature=Schedule(0.5, 0.5, shape="constant"))
    a = train(TWO_CHOICES, settings, 800, seed=9)[1]
    b = train(TWO_CHOICES, settings, 800, seed=9)[1]
    a.finite(), b.finite()
    assert {k: v.weights for k, v in a.functions.items()} == {k: v.weights for k, v in b.functions.items()}


def test_values_and_rewards_add_left_to_right_on_every_python():
    # 1e16 + 1 rounds back to 1e16: added in order the three make 0, where Python 3.12's compensated sum()
    # makes 1. A run must not depend on the Python that made it (icarus_lang/sequential.py).
    from icarus_lang.learning.values import Encoding, ValueFunction
    from icarus_lang.rewards import RewardTable
    from icarus_lang.sequential import total

    assert total([1e16, 1.0, -1e16]) == 0.0 and total(iter([0.5, 0.25]), 1) == 1.75
    learner = Learner(SharshaSettings(normalize=False))
    vf = ValueFunction("f", ["bias", "a", "b"])
    vf.weights = [1e16, 1.0, -1e16]
    assert learner.value(Encoding(vf, [1.0, 1.0, 1.0])) == 0.0
    table = RewardTable("t", "", {"a": 1e16, "b": 1.0, "c": -1e16})
    assert table.reward({"a": 1.0, "b": 1.0, "c": 1.0}) == 0.0


def test_divergence_stops_learning_with_a_clear_error():
    settings = SharshaSettings(alpha=Schedule(1e6, 1e6, shape="constant"), normalize=False, gamma=0.99)
    with pytest.raises(Divergence, match="diverged"):
        train(CONTINUOUS, settings, 5000)


def test_schedules():
    linear = Schedule(1.0, 0.0, cycles=100)
    assert (linear.at(0), linear.at(50), linear.at(100), linear.at(500)) == (1.0, 0.5, 0.0, 0.0)
    exponential = Schedule(1.0, 0.0, cycles=100, shape="exponential")
    assert exponential.at(100) == pytest.approx(np.exp(-1))
    assert Schedule(0.3, 0.0, shape="constant").at(10**6) == 0.3


def test_normalisation_statistics_are_the_running_mean_and_std():
    learner = Learner(SharshaSettings())
    world = Line()
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(CONTINUOUS, world.vocabulary), world, learner)
    seen = []
    rng = random.Random(2)
    for _ in range(300):
        world.state = rng.randrange(3)
        decision = interpreter.decide()
        seen.append((0.3, -1.2, 2.0)[world.state])
        learner.observe(decision.stack, 0.0)
    top = learner.functions["Top"]
    assert top.count == 300
    assert top.mean[1] == pytest.approx(np.mean(seen)) and top.std()[1] == pytest.approx(np.std(seen))
    frozen = Learner(learner.settings.frozen(), functions=learner.functions)
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(CONTINUOUS, world.vocabulary), world, frozen)
    frozen.observe(interpreter.decide().stack, 1.0)
    assert top.count == 300  # evaluation leaves the statistics alone


def test_a_statement_option_that_acts_is_valued_by_its_action():
    world = Line()
    source = "Top () :means [ sequence [ left() right() ] right() ]"
    learner = Learner(SharshaSettings(epsilon=Schedule(0.5, 0.5, shape="constant")))
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, learner)
    reward = None
    for _ in range(50):
        decision = interpreter.decide()
        learner.observe(decision.stack, reward)
        world.execute(decision.action)
        reward = world.reward()
    assert learner.cycle == 50


def test_the_stack_is_learned_from_final_bindings_not_from_those_at_choice_time():
    # Check's choice point is reached while Top's :requires has not bound ?d yet.
    world = Line(1)
    source = """Top () :requires [ Check() bind (?d, x1()) ] :means [ left() right() ]
    Check () :means [ Yes() Also() ]
    Yes () :objective [ true ] :means [ left() ]
    Also () :objective [ true ] :means [ right() ]"""
    learner = Learner(SharshaSettings(normalize=False))
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, learner)
    decision = interpreter.decide()
    learner.observe(decision.stack, None)
    (top,) = [e for e in learner._previous if e.vf.key == "Top"]
    assert top.raw == [1.0, -1.2]  # ?d = x1() in state 1


def test_a_frozen_learner_sharing_the_weights_leaves_them_alone():
    _, learner, _ = train(CONTINUOUS, SharshaSettings(normalize=False), 600, seed=5)
    learner.finite()
    before = {k: list(v.weights) for k, v in learner.functions.items()}
    frozen = Learner(learner.settings.frozen(), functions=learner.functions)
    world = Line(2)
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(CONTINUOUS, world.vocabulary), world, frozen)
    for _ in range(20):
        frozen.observe(interpreter.decide().stack, 1.0)
    assert {k: v.weights for k, v in learner.functions.items()} == before


def test_a_saved_model_values_frames_exactly_as_the_trained_learner(tmp_path):
    from icarus_lang.learning.values import ValueFunction

    _, learner, _ = train(CONTINUOUS, SharshaSettings(), 650, seed=6)
    learner.finite()
    for key, vf in learner.functions.items():
        loaded = ValueFunction.from_json(key, __import__("json").loads(__import__("json").dumps(vf.to_json())))
        for x in ([1.0, 0.3, 1.5], [1.0, -1.2, 0.4], [1.0, 2.0, -0.7]):
            raw = x[:len(vf.names)] + [0.0] * (len(vf.names) - len(x))
            assert loaded.normalise(raw, 5.0) == vf.normalise(raw, 5.0)
        assert loaded.weights == vf.weights


def test_training_on_the_freeway_keeps_every_estimate_within_the_discounted_reward_bound():
    # No value can exceed the largest reward over 1 - gamma. Early in a run the normalisation
    # statistics come from a few samples, so features sit at the clip; a step not normalised by
    # the features' length then overshot, and the weights reached 1e19 within 1,000 cycles.
    from pathlib import Path

    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward

    root = Path(__file__).resolve().parent.parent
    reward = load_reward(root / "rewards" / "safe.toml", FEATURES)
    training = Training(root / "plans" / "drive.icarus", reward=reward, freeway=FreewaySettings().with_density("high"),
                        seed=3, cycles=3000)
    largest_reward, largest_value = 0.0, 0.0
    for _ in range(3000):
        training.step()
        largest_reward = max(largest_reward, abs(training.drive.reward))
        for offered in training.learner.shown_values.values():
            largest_value = max(largest_value, *(abs(value) for _, value in offered))
    bound = largest_reward / (1 - training.learner.settings.gamma)
    assert 0 < largest_value <= bound, (largest_value, bound)
