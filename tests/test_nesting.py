"""Nesting and stack depth: a documented limit, the same whatever the caller's stack, and no RecursionError."""

from __future__ import annotations

import sys

import pytest
from conftest import make_world

import icarus_lang
from icarus_lang import display, stack
from icarus_lang.freeway.vocabulary import freeway_vocabulary

LIMIT = stack.NESTING_LIMIT
WORLD = make_world({"s": 1.0}, actions=("go", "stay"))

# Each builds a plan whose deepest clause nests ``depth`` levels (a clause is level 1).
SHAPES = {
    "not": lambda d: "P () :requires [ " + "*not* (" * (d - 1) + "true" + ")" * (d - 1) + " ] :means [ go() ]",
    "negate": lambda d: "P () :requires [ " + "-" * (d - 2) + "s() > 0 ] :means [ go() ]",
    "abs": lambda d: "P () :requires [ " + "abs(" * (d - 2) + "s()" + ")" * (d - 2) + " > 0 ] :means [ go() ]",
    "sum": lambda d: "P () :requires [ " + " + ".join(["s()"] * (d - 1)) + " > 0 ] :means [ go() ]",
    "sequence": lambda d: "P () :means [ " + "sequence [ " * (d - 1) + "go()" + " ]" * (d - 1) + " ]",
}


@pytest.fixture(autouse=True)
def _restore_recursion_limit():
    # Each test starts from the same limit, whatever a failing one left.
    old = sys.getrecursionlimit()
    yield
    sys.setrecursionlimit(old)


def at_depth(frames: int, function):
    """Call ``function`` with about ``frames`` more frames on the stack than now."""
    if frames <= 0:
        return function()
    return at_depth(frames - 1, function)


def load_and_run(source: str):
    program = icarus_lang.loads(source, WORLD.vocabulary)
    return program, icarus_lang.Interpreter(program, WORLD).decide()


@pytest.mark.parametrize("shape", SHAPES)
def test_the_limit_is_the_same_at_any_caller_depth(shape):
    # Just below Python's recursion limit the deepest allowed plan still loads and runs,
    # and one level more is the project's own syntax error.
    headroom = sys.getrecursionlimit() - stack.depth() - 30
    for frames in (0, headroom):
        program, decision = at_depth(frames, lambda: load_and_run(SHAPES[shape](LIMIT)))
        assert program.nesting == LIMIT
        assert decision.cycle == 1
        with pytest.raises(icarus_lang.IcarusSyntaxError, match=f"nested more than {LIMIT} deep") as caught:
            at_depth(frames, lambda: load_and_run(SHAPES[shape](LIMIT + 1)))
        assert caught.value.diagnostic.span.line == 1


def test_the_issue_reproducers_are_syntax_errors_with_a_caret():
    # 490 nested *not* ( used to raise a VisitError wrapping a RecursionError out of loads().
    source = "P () :requires [ " + "*not* (" * 490 + "true" + ")" * 490 + " ] :means [ cruise() ]"
    with pytest.raises(icarus_lang.IcarusSyntaxError) as caught:
        icarus_lang.loads(source, freeway_vocabulary())
    span = caught.value.diagnostic.span
    # The caret stands on the first *not* past the limit: the 101st.
    assert span.column == len("P () :requires [ ") + 7 * LIMIT + 1
    assert source[span.column - 1:].startswith("*not* (")
    assert "^" in caught.value.diagnostic.render()
    for source in ("P () :requires [ bind (?x, " + " + ".join(["1"] * 488) + ") ] :means [ cruise() ]",
                   "P () :requires [ " + "-" * 600 + "1 > 0 ] :means [ cruise() ]"):
        with pytest.raises(icarus_lang.IcarusSyntaxError, match="nested more than"):
            icarus_lang.loads(source, freeway_vocabulary())


def test_parentheses_alone_do_not_nest():
    source = "P () :requires [ " + "(" * 3000 + "true" + ")" * 3000 + " ] :means [ go() ]"
    program, decision = load_and_run(source)
    assert program.nesting == 1 and decision.action.name == "go"


