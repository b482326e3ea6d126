"""The three-valued rules, row by row, and the calling stack the learner consumes."""

from __future__ import annotations

import math
import sys
import time

import pytest
from conftest import make_world, run_cycles

import icarus_lang

ACTIONS = ("go", "stop", "left", "right")
T, F = True, False

# (source, sensor values, expected top-plan value as repr) -- one rule per row.
RULES = [
    # field defaults: objective False, requires True, means False
    ("P ()", {}, "False"),
    ("P () :means [ go() ]", {}, "go()"),
    ("P () :requires [ true ]", {}, "False"),
    ("P () :objective [ true ]", {}, "True"),
    ("P () :objective [ ]", {}, "True"),
    # objective: Action returns at once, False goes on, all True is True
    ("P () :objective [ go() stop() ]", {}, "go()"),
    ("P () :objective [ true go() ]", {}, "go()"),
    ("P () :objective [ false go() ] :means [ stop() ]", {}, "stop()"),
    ("P () :objective [ true true ] :means [ stop() ]", {}, "True"),
    # requires: a conjunction; False stops the plan; an Action is returned
    ("P () :requires [ true false ] :means [ go() ]", {}, "False"),
    ("P () :requires [ true true ] :means [ go() ]", {}, "go()"),
    ("P () :requires [ stop() ] :means [ go() ]", {}, "stop()"),
    # *not*: swaps True and False, passes an action through
    ("P () :objective [ *not* false go() ]", {}, "go()"),
    ("P () :objective [ *not* true ] :means [ stop() ]", {}, "stop()"),
    ("P () :objective [ *not* (Q()) ] Q () :means [ go() ]", {}, "go()"),
    ("P () :objective [ *not* *not* true ]", {}, "True"),
    # means: False options do not apply; True when only True options
    ("P () :means [ Q() go() ] Q () :requires [ false ] :means [ stop() ]", {}, "go()"),
    ("P () :means [ Q() R() ] Q () :objective [ true ] R () :requires [ false ] :means [ go() ]", {}, "True"),
    ("P () :means [ Q() ] Q () :requires [ false ] :means [ go() ]", {}, "False"),
    # missing values
    ("P () :requires [ bind (?x, m()) ] :means [ go() ]", {"m": None}, "False"),
    ("P () :requires [ m() > 0 ] :means [ go() ]", {"m": None}, "False"),
    ("P () :requires [ *not* (m() > 0) ] :means [ go() ]", {"m": None}, "go()"),
    ("P () :requires [ bind (?x, m() + 1) ] :means [ go() ]", {"m": None}, "False"),
    ("P () :requires [ o() ] :means [ go() ]", {"o": None}, "False"),
    ("P () :requires [ o() ] :means [ go() ]", {"o": object()}, "go()"),
    ("P () :requires [ b() ] :means [ go() ]", {"b": False}, "False"),
    ("P () :requires [ b() ] :means [ go() ]", {"b": True}, "go()"),
    # a sensor given a missing value is missing without being asked (here it would fail on None)
    ("P () :requires [ bind (?s, add1(o())) ] :means [ go(?s) ]", {"o": None, "add1": lambda x: x + 1}, "False"),
    ("P () :requires [ bind (?s, add1(o())) ] :means [ go(?s) ]", {"o": 2, "add1": lambda x: x + 1}, "go(3)"),
    # or-else: the one built-in that takes a missing value
    ("P () :requires [ bind (?x, or-else(m(), 7)) ] :means [ go(?x) ]", {"m": None}, "go(7)"),
    ("P () :requires [ bind (?x, or-else(m(), 7)) ] :means [ go(?x) ]", {"m": 3}, "go(3)"),
    ("P () :requires [ bind (?x, or-else(m(), m())) ] :means [ go(?x) ]", {"m": None}, "False"),
    ("P () :means [ go(min(1000, or-else(add1(o()), 1000))) ]", {"o": None, "add1": lambda x: x + 1}, "go(1000)"),
    # bind: binds, or unifies when already bound
    ("P () :requires [ bind (?x, 3) bind (?x, 3) ] :means [ go(?x) ]", {}, "go(3)"),
    ("P () :requires [ bind (?x, 3) bind (?x, 4) ] :means [ go(?x) ]", {}, "False"),
    # arithmetic and comparison
    ("P () :means [ go(1 + 2 * 3 - 4 / 2) ]", {}, "go(5.0)"),
    ("P () :means [ go(-2 * -3) ]", {}, "go(6)"),
    ("P () :means [ go((1 + 2) * 3) ]", {}, "go(9)"),
    ("P () :means [ go(10 - 2 - 3) ]", {}, "go(5)"),
    ("P () :means [ go(12 / 2 / 3) ]", {}, "go(2.0)"),
    ("P () :requires [ 3 = 3  3 == 3  3 != 4  2 <= 2  2 >= 2  1 < 2  2 > 1 ] :means [ go() ]", {}, "go()"),
    ("P () :means [ go(abs(-3), min(4, 2), max(1, 5, 2)) ]", {}, "go(3, 2, 5)"),
    ("P () :means [ go(sign(-7), floor(2.5), ceil(2.5)) ]", {}, "go(-1, 2, 3)"),
    ("P () :requires [ \"a\" = \"a\" ] :means [ go(\"a\") ]", {}, 'go("a")'),
    # hyphens: a-b is a name, a - b a subtraction
    ("P () :means [ go(a-b() - c()) ]", {"a-b": 10, "c": 4}, "go(6)"),
    ("P () :requires [ bind (?x-y, 5) ] :means [ go(?x-y - 1) ]", {}, "go(4)"),
    ("P () :requires [ bind (?x, 5) ] :means [ go(?x-1) ]", {}, "go(4)"),
]


