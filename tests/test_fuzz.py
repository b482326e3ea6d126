"""Random and mutated inputs: the loaders raise only the project's own errors, each case in bounded time.

benchmarks/fuzz_campaign.py runs the same generators (tests/fuzz_inputs.py) for 100,000 cases.
"""

from __future__ import annotations

import time

import pytest
from fuzz_inputs import WRAPS, make_case, plan_seeds, run_case, table_seeds
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import icarus_lang
from icarus_lang import IcarusCheckError, IcarusSyntaxError
from icarus_lang.freeway.vocabulary import freeway_vocabulary

VOCABULARY = freeway_vocabulary()
TOKENS = [
    "Drive", "P", "Q", "(", ")", "[", "]", ",", ":objective", ":requires", ":means", ":bogus", "commit",
    "*not*", "bind", "sequence", "true", "false", "?x", "?y", "?tti", "velocity", "cruise", "abs", "-", "+",
    "*", "/", "<", ">=", "=", "!=", "3", "2.5", '"s"', "; c\n", "\n", " ", "time-to-impact", "hard-brake",
    "car-ahead-center", "#", "{", "?", "1e", "-x",
]
SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
PLANS, TABLES = plan_seeds(), table_seeds()
CASE_SECONDS = 2.0  # CPU seconds any one case may take (the campaign's bound)


def load(source: str) -> None:
    try:
        program = icarus_lang.loads(source, VOCABULARY, file="fuzz.icarus")
    except (IcarusSyntaxError, IcarusCheckError) as error:
        for d in error.diagnostics:
            assert d.span.line >= 1 and d.span.column >= 1
            d.render()
        return
    assert program.top in program.plans


@SETTINGS
@given(st.text(max_size=200))
def test_random_text(source):
    load(source)


@SETTINGS
@given(st.lists(st.sampled_from(TOKENS), max_size=60))
def test_token_soup(tokens):
    load(" ".join(tokens))


@SETTINGS
@given(st.lists(st.sampled_from(TOKENS), max_size=40))
def test_token_soup_inside_a_plan(tokens):
    load("Drive () :requires [ " + " ".join(tokens) + " ] :means [ cruise() ]")


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rng=st.randoms(use_true_random=False))
def test_mutated_plans_and_tables_raise_only_documented_errors_in_bounded_time(scratch, rng):
    # Token and byte mutations, truncation, deep nesting, huge lines, huge numbers and random bytes
    # of the shipped plans, reward tables and settings; a plan that loads also runs three cycles.
    target, mutation, data = make_case(rng, PLANS, TABLES)
    started = time.process_time()
    outcome = run_case(target, data, scratch)
    seconds = time.process_time() - started
    assert not outcome.startswith("escape:"), (target, mutation, outcome, data[:300])
    assert seconds < CASE_SECONDS, (target, mutation, len(data), seconds)


@pytest.mark.parametrize("opening, closing", WRAPS)
def test_nesting_far_past_the_limit_is_a_syntax_error(scratch, opening, closing):
    # 5,000 levels of the widest wrap, *not* (...), are 15,000 tokens: within the file's limit.
    source = "P () :requires [ " + opening * 5_000 + "true" + closing * 5_000 + " ] :means [ cruise() ]"
    try:
        icarus_lang.loads(source, VOCABULARY)
    except IcarusSyntaxError as error:
        assert "nested more than 100 deep" in str(error)
    else:  # parentheses group without nesting anything
        assert opening == "("


@pytest.mark.parametrize("target, text", [
    ("reward", "[weights]\ncutoff = " + "[" * 50_000 + "]" * 50_000),
    ("config", "[freeway]\ndensity = " + "{ a = " * 5_000 + "1" + " }" * 5_000),
    ("reward", "[weights]\ncutoff = " + "9" * 400),
    ("config", "[freeway]\nlanes = " + "9" * 4000),
])
def test_deep_or_huge_tables_are_config_errors(scratch, target, text):
    started = time.process_time()
    assert run_case(target, text, scratch) == "ConfigError"
    assert time.process_time() - started < CASE_SECONDS


