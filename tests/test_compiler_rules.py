"""The compiled program's rules where the fast paths branch: each rule through every closure that
implements it (a variable against a constant, an expression against a constant, two expressions;
plain and sequence-aware choice points; boolean sensors with and without arguments)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import make_world, run_cycles

import icarus_lang

ACTIONS = ("go", "stop", "left", "right")


def world_with(sensors: dict | None = None, facts: dict | None = None) -> icarus_lang.World:
    """make_world, plus boolean sensors of one argument: clear(l) is true for lane 1 only,
    maybe(l) is missing (None) for lane 0."""
    world = make_world(sensors, ACTIONS, facts)
    world.add_sensor("clear", lambda lane: lane == 1, arity=1, returns="boolean")
    world.add_sensor("maybe", lambda lane: None if lane == 0 else lane > 1, arity=1, returns="boolean")
    world.add_sensor("far", lambda a, b: a + b > 10, arity=2, returns="boolean")
    return world


RULES = [
    # a missing value makes a comparison False, never None: *not* turns it into True
    ("P () :means [ Q(m()) ] Q (?x) :requires [ *not* (?x < 3) ] :means [ go() ]", {"m": None}, "go()"),
    ("P () :means [ Q(m()) ] Q (?x) :requires [ ?x < 3 ] :means [ go() ]", {"m": None}, "False"),
    ("P () :means [ Q(m()) ] Q (?x) :requires [ *not* (?x + 1 < 3) ] :means [ go() ]", {"m": None}, "go()"),
    ("P () :means [ Q(m()) ] Q (?x) :requires [ *not* (3 > ?x) ] :means [ go() ]", {"m": None}, "go()"),
    ("P () :means [ Q(m()) ] Q (?x) :requires [ *not* (?x = ?x) ] :means [ go() ]", {"m": None}, "go()"),
    ("P () :requires [ *not* (m() = m()) ] :means [ go() ]", {"m": None}, "go()"),
    ("P () :requires [ *not* (2 < m()) ] :means [ go() ]", {"m": None}, "go()"),
    ("P () :means [ Q(m()) ] Q (?x) :requires [ bind (?b, ?x < 3) ] :means [ go(?b) ]", {"m": None}, "go(false)"),
    ("P () :requires [ bind (?b, m() < 3) ] :means [ go(?b) ]", {"m": None}, "go(false)"),
    ("P () :requires [ bind (?b, v() < 3) bind (?c, v() > v()) ] :means [ go(?b, ?c) ]", {"v": 2}, "go(true, false)"),
    # comparisons against a constant through every closure, both outcomes
    ("P () :requires [ bind (?x, v()) ] :means [ Q(?x) ] Q (?x) :requires [ ?x >= 2 ] :means [ go() ]",
     {"v": 2}, "go()"),
    ("P () :requires [ bind (?x, v()) ] :means [ Q(?x) ] Q (?x) :requires [ ?x > 2 ] :means [ go() ]",
     {"v": 2}, "False"),
    ("P () :requires [ v() + 0 <= 2 ] :means [ go() ]", {"v": 2}, "go()"),
    ("P () :requires [ v() + 0 < 2 ] :means [ go() ]", {"v": 2}, "False"),
    ("P () :requires [ v() < v() + 1 ] :means [ go() ]", {"v": 2}, "go()"),
    ("P () :requires [ v() > v() + 1 ] :means [ go() ]", {"v": 2}, "False"),
    # a boolean sensor with arguments, as a statement: True, False, and missing (False)
    ("P () :requires [ clear(1) ] :means [ go() ]", {}, "go()"),
    ("P () :requires [ clear(2) ] :means [ go() ]", {}, "False"),
    ("P () :requires [ *not* (clear(2)) ] :means [ go() ]", {}, "go()"),
    ("P () :requires [ bind (?l, 1) clear(?l) ] :means [ go(?l) ]", {}, "go(1)"),
    ("P () :requires [ bind (?l, 0) clear(?l) ] :means [ go(?l) ]", {}, "False"),
    ("P () :requires [ maybe(0) ] :means [ go() ]", {}, "False"),
    ("P () :requires [ *not* (maybe(0)) ] :means [ go() ]", {}, "go()"),
    ("P () :requires [ maybe(2) ] :means [ go() ]", {}, "go()"),
    ("P () :requires [ far(5, 6) *not* (far(5, 5)) ] :means [ go() ]", {}, "go()"),
    ("P () :requires [ b() ] :means [ go() ]", {"b": None}, "False"),
    # values as statements: an object is True, a missing value False
    ("P () :requires [ o() ] :means [ go() ]", {"o": lambda: ("a", "car")}, "go()"),
    ("P () :requires [ o() ] :means [ go() ]", {"o": lambda: None}, "False"),
    ("P () :objective [ false ] :requires [ true ] :means [ go() ]", {}, "go()"),
    # *not* passes an action through, and a plan's True or False swapped
    ("P () :requires [ *not* (Q()) ] :means [ go() ] Q () :means [ stop() ]", {}, "stop()"),
    ("P () :requires [ *not* (Q()) ] :means [ go() ] Q () :requires [ false ]", {}, "go()"),
    ("P () :requires [ *not* (Q()) ] :means [ go() ] Q () :objective [ true ]", {}, "False"),
    ("P () :requires [ *not* (sequence [ true ]) ] :means [ go() ]", {}, "False"),
    ("P () :requires [ *not* (sequence [ false ]) ] :means [ go() ]", {}, "go()"),
    ("P () :requires [ *not* (sequence [ stop() ]) ] :means [ go() ]", {}, "stop()"),
    # arithmetic: None spreads, each operator computes
    ("P () :requires [ bind (?x, - m()) ] :means [ go() ]", {"m": None}, "False"),
    ("P () :requires [ bind (?x, abs(m())) ] :means [ go() ]", {"m": None}, "False"),
    ("P () :requires [ bind (?x, 2 * m()) ] :means [ go() ]", {"m": None}, "False"),
    ("P () :means [ go(7 - 2, 7 / 2, 7 * 2) ]", {}, "go(5, 3.5, 14)"),
    ("P () :means [ go(7 + 2, 7 - 2 - 1) ]", {}, "go(9, 4)"),
    ("P () :means [ Q(1, 2, 3, 2 + 2) ] Q (?a, ?b, ?c, ?d) :means [ go(?a + 10 * ?b + 100 * ?c + 1000 * ?d) ]",
     {}, "go(4321)"),
    ("P () :means [ go(max(1, 2, 3 + 1, 0), min(5 - 1, 3 * 1, 8)) ]", {}, "go(4, 3)"),
    ("P () :means [ go(- v()) ]", {"v": 2.5}, "go(-2.5)"),
    # bind: an already bound variable unifies
    ("P () :requires [ bind (?x, v()) bind (?x, v() + 0) ] :means [ go(?x) ]", {"v": 4}, "go(4)"),
    # means: options that return True make the plan True when none acts
    ("P () :means [ Q() R() ] Q () :objective [ true ] R () :requires [ false ]", {}, "True"),
    ("P () :means [ Q() R() ] Q () :requires [ false ] R () :requires [ false ]", {}, "False"),
    # the same where a sequence in the program makes choice points track sequence positions
    ("P () :means [ Q() R() ] Q () :objective [ true ] R () :objective [ sequence [ false ] ]", {}, "True"),
    ("P () :means [ Q() R() ] Q () :requires [ false ] R () :objective [ sequence [ false ] ]", {}, "False"),
    ("P () :means commit [ Q() R() ] Q () :requires [ false ] R () :requires [ false ]", {}, "False"),
    ("P () :means commit [ Q() go() ] Q () :objective [ true ]", {}, "True"),
]


@pytest.mark.parametrize("source, sensors, expected", RULES, ids=[r[0][:70] for r in RULES])
def test_rule(source, sensors, expected):
    assert repr(run_cycles(source, world_with(sensors))[0]) == expected


class First:
    """A chooser that records the options offered and takes the first."""

    def __init__(self):
        self.offers = []

    def choose(self, point, frame, candidates):
        self.offers.append([(c.site.callee, c.args, repr(c.value)) for c in candidates])
        return candidates[0]

    def rank(self, point, frame, candidates):
        return candidates


@pytest.mark.parametrize("with_sequence", [False, True])
def test_an_option_that_fails_is_no_candidate_in_a_program_with_or_without_sequences(with_sequence):
    # A sequence anywhere in the program switches choice points to the sequence-aware investigation.
    extra = "S () :objective [ sequence [ go() stop() ] ]" if with_sequence else ""
    source = f"""P () :means [ A() B(2) C() D() ]
    A () :requires [ false ] :means [ go() ]
    B (?x) :means [ stop() ]
    C () :objective [ true ]
    D () :means [ left() ]
    {extra}"""
    chooser = First()
    world = world_with()
    program = icarus_lang.loads(source, world.vocabulary)
    decision = icarus_lang.Interpreter(program, world, chooser).decide()
    assert chooser.offers == [[("B", (2,), "stop()"), ("D", (), "left()")]]
    top = decision.stack[0]
    assert [c.site.callee for c in top.candidates] == ["B", "D"]
    assert top.choice.site.callee == "B" and repr(decision.action) == "stop()"


def test_one_applying_option_is_taken_without_asking_the_chooser():
    source = "P () :means [ A() B() ] A () :requires [ false ] :means [ go() ] B () :means [ stop() ]"
    chooser = First()
    world = world_with()
    decision = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, chooser).decide()
    assert chooser.offers == [] and repr(decision.action) == "stop()"
    assert decision.stack[0].choice.site.callee == "B"


def test_an_option_site_names_its_callees_parameters():
    source = "P () :means [ Q(1, 2) go(3, 4) sequence [ stop() ] ] Q (?a, ?b) :means [ left() ]"
    world = world_with()
    program = icarus_lang.loads(source, world.vocabulary)
    top = icarus_lang.Interpreter(program, world, First()).decide().stack[0]
    sites = [c.site for c in top.candidates]
    assert [(s.callee, s.kind, s.params) for s in sites] == [
        ("Q", "plan", ("?a", "?b")), ("go", "action", ("arg1", "arg2")), (None, "statement", ())]


def test_a_sensor_with_an_unhashable_argument_is_measured_without_caching():
    calls = []

    def size(value):
        calls.append(value)
        return float(len(value))

    world = icarus_lang.World()
    world.add_sensor("cars", lambda: [1, 2, 3], returns="object")
    world.add_sensor("size", size, arity=1)
    world.add_sensor("size2", lambda a, b: float(len(a) + len(b)), arity=2)
    world.add_action("go", arity=(0, 1, 2, 3))
    source = "P () :requires [ bind (?c, cars()) ] :means [ go(size(?c), size(cars()), size2(?c, ?c)) ]"
    assert repr(run_cycles(source, world)[0]) == "go(3.0, 3.0, 6.0)"
    assert calls == [[1, 2, 3], [1, 2, 3]]


@pytest.mark.parametrize("commit", ["", " commit"])
def test_an_output_argument_through_a_means_option_is_copied_back(commit):
    source = f"""P () :means{commit} [ Get(?v) go(0) ]
    Get (?out) :requires [ bind (?out, 7) ] :means [ go(?out) ]"""
    world = world_with()
    program = icarus_lang.loads(source, world.vocabulary)
    decision = icarus_lang.Interpreter(program, world, First()).decide()
    assert repr(decision.action) == "go(7)"
    top, get = decision.stack[0], decision.stack[1]
    assert get.params == {"?out": 7}
    assert 7 in top.env  # the caller's slot for ?v holds what Get bound


def test_an_output_through_a_recursive_option_is_copied_back():
    source = """P () :means [ Count(3, ?n) go(-1) ]
    Count (?k, ?out) :requires [ ?k <= 0 bind (?out, 100) ] :means [ go(?out) ]"""
    world = world_with()
    decision = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, First()).decide()
    assert repr(decision.action) == "go(-1)"  # Count(3, ...) fails: ?k > 0


def test_a_recursive_plan_call_counts_depth_and_still_returns_its_outputs():
    source = """P () :requires [ Down(3, ?r) ] :means [ go(?r) ]
    Down (?k, ?out) :objective [ ?k <= 0 bind (?out, 42) ] :requires [ Down(?k - 1, ?out) ] :means [ go(?out) ]"""
    world = world_with()
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world)
    assert repr(interpreter.decide().value) == "go(42)"
    assert interpreter.cycle_state.depth == 0  # every counted call gave its level back


def test_a_sensor_is_measured_once_per_cycle_per_argument():
    calls = []

    def speed(lane=None):
        calls.append(lane)
        return 10.0 if lane is None else float(lane)

    world = icarus_lang.World()
    world.add_sensor("speed", speed, arity=(0, 1))
    world.add_action("go", arity=(0, 1, 2))
    source = "P () :requires [ speed() > 1 speed() > 2 speed(3) > 1 speed(3) > 2 ] :means [ go(speed(), speed(3)) ]"
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world)
    assert repr(interpreter.decide().value) == "go(10.0, 3.0)"
    assert calls == [None, 3]
    interpreter.decide()
    assert calls == [None, 3, None, 3]  # a new cycle measures afresh


def test_sensor_values_of_numpy_types_become_python_values():
    world = icarus_lang.World()
    world.add_sensor("d", lambda: np.float64(2.5))
    world.add_sensor("n", lambda lane: np.int64(lane), arity=1)
    world.add_sensor("ok", lambda: np.bool_(True), returns="boolean")
    world.add_sensor("ok1", lambda lane: np.bool_(lane > 0), arity=1, returns="boolean")
    world.add_action("go", arity=(0, 1, 2))
    source = "P () :requires [ ok() ok1(1) *not* (ok1(0)) bind (?x, d()) bind (?y, n(2)) ] :means [ go(?x, ?y) ]"
    (value,) = run_cycles(source, world)
    assert repr(value) == "go(2.5, 2.0)" and type(value.args[0]) is float and type(value.args[1]) is float


@pytest.mark.parametrize("sensor, arity, source, message", [
    (lambda: "fast", 0, "P () :requires [ s() > 1 ] :means [ go() ]", "returned 'fast', expected a number"),
    (lambda lane: "fast", 1, "P () :requires [ s(1) > 1 ] :means [ go() ]", "returned 'fast', expected a number"),
    (lambda lane: 1 / 0, 1, "P () :requires [ s(1) > 1 ] :means [ go() ]", "sensor s raised ZeroDivisionError"),
    (lambda a, b: 1 / 0, 2, "P () :requires [ s(1, 2) > 1 ] :means [ go() ]", "sensor s raised ZeroDivisionError"),
])
def test_a_failing_or_mistyped_sensor_is_a_runtime_error(sensor, arity, source, message):
    world = icarus_lang.World()
    world.add_sensor("s", sensor, arity=arity)
    world.add_action("go")
    with pytest.raises(icarus_lang.IcarusRuntimeError, match=message):
        run_cycles(source, world)


@pytest.mark.parametrize("source, sensors, message", [
    ("P () :requires [ v() ] :means [ go() ]", {"v": lambda: 3}, "statement evaluated to 3"),
    ("P () :requires [ v() ] :means [ go() ]", {"v": lambda: "lane"}, "statement evaluated to 'lane'"),
    ("P () :requires [ bind (?x, v() + o()) ] :means [ go() ]", {"v": 3, "o": "x"}, "cannot compute 3 + 'x'"),
    ("P () :requires [ o() < 1 ] :means [ go() ]", {"o": "x"}, "cannot compare 'x' < 1"),
    ("P () :requires [ bind (?s, o()) ?s < 1 ] :means [ go() ]", {"o": "x"}, "cannot compare 'x' < 1"),
    ("P () :requires [ v() < o() ] :means [ go() ]", {"v": 1, "o": "x"}, "cannot compare 1 < 'x'"),
    ("P () :means [ go(floor(o())) ]", {"o": "x"}, "floor"),
])
def test_a_value_of_the_wrong_type_is_a_runtime_error(source, sensors, message):
    with pytest.raises(icarus_lang.IcarusRuntimeError, match=re.escape(message)):
        run_cycles(source, world_with(sensors))


def test_a_fact_of_the_wrong_length_is_a_runtime_error():
    world = make_world({}, ACTIONS)
    world.add_facts("pair", lambda: [("a", "b"), ("c", "d", "e")], arity=2)
    with pytest.raises(icarus_lang.IcarusRuntimeError, match=r"fact pair\('c', 'd', 'e'\) has 3 fields, expected 2"):
        run_cycles('P () :requires [ pair(?x, "z") ] :means [ go(?x) ]', world)


def test_backtracking_undoes_the_bindings_of_a_failed_try():
    world = make_world({"v": 2}, ACTIONS, {"edge": [("a", 1), ("b", 2), ("c", 3)]})
    # ?n from the first matches fails ?n = v(); the retry must not keep ?m bound from the failed try.
    source = "P () :requires [ edge(?x, ?n) bind (?m, ?n * 10) ?n = v() ] :means [ go(?x, ?m) ]"
    assert repr(run_cycles(source, world)[0]) == 'go("b", 20)'
    source = "P () :requires [ edge(?x, ?n) ?n > 5 ] :means [ go(?x) ]"
    assert run_cycles(source, world) == [False]
    source = 'P () :requires [ edge(?x, ?n) ] :means [ go(?x) ]'
    assert repr(run_cycles(source, world)[0]) == 'go("a")'
    # a requirement that acts stops the search with its action
    source = "P () :requires [ edge(?x, ?n) stop() ] :means [ go(?x) ]"
    assert repr(run_cycles(source, world)[0]) == "stop()"
