"""The checker's rules where its walk branches: inside *not* and sequence steps, plan calls with
outputs, the top plan, arities and kinds; each problem with its position and message."""

from __future__ import annotations

import pytest
from conftest import check_errors, make_world

import icarus_lang
from icarus_lang import IcarusCheckError, loads
from icarus_lang.world import ActionSpec, SensorSpec

VOCAB = make_world({}, ("go", "stop"), {"edge": [("a", "b")]}).vocabulary
VOCAB.sensors["speed"] = SensorSpec("speed", (0, 1), "number")
VOCAB.sensors["car"] = SensorSpec("car", (0,), "object")
VOCAB.sensors["clear"] = SensorSpec("clear", (0, 2), "boolean")
VOCAB.sensors["label"] = SensorSpec("label", (0,), "string")
VOCAB.actions["go"] = ActionSpec("go", (0, 1))
VOCAB.actions["stop"] = ActionSpec("stop", (0,))
VOCAB.actions["turn"] = ActionSpec("turn", (0, 2, 3))


def errors_of(source: str, top: str | None = None):
    return check_errors(source, VOCAB, top)


@pytest.mark.parametrize("source, line, column, message", [
    # unknown names and unbound variables wherever statements nest
    ("P () :means [ sequence [ og() go() ] ]", 1, 26, "unknown plan or function og"),
    ("P () :means [ sequence [ go() sequence [ stp() ] ] ]", 1, 42, "unknown plan or function stp"),
    ("P () :objective [ *not* (og()) ]", 1, 26, "unknown plan or function og"),
    ("P () :requires [ og(?x) ] :means [ go() ]", 1, 18, "unknown plan or function og"),
    ("P () :requires [ go(og()) ] :means [ go() ]", 1, 21, "unknown plan or function og"),
    ("P () :means [ sequence [ go(?x) ] ]", 1, 29, "variable ?x is used before it is bound"),
    ("P () :means [ sequence [ bind (?x, 1) go(?x) ] ]", 1, 42, "variable ?x is used before it is bound"),
    ("P () :means [ sequence [ ] ]", 1, 15, "a sequence needs at least one step"),
    ("P () :requires [ bind (?x, speed()) ] :means [ go(?x) Q(?x) ] Q (?x) :means [ go(?y) ]", 1, 82,
     "variable ?y is used before it is bound"),
    # kinds
    ("P () :requires [ label() ] :means [ go() ]", 1, 18, "a string is not a statement"),
    ("P () :requires [ label() < 1 ] :means [ go() ]", 1, 18, "'<' cannot compare a string"),
    ("P () :requires [ car() >= 1 ] :means [ go() ]", 1, 18, "'>=' cannot compare an object"),
    ("P () :requires [ 1 <= go() ] :means [ go() ]", 1, 23, "'<=' cannot compare an action"),
    ("P () :requires [ go() != 1 ] :means [ go() ]", 1, 18, "'!=' cannot compare an action"),
    ("P () :requires [ bind (?x, - label()) ] :means [ go() ]", 1, 30, "'-' needs numbers, not a string"),
    ("P () :requires [ bind (?x, 1 * clear()) ] :means [ go() ]", 1, 32, "'*' needs numbers, not a truth value"),
    ("P () :requires [ bind (?x, go() / 2) ] :means [ go() ]", 1, 28, "'/' needs numbers, not an action"),
    ("P () :requires [ bind (?x, Q()) ] :means [ go() ] Q () :means [ go() ]", 1, 28,
     "bind needs a value, and a plan's result is not one"),
    ("P () :means [ go(go()) ]", 1, 18, "an action cannot be passed as an argument"),
    ("P () :requires [ edge(go(), ?y) ] :means [ go() ]", 1, 23, "an action cannot be passed as an argument"),
    ("P () :means [ go((*not* true)) ]", 1, 19, "this statement cannot be used inside an expression"),
    ("P () :requires [ speed() > (bind (?x, 1)) ] :means [ go() ]", 1, 29,
     "this statement cannot be used inside an expression"),
    # arity of each kind of name
    ("P () :means [ stop(1) ]", 1, 15, "action stop takes 0 arguments, not 1"),
    ("P () :means [ turn(1) ]", 1, 15, "action turn takes 0, 2 or 3 arguments, not 1"),
    ("P () :requires [ speed(1, 2) > 0 ] :means [ go() ]", 1, 18, "sensor speed takes 0 or 1 arguments, not 2"),
    ("P () :requires [ clear(1) ] :means [ go() ]", 1, 18, "sensor clear takes 0 or 2 arguments, not 1"),
    ("P () :requires [ edge(?x) ] :means [ go() ]", 1, 18, "fact edge takes 2 arguments, not 1"),
    ("P () :requires [ max(1) > 0 ] :means [ go() ]", 1, 18, "builtin max takes"),
    ("P () :means [ Q() ] Q (?a, ?b) :means [ go() ]", 1, 15, "plan Q takes 2 arguments, not 0"),
    # names taken by the vocabulary
    ("P () :means [ go() ] go () :means [ stop() ]", 1, 22, "plan go has the name of an action"),
    ("P () :means [ go() ] edge () :means [ stop() ]", 1, 22, "plan edge has the name of a fact"),
    ("P () :means [ go() ] abs () :means [ stop() ]", 1, 22, "plan abs has the name of a built-in"),
    # a plan that reads its parameter cannot return a value through it
    ("P () :requires [ Q(?y) ] :means [ go(?y) ] Q (?o) :requires [ go(?o) ] :means [ go() ]", 1, 20,
     "variable ?y is used before it is bound"),
])
def test_check_errors(source, line, column, message):
    found = errors_of(source)
    assert any((l, c) == (line, column) and message in m for l, c, m in found), found