@pytest.mark.parametrize("source, message", [
    ("P () :requires [ " + "9" * 400 + " > 1 ] :means [ cruise() ]", "number too large"),
    ("P () :requires [ " + "9" * 5000 + " > 1 ] :means [ cruise() ]", "number too large"),
    ("P () :requires [ 1e999 > 1 ] :means [ cruise() ]", "number too large"),
    ("P () :means [ " + "cruise() " * 30_000 + "]", "the file is too long: about 90,0"),
])
def test_huge_numbers_and_files_are_syntax_errors(source, message):
    with pytest.raises(IcarusSyntaxError, match=message):
        icarus_lang.loads(source, VOCABULARY)


def test_a_long_integer_literal_is_a_float():
    program = icarus_lang.loads("P () :requires [ 1234567890123456789 > 1 ] :means [ cruise() ]", VOCABULARY)
    assert program.plans["P"].requires[0].left.value == 1234567890123456789.0
    assert isinstance(program.plans["P"].requires[0].left.value, float)


JSON_VALUES = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
                           lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner,
                                                                                        max_size=3), max_leaves=8)


@pytest.fixture(scope="module")
def saved_model(tmp_path_factory):
    """A small trained model's JSON, the seed of the mutations below."""
    import json

    from test_episodes import Coin

    world = Coin()
    agent = icarus_lang.Agent(icarus_lang.loads("Top ()\n  :means [ go() ]\n", world.vocabulary), world,
                              reward={"paid": 1.0})
    agent.train(40)
    return json.loads(json.dumps(agent.model().to_json()))


def _paths(node, prefix=()):
    yield prefix
    children = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in children:
        yield from _paths(child, (*prefix, key))


def _mutate(data, root) -> None:
    """Replace one value anywhere under ``root`` (a table or list, changed in place) by any JSON value."""
    *parent, last = data.draw(st.sampled_from([p for p in _paths(root) if p]))
    node = root
    for key in parent:
        node = node[key]
    node[last] = data.draw(JSON_VALUES)


@SETTINGS
@given(data=st.data())
def test_a_mutated_model_file_is_a_config_error_or_a_model(saved_model, scratch, data):
    # Any value anywhere in a model file (the value functions, the plan, the world, the learner's
    # settings, the reward) replaced by any JSON value: reading it (load_model, and where `show --model`
    # looks for its plan) and continuing it as an agent raise the documented errors or nothing.
    import copy
    import json

    from icarus_lang.errors import ConfigError
    from icarus_lang.learning import Divergence
    from icarus_lang.models import load_model, plan_path

    model = copy.deepcopy(saved_model)
    _mutate(data, model)
    file = scratch / "mutated.json"
    file.write_text(json.dumps(model))
    try:
        loaded = load_model(file)
    except ConfigError:
        return
    assert isinstance(loaded.plan_file, str) and isinstance(loaded.world, dict)
    try:
        plan_path(loaded, file)
    except ConfigError as error:  # a plan file neither where the model says nor beside it ("<string>" here)
        assert error.key == "plan.file"
    from test_episodes import Coin

    world = Coin()
    program = icarus_lang.loads("Top ()\n  :means [ go() ]\n", world.vocabulary)
    try:  # an agent continuing it on the program it was trained on, its reward and values as mutated
        icarus_lang.Agent.load(file, world, program).train(3)
    except (ConfigError, Divergence):  # a finite but huge weight may overflow: training stops, as documented
        return