def test_a_long_chain_of_plans_checks_and_runs_under_a_low_recursion_limit():
    # 600 plans, each handing an output variable to the next: the checker walks the whole
    # chain to decide that ?x can return a value, and each cycle runs through every plan.
    plans = [f"P{i} (?x) :means [ P{i + 1}(?x) ]" for i in range(600)]
    source = "Top () :requires [ P0(?y) ] :means [ go() ]\n" + "\n".join(plans) + "\nP600 (?x) :objective [ bind (?x, 1) ]"
    sys.setrecursionlimit(200)
    program, decision = at_depth(100, lambda: load_and_run(source))
    assert decision.action.name == "go" and len(program.plans) == 602


def _deepest(function) -> int:
    """The most frames ``function`` has on the stack at once, counted from the caller."""
    base, deepest = stack.depth(), [0]

    def profile(frame, event, arg):
        if event == "call":
            count = 0
            while frame is not None:
                frame, count = frame.f_back, count + 1
            deepest[0] = max(deepest[0], count)

    sys.setprofile(profile)
    try:
        function()
    finally:
        sys.setprofile(None)
    return deepest[0] - base


@pytest.mark.parametrize("shape", ["not", "negate", "abs", "sum", "sequence"])
def test_frames_per_level_bound_what_each_pass_takes(shape):
    from icarus_lang.check import check
    from icarus_lang.parser import parse

    def passes(depth):
        program = parse(SHAPES[shape](depth))
        checked = check(program, WORLD.vocabulary)
        interpreter = icarus_lang.Interpreter(checked, WORLD)
        return (_deepest(lambda: check(program, WORLD.vocabulary)),
                _deepest(lambda: icarus_lang.Interpreter(checked, WORLD)), _deepest(interpreter.decide))

    shallow, deep = passes(10), passes(60)
    for a, b in zip(shallow, deep):
        assert 0 < (b - a) / 50 <= stack.FRAMES_PER_LEVEL


RECURSIVE = {
    "plain": "R (?n) :requires [ ?n > 0 ] :means [ R(?n - 1) ]",
    "choice": "R (?n) :requires [ ?n > 0 ] :means [ R(?n - 1) stay() ]",
    "commit": "R (?n) :requires [ ?n > 0 ] :means commit [ R(?n - 1) stay() ]",
    "negated": "R (?n) :requires [ *not* (?n <= 0) ] :means [ *not* R(?n - 1) stay() ]",
    "sequence": "R (?n) :requires [ ?n > 0 ] :means [ sequence [ R(?n - 1) go() ] stay() ]",
    "objective": "R (?n) :objective [ ?n <= 0 ] :requires [ *not* *not* R(?n - 1) ] :means [ go() ]",
}


@pytest.mark.parametrize("shape", RECURSIVE)
def test_frames_per_plan_bound_what_a_recursive_call_takes(shape):
    def deepest(depth):
        program = icarus_lang.loads(f"Top () :means [ R({depth}) ]\n" + RECURSIVE[shape], WORLD.vocabulary)
        return _deepest(icarus_lang.Interpreter(program, WORLD, max_depth=500).decide)

    per_plan = (deepest(80) - deepest(20)) / 60
    assert 0 < per_plan <= stack.FRAMES_PER_PLAN


def test_runaway_recursion_is_a_runtime_error_at_max_depth_at_any_caller_depth():
    program = icarus_lang.loads("Top () :means [ R() ]\nR () :means [ R() ]", WORLD.vocabulary)
    headroom = sys.getrecursionlimit() - stack.depth() - 30
    for frames in (0, headroom):
        with pytest.raises(icarus_lang.IcarusRuntimeError, match="recursion deeper than 100 plans"):
            at_depth(frames, icarus_lang.Interpreter(program, WORLD).decide)


def test_the_recursion_limit_is_put_back_after_each_pass():
    # Code outside the passes (tomllib on a deeply nested table) relies on the usual limit to fail fast.
    before = sys.getrecursionlimit()
    program, _ = load_and_run(SHAPES["not"](LIMIT))
    display.plan_tree(program)
    assert sys.getrecursionlimit() == before