@pytest.mark.parametrize("source, sensors, expected", RULES, ids=[r[0][:60] for r in RULES])
def test_rule(source, sensors, expected):
    world = make_world(sensors, ACTIONS)
    assert repr(run_cycles(source, world)[0]) == expected


DRIVE_LIKE = """
Drive ()
  :objective [ *not* (Ahead()) cruise() ]
Ahead ()
  :requires [ bind (?d, distance()) ?d < 100 ]
  :means [ slow (?d) move-left() ]
slow (?d) :requires [ bind (?s, speed()) ] :means [ Brake() ]
Brake () :means [ stop() ]
move-left () :requires [ clear() ] :means [ left() ]
"""


def stack_world(**overrides):
    values = {"distance": 40.0, "speed": 55.0, "clear": True, **overrides}
    return make_world(values, ("cruise", "stop", "left"))


def test_calling_stack_frames_choice_and_candidates():
    world = stack_world()
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(DRIVE_LIKE, world.vocabulary), world)
    decision = interpreter.decide()
    stack = decision.stack
    assert [f.name for f in stack] == ["Drive", "Ahead", "slow", "Brake", "stop"]
    drive, ahead, slow, brake, action = stack
    assert action is decision.action and action.parent is brake
    assert ahead.bindings == {"?d": 40.0}
    assert [c.site.callee for c in ahead.candidates] == ["slow", "move-left"]
    assert ahead.choice.site.callee == "slow" and ahead.choice.args == (40.0,)
    assert ahead.choice.frame is slow
    assert slow.params == {"?d": 40.0} and slow.bindings == {"?d": 40.0, "?s": 55.0}
    # context: bindings inherited from every caller, passed down implicitly
    assert brake.context == {"Ahead.?d": 40.0, "slow.?d": 40.0, "slow.?s": 55.0}
    assert action.context == {"Ahead.?d": 40.0, "slow.?d": 40.0, "slow.?s": 55.0}
    # the rejected candidate was investigated: its action and frame are there
    rejected = ahead.candidates[1]
    assert repr(rejected.value) == "left()" and rejected.frame.name == "move-left"