@pytest.fixture(scope="module")
def saved_checkpoint():
    """A short freeway run's checkpoint, 10 cycles before its diagnostics' first evaluation (every 1,000)."""
    import json

    from test_cli import DRIVE, ROOT

    from icarus_lang import checkpoint
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward

    reward = load_reward(ROOT / "rewards" / "airport.toml", FEATURES)

    def training(state=None):
        return Training(str(DRIVE), reward=reward, freeway=FreewaySettings(), seed=4, cycles=1200, window=600,
                        state=state)

    run = training()
    while run.cycle < 990:
        run.step()
    identity = checkpoint.identity(str(DRIVE), reward, FreewaySettings(), run.learner.settings, 4)
    state = json.loads(json.dumps(checkpoint.capture(run, identity)))
    taken = [p.reservoir.seen for p in run.diagnostics._points.values()]
    while run.cycle < 1200:
        run.step()
    # What a mutation could break later is reached: a full sample takes a situation after the resume.
    assert any(p.reservoir.seen > seen and p.reservoir.seen > p.reservoir.size
               for p, seen in zip(run.diagnostics._points.values(), taken, strict=True))
    return training, state


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_a_mutated_checkpoints_diagnostics_are_a_config_error_or_go_on(saved_checkpoint, scratch, data):
    # Any value in the diagnostics a checkpoint holds replaced by any JSON value: resuming raises a ConfigError,
    # or the diagnostics go on, through an evaluation of the flip sample and a full sample's next take, to the
    # run's end, and are saved and read back.
    import copy

    from icarus_lang.errors import ConfigError
    from icarus_lang.models import load_diagnostics, save_diagnostics

    training, state = saved_checkpoint
    state = copy.deepcopy(state)
    _mutate(data, state["diagnostics"])
    try:
        run = training(state)
    except ConfigError:
        return
    while run.cycle < 1200:
        run.step()
    save_diagnostics(run.report(), scratch / "m.json")
    load_diagnostics(scratch / "m.json")


@pytest.fixture(scope="module")
def saved_world_checkpoint(tmp_path_factory):
    """A room run's checkpoint (a world of one's own that keeps its state), 700 cycles in."""
    import json
    import sys

    from test_cli import ROOT

    from icarus_lang import agent_checkpoint
    from icarus_lang.agent import Agent, Tally

    room = ROOT / "examples" / "room"
    sys.path.insert(0, str(room))
    from room import Room

    plan, reward = room / "thermostat.icarus", room / "cosy.toml"

    def fresh():
        agent = Agent(plan, Room(seed=3), reward=reward, seed=3)
        agent.record_diagnostics(None, 500)
        return agent, Tally(agent.world.reward_features)

    agent, tally = fresh()
    for _ in range(700):
        tally.record(agent.step())
    identity = agent_checkpoint.identity(plan, agent.reward_table.weights, agent.learner.settings, 3, "room")
    where = agent_checkpoint.Where(0, agent.cycle, 2000, 500)
    return fresh, identity, json.loads(json.dumps(agent_checkpoint.capture(agent, tally, identity, where)))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_a_mutated_world_checkpoint_is_a_clear_error_or_goes_on(saved_world_checkpoint, scratch, data):
    # Any value of a user world's checkpoint replaced by any JSON value: reading it says it is of another run,
    # or it is a ConfigError, or the run goes on, through an evaluation of the diagnostics' flip sample, where
    # the world's own code may fail (a WorldError) or the values diverge; nothing but IcarusErrors escape.
    import copy
    import json

    from icarus_lang import agent_checkpoint
    from icarus_lang.checkpoint import state_path
    from icarus_lang.errors import IcarusError

    fresh, identity, saved = saved_world_checkpoint
    state = copy.deepcopy(saved)
    _mutate(data, state)
    model = scratch / "m.json"
    state_path(model).write_text(json.dumps(state))
    agent, tally = fresh()
    try:
        found, _ = agent_checkpoint.load(model, identity)
        if found is None:
            return
        agent_checkpoint.restore(agent, tally, found, diagnostics=True)
        for _ in range(400):
            tally.record(agent.step())
        agent.report()
        tally.summary()
    except IcarusError:
        return