def test_an_undefined_top_plan_is_a_check_error():
    found = errors_of("P () :means [ go() ]", top="Main")
    assert found == [(1, 1, "top plan Main is not defined")]


def test_a_named_top_plan_is_checked_as_the_top():
    program = loads("P () :means [ go() ] Main () :means [ P() ]", VOCAB, top="Main")
    assert program.top == "Main"
    assert errors_of("P () :means [ go() ] Main (?x) :means [ P() ]", top="Main") == \
        [(1, 22, "the top plan Main cannot take parameters")]


def test_a_clean_program_has_no_errors_and_its_layout_places_every_variable():
    source = """P () :requires [ bind (?s, speed()) edge("a", ?b) Q(?s, ?r) ] :means [ go(?r) ]
    Q (?x, ?out) :objective [ bind (?out, ?x + 1) ]"""
    world = make_world({"speed": 30.0}, ("go",), {"edge": [("a", "b"), ("c", "d")]})
    program = loads(source, world.vocabulary)
    assert program.top == "P" and program.warnings == ()
    layout = program.layouts["P"]
    assert [layout.slot_names[s] for s in layout.frame_slots] == ["?s", "?b", "?r"]
    assert program.layouts["Q"].output_params == (1,) and layout.output_params == ()
    assert program.kind_of("Q") == "plan" and program.kind_of("edge") == "fact"
    assert program.kind_of("abs") == "builtin" and program.kind_of("speed") == "sensor"
    assert program.kind_of("go") == "action" and program.kind_of("nothing") is None
    # the layout is complete: the program compiles and runs
    decision = icarus_lang.Interpreter(program, world).decide()
    assert repr(decision.action) == "go(31.0)"
    assert decision.stack[0].bindings == {"?s": 30.0, "?b": "b", "?r": 31.0}


def test_problems_are_reported_once_in_order_with_hints():
    with pytest.raises(IcarusCheckError) as raised:
        loads("P () :requires [ bind (?x, ?y + ?y) speed() ] :means [ go(?x) ]", VOCAB, file="c.icarus")
    errors = raised.value.diagnostics
    assert [(d.span.column, d.message) for d in errors] == [
        (28, "variable ?y is used before it is bound"), (37, "a number is not a statement: a statement is True, "
                                                             "False or an action")]
    assert errors[0].hint == "bind it first, e.g. bind (?y, ...) in :requires"
    assert errors[1].hint == "compare it, e.g. ?x > 0"
    with pytest.raises(IcarusCheckError) as raised:
        loads("P () :requires [ label() ] :means [ go() ]", VOCAB)
    assert raised.value.diagnostics[0].hint == ""  # the hint to compare is for numbers


def test_an_unknown_name_far_from_any_known_gets_no_hint():
    with pytest.raises(IcarusCheckError) as raised:
        loads("P () :means [ zzzzqqq() ]", VOCAB)
    (error,) = raised.value.diagnostics
    assert error.hint == "" and (error.span.column, error.span.end_column) == (15, 22)


def test_the_arguments_of_an_unknown_call_are_still_checked():
    # One misspelt name must not hide the unbound variable passed to it.
    assert errors_of("P () :means [ og(?x) ]") == [(1, 15, "unknown plan or function og"),
                                                   (1, 18, "variable ?x is used before it is bound")]


def test_errors_are_listed_in_source_order_whichever_pass_found_them():
    # The duplicate definition on line 2 is found while declaring, before the walk finds line 1's unknown name.
    assert [line for line, _, _ in errors_of("P () :means [ og() ]\nP () :means [ go() ]")] == [1, 2]