def test_candidates_are_only_the_options_that_apply():
    world = stack_world(clear=False)
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(DRIVE_LIKE, world.vocabulary), world)
    ahead = interpreter.decide().stack[1]
    assert [c.site.callee for c in ahead.candidates] == ["slow"]


class Recorder:
    """A chooser that records what it was offered and picks by a rule."""

    def __init__(self, pick="last"):
        self.pick, self.offers, self.ranked = pick, [], []

    def choose(self, point, frame, candidates):
        self.offers.append((point.plan, frame.name, [(c.site.key, c.args) for c in candidates]))
        return candidates[-1] if self.pick == "last" else candidates[0]

    def rank(self, point, frame, candidates):
        self.ranked.append([(c.site.callee, c.args, c.value) for c in candidates])
        return list(reversed(candidates))


def test_chooser_receives_frame_and_options_with_parameters():
    world = stack_world()
    chooser = Recorder("last")
    program = icarus_lang.loads(DRIVE_LIKE, world.vocabulary)
    decision = icarus_lang.Interpreter(program, world, chooser).decide()
    assert repr(decision.action) == "left()"
    assert chooser.offers == [("Ahead", "Ahead", [("Ahead/0:slow", (40.0,)), ("Ahead/1:move-left", ())])]
    assert [f.name for f in decision.stack] == ["Drive", "Ahead", "move-left", "left"]


def test_commit_ranks_before_investigating_and_falls_back():
    source = """
    P () :requires [ bind (?a, 1) ] :means commit [ A(?a) B(2) C() ]
    A (?x) :means [ go(?x) ]
    B (?x) :means [ stop() ]
    C () :requires [ false ] :means [ left() ]
    """
    world = make_world({}, ACTIONS)
    chooser = Recorder()
    decision = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world, chooser).decide()
    # ranked C, B, A; C does not apply, so B is taken and A is never investigated
    assert chooser.ranked == [[("A", (1,), None), ("B", (2,), None), ("C", (), None)]]
    assert repr(decision.action) == "stop()"
    frame = decision.stack[0]
    assert [c.site.callee for c in frame.candidates] == ["C", "B"]
    assert frame.choice.site.callee == "B"


def test_investigate_evaluates_every_option_commit_does_not():
    counts = {"n": 0}

    def counted():
        counts["n"] += 1
        return 5

    source = "P () :means{} [ A() B() ] A () :means [ go() ] B () :requires [ bind (?x, c()) ] :means [ stop() ]"
    world = make_world({"c": counted}, ACTIONS)
    run_cycles(source.format(""), world)
    assert counts["n"] == 1
    counts["n"] = 0
    run_cycles(source.format(" commit"), world)
    assert counts["n"] == 0


def test_sequence_progress_is_not_advanced_by_a_rejected_option():
    source = """
    P () :means [ A() B() ]
    A () :means [ go() ]
    B () :objective [ sequence [ left() right() ] ]
    """
    world = make_world({}, ACTIONS)
    first = Recorder("first")
    assert [repr(v) for v in run_cycles(source, world, 3, first)] == ["go()", "go()", "go()"]
    # B chosen every cycle: its steps, then True on the cycle after the last (A acts)
    last = Recorder("last")
    assert [repr(v) for v in run_cycles(source, world, 4, last)] == ["left()", "right()", "go()", "left()"]

    class Alternate(Recorder):
        def choose(self, point, frame, candidates):
            self.n = getattr(self, "n", 0) + 1
            return candidates[self.n % 2]

    # B chosen on cycles 1 and 3 only: cycle 2's investigation must not move it on,
    # and not being chosen on cycle 2 restarts it.
    assert [repr(v) for v in run_cycles(source, world, 3, Alternate())] == ["left()", "go()", "left()"]


def test_sequence_steps_hold_until_true_and_reset_on_false():
    state = {"done": False}
    world = make_world({"done": lambda: state["done"]}, ACTIONS)
    source = "P () :objective [ sequence [ Wait() go() ] stop() ] Wait () :objective [ done() ] :means [ left() ]"
    program = icarus_lang.loads(source, world.vocabulary)
    interpreter = icarus_lang.Interpreter(program, world)
    results = []
    for done in (False, False, True, True, True):
        state["done"] = done
        results.append(repr(interpreter.decide().value))
    assert results == ["left()", "left()", "go()", "stop()", "go()"]


def test_fact_patterns_unify_and_backtrack():
    world = make_world({}, ACTIONS, {"edge": [("a", "b"), ("a", "c"), ("c", "d")]})
    assert repr(run_cycles('P () :requires [ edge("a", ?x) edge(?x, ?y) ] :means [ go(?x, ?y) ]', world)[0]) \
        == 'go("c", "d")'
    assert run_cycles('P () :requires [ edge("d", ?x) ] :means [ go(?x) ]', world) == [False]
    assert run_cycles('P () :objective [ edge("a", "c") ]', world) == [True]
    # a retry must not see bindings that a failed later requirement made
    source = 'P () :requires [ edge("a", ?x) bind (?z, 1) edge(?x, "d") ] :means [ go(?x, ?z) ]'
    assert repr(run_cycles(source, world)[0]) == 'go("c", 1)'


def test_output_parameters_return_values():
    world = make_world({"v": 7}, ACTIONS)
    source = "P () :requires [ twice(?y) ] :means [ go(?y) ] twice (?out) :objective [ bind (?out, 2 * v()) ]"
    assert repr(run_cycles(source, world)[0]) == "go(14)"
    # a bound argument to the same plan unifies instead
    source = "P () :requires [ twice(14) ] :means [ go() ] twice (?out) :objective [ bind (?out, 2 * v()) ]"
    assert repr(run_cycles(source, world)[0]) == "go()"
    source = "P () :requires [ twice(13) ] :means [ go() ] twice (?out) :objective [ bind (?out, 2 * v()) ]"
    assert run_cycles(source, world) == [False]


def test_output_parameter_left_unbound_is_a_runtime_error():
    world = make_world({"v": 7, "skip": True}, ACTIONS)
    source = """P () :requires [ get(?y) ] :means [ go(?y) ]
    get (?out) :objective [ skip() ] :requires [ bind (?out, v()) ]"""
    with pytest.raises(icarus_lang.IcarusRuntimeError, match="was not bound"):
        run_cycles(source, world)


@pytest.mark.parametrize("source, sensors, message", [
    ("P () :requires [ bind (?x, 1 / z()) ] :means [ go() ]", {"z": 0}, "division by zero"),
    ("P () :requires [ s() > 1 ] :means [ go() ]", {"s": lambda: 1 / 0}, "sensor s raised ZeroDivisionError"),
    ("P () :requires [ sqrt(z() - 1) > 0 ] :means [ go() ]", {"z": 0}, "sqrt"),
    ("P () :objective [ R(1) ] R (?n) :objective [ R(?n + 1) ]", {}, "recursion deeper than 100"),
    ("P () :requires [ bind (?x, 1e308 * 10) ] :means [ go() ]", {}, "arithmetic overflow: 1e+308 * 10 is beyond"),
    ("P () :requires [ bind (?x, z() + z()) ] :means [ go() ]", {"z": -1e308}, "overflow: -1e+308 + -1e+308"),
    ("P () :requires [ bind (?x, z() * z()) ] :means [ go() ]", {"z": 10**300}, "overflow: 1e+300 * 1e+300"),
    ("P () :requires [ z() + 1.5 > 0 ] :means [ go() ]", {"z": 10**400}, "an integer of about 400 digits + 1.5"),
])
def test_runtime_errors_name_plan_position_and_stack(source, sensors, message):
    world = make_world(sensors, ACTIONS)
    with pytest.raises(icarus_lang.IcarusRuntimeError) as raised:
        run_cycles(source, world)
    error = raised.value
    assert message in str(error)
    assert error.span is not None and error.span.line == 1
    assert error.stack and error.stack[0][0] == "P"
    assert error.plan == error.stack[-1][0]


def test_sensor_returning_wrong_type_is_a_runtime_error():
    world = icarus_lang.World()
    world.add_sensor("speed", lambda: "fast")
    world.add_action("go")
    with pytest.raises(icarus_lang.IcarusRuntimeError, match="returned 'fast', expected a number"):
        run_cycles("P () :requires [ speed() > 1 ] :means [ go() ]", world)


def test_each_cycle_starts_afresh():
    state = {"d": 40.0}
    world = make_world({"distance": lambda: state["d"], "speed": 50.0, "clear": False}, ("cruise", "stop", "left"))
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(DRIVE_LIKE, world.vocabulary), world)
    assert repr(interpreter.decide().action) == "stop()"
    state["d"] = 400.0
    assert repr(interpreter.decide().action) == "cruise()"
    state["d"] = 40.0
    assert repr(interpreter.decide().action) == "stop()"


def test_negating_a_non_number_is_a_runtime_error():
    world = make_world({"label": "left"}, ACTIONS)
    with pytest.raises(icarus_lang.IcarusRuntimeError, match="cannot negate 'left'"):
        run_cycles("P () :requires [ - label() < 0 ] :means [ go() ]", world)


def test_an_output_parameter_can_be_handed_on_to_a_plan_that_binds_it():
    world = make_world({}, ACTIONS)
    source = """Drive () :requires [ Mid(?g) ] :means [ go(?g) ]
    Mid (?o) :objective [ Leaf(?o) ]
    Leaf (?x) :objective [ bind (?x, 5) ]"""
    assert repr(run_cycles(source, world)[0]) == "go(5)"


def test_an_output_parameter_bound_by_a_failed_objective_is_unbound_in_requires():
    world = make_world({"speed": 50.0}, ACTIONS)
    source = """P () :requires [ Q(?o) ] :means [ go(?o) ]
    Q (?o) :objective [ bind (?o, 1) speed() > 100 ] :requires [ bind (?o, 2) ] :means [ stop() ]"""
    # Q's objective binds ?o, then fails: its requires binds ?o afresh (scopes, docs/language.md).
    assert repr(run_cycles(source, world)[0]) == "stop()"
    program = icarus_lang.loads(source, world.vocabulary)
    interpreter = icarus_lang.Interpreter(program, world)
    q = interpreter.decide().stack[1]
    assert q.params == {"?o": 2}


def test_a_variable_twice_in_a_fact_pattern_matches_equal_fields():
    world = make_world({}, ACTIONS, {"road": [("a", "b"), ("c", "c")]})
    assert repr(run_cycles('P () :requires [ road(?x, ?x) ] :means [ go(?x) ]', world)[0]) == 'go("c")'


def test_arithmetic_up_to_the_largest_float_is_exact_and_an_infinite_sensor_value_passes_through():
    big = int(sys.float_info.max)
    world = make_world({"z": big, "inf": math.inf, "nan": math.nan}, ACTIONS)
    source = "P () :requires [ bind (?x, z() - 1 + 1) bind (?y, inf() - 1) bind (?n, nan() * 2) ] :means [ go(?x, ?y, ?n) ]"
    (action,) = run_cycles(source, world)
    assert action.args[:2] == (big, math.inf) and math.isnan(action.args[2])


def test_repeated_squaring_stops_at_the_float_range_instead_of_growing_without_bound():
    # Python's integers have no limit: this plan once multiplied numbers of 2^k digits until memory ran out.
    source = "P () :means [ Sq(999999999999999) ]\nSq (?x) :requires [ bind (?y, ?x * ?x) ] :means [ Sq(?y) ]"
    started = time.process_time()
    with pytest.raises(icarus_lang.IcarusRuntimeError, match="arithmetic overflow") as raised:
        run_cycles(source, make_world({}, ACTIONS))
    assert time.process_time() - started < 1
    # 15 digits squared five times is about 480 digits: the fifth product is the first past 1.8e308.
    assert len(raised.value.stack) == 1 + 5
