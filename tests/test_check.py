"""Load-time checks: every problem at once, each with its position; warnings; vocabularies."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import check_errors, make_world

import icarus_lang
from icarus_lang import ConfigError, IcarusCheckError, loads
from icarus_lang.freeway.vocabulary import freeway_vocabulary
from icarus_lang.world import load_vocabulary

ROOT = Path(__file__).resolve().parent.parent
VOCAB = make_world({"speed": 1.0, "car": None, "clear": True}, ("go", "stop")).vocabulary
VOCAB.sensors["speed"] = icarus_lang.world.SensorSpec("speed", (0, 1), "number")
VOCAB.sensors["car"] = icarus_lang.world.SensorSpec("car", (0,), "object")
VOCAB.sensors["clear"] = icarus_lang.world.SensorSpec("clear", (0,), "boolean")
VOCAB.actions["go"] = icarus_lang.world.ActionSpec("go", (0, 1))


def errors_of(source: str, vocabulary=VOCAB):
    return check_errors(source, vocabulary)


@pytest.mark.parametrize("source, line, column, message", [
    ("P () :means [ og() ]", 1, 15, "unknown plan or function og"),
    ("P () :means [ go(1, 2) ]", 1, 15, "action go takes 0 or 1 arguments, not 2"),
    ("P () :means [ Q(1) ] Q () :means [ go() ]", 1, 15, "plan Q takes 0 arguments, not 1"),
    ("P () :requires [ abs() > 0 ] :means [ go() ]", 1, 18, "builtin abs takes 1 argument, not 0"),
    ("P () :means [ go() ] P () :means [ stop() ]", 1, 22, "plan P is defined twice"),
    ("P () :means [ speed() ] speed () :means [ go() ]", 1, 25, "plan speed has the name of a sensor"),
    ("P () :means [ go(?x) ]", 1, 18, "variable ?x is used before it is bound"),
    ("P () :requires [ ?x > 1 bind (?x, 2) ] :means [ go() ]", 1, 18, "variable ?x is used before it is bound"),
    ("P () :objective [ bind (?x, 1) ] :means [ go(?x) ]", 1, 46, "variable ?x is used before it is bound"),
    ("P () :requires [ *not* (bind (?x, car())) ] :means [ go(?x) ]", 1, 57, "variable ?x is used before"),
    ("P () :means [ Q(?x) ] Q (?a) :means [ go(?a) ]", 1, 17, "variable ?x is used before it is bound"),
    ("P (?a, ?a) :means [ go() ]", 1, 8, "parameter ?a appears twice"),
    ("P (?a) :means [ go() ]", 1, 1, "the top plan P cannot take parameters"),
    ("P () :requires [ speed() ] :means [ go() ]", 1, 18, "a number is not a statement"),
    ("P () :requires [ car() + 1 > 0 ] :means [ go() ]", 1, 18, "'+' needs numbers, not an object"),
    ("P () :requires [ clear() > 1 ] :means [ go() ]", 1, 18, "'>' cannot compare a truth value"),
    ("P () :requires [ bind (?x, go()) ] :means [ go() ]", 1, 28, "bind needs a value"),
    ("P () :means [ go(Q()) ] Q () :means [ go() ]", 1, 18, "a plan's result cannot be passed as an argument"),
    ("P () :requires [ Q() > 1 ] :means [ go() ] Q () :means [ go() ]", 1, 18, "'>' cannot compare a plan's result"),
    ("", 1, 1, "the file defines no plan"),
])
def test_check_errors(source, line, column, message):
    found = errors_of(source)
    assert any((l, c) == (line, column) and message in m for l, c, m in found), found


def test_all_problems_are_reported_at_once_in_source_order():
    source = """Drive ()
  :objective [ *not* (Emergency-brak())
     Cruise(3) ]
Cruise () :requires [ ?x > 1 ] :means [ cruis() ]
"""
    found = errors_of(source)
    assert [(l, c) for l, c, _ in found] == [(2, 23), (3, 6), (4, 23), (4, 41)]


def test_unknown_name_suggests_a_close_one():
    with pytest.raises(IcarusCheckError) as raised:
        loads("P () :means [ spede() ]", VOCAB)
    assert raised.value.diagnostics[0].hint == "did you mean speed?"


def test_unknown_name_without_vocabulary_says_so():
    with pytest.raises(IcarusCheckError) as raised:
        loads("P () :means [ go() ]")
    assert raised.value.diagnostics[0].hint.startswith("checked without a world's names (--world none)")


def test_without_vocabulary_a_world_name_is_not_taken_for_a_plan_of_another_case():
    # cruise is the freeway's action; the plan Cruise only looks like it
    with pytest.raises(IcarusCheckError) as raised:
        loads("P () :means [ Cruise() ] Cruise () :means [ cruise() ]")
    (diagnostic,) = raised.value.diagnostics
    assert "did you mean" not in diagnostic.hint and "world's names" in diagnostic.hint
    with pytest.raises(IcarusCheckError) as raised:
        loads("P () :means [ Cruise() ] Cruise () :means [ cruse() ]", VOCAB)
    assert "did you mean" in raised.value.diagnostics[0].hint  # with a world: a close name is a likely typo
    with pytest.raises(IcarusCheckError) as raised:  # without one, a plan's typo still gets its suggestion
        loads("P () :means [ Cruse() ] Cruise () :means [ P() ]")
    assert raised.value.diagnostics[0].hint == "did you mean Cruise?"


def test_output_parameter_only_where_the_plan_binds_it_first():
    ok = "P () :requires [ Q(?y) ] :means [ go(?y) ] Q (?o) :objective [ bind (?o, 3) ]"
    assert loads(ok, VOCAB).top == "P"
    reads_first = "P () :requires [ Q(?y) ] :means [ go(?y) ] Q (?o) :objective [ ?o > 1 bind (?o, 3) ]"
    ((_, _, message),) = errors_of(reads_first)
    assert "used before it is bound" in message


def warnings_of(source: str):
    return [(d.span.line, d.message) for d in loads(source, VOCAB, file="w.icarus").warnings]


@pytest.mark.parametrize("source, message", [
    ("P () :objective [ go() stop() ]", "this statement is never reached"),
    ("P () :objective [ false go() ]", "this statement is never reached"),
    ("P () :means [ go() ] Q () :means [ stop() ]", "plan Q is never called from the top plan P"),
    ("P () :requires [ clear() ]", "the top plan P can never return an action"),
    ("P () :means [ Q() go() ] Q () :requires [ false ] :means [ stop() ]", "can never apply"),
    ("P () :means [ Q() go() ] Q () :objective [ clear() ]", "never returns an action"),
    ("P () :objective [ *not* (Q()) ] :means [ go() ] Q () :means [ stop() ]", "of P are never reached"),
])
def test_warnings(source, message):
    found = warnings_of(source)
    assert any(message in m for _, m in found), found


def test_drive_skill_is_clean_against_the_freeway_vocabulary():
    program = icarus_lang.load(ROOT / "plans" / "drive.icarus", freeway_vocabulary())
    assert program.warnings == ()
    assert program.top == "Drive"
    points = {name for name, plan in program.plans.items() if plan.means and len(plan.means.options) > 1}
    assert points == {"Avoid-trouble-ahead", "Get-to-target-speed", "Avoid-trouble-behind"}


def test_drive_skill_fails_against_a_world_without_its_sensors():
    vocabulary = make_world({"velocity": 1.0}, ("cruise",)).vocabulary
    with pytest.raises(IcarusCheckError) as raised:
        icarus_lang.load(ROOT / "plans" / "drive.icarus", vocabulary)
    names = {d.message.rsplit(" ", 1)[-1] for d in raised.value.diagnostics if "unknown" in d.message}
    assert {"time-to-impact", "car-ahead-center", "hard-brake", "change-left"} <= names


def test_vocabulary_from_toml(tmp_path):
    path = tmp_path / "v.toml"
    path.write_text('[sensors]\ntemp = { arity = 0 }\nnear = { arity = [0, 1], returns = "object" }\n'
                    '[actions]\nheat = {}\n[facts]\nedge = { arity = 2 }\n')
    vocabulary = load_vocabulary(path)
    assert vocabulary.sensors["near"].arities == (0, 1) and vocabulary.sensors["near"].returns == "object"
    assert set(vocabulary.actions) == {"heat"} and vocabulary.facts["edge"].arity == 2
    assert loads("P () :requires [ temp() > 1 edge(?a, ?b) ] :means [ heat() ]", vocabulary).top == "P"


def test_icarus_check_reports_a_bad_vocabulary_file_without_a_traceback(tmp_path):
    from click.testing import CliRunner

    from icarus_lang import cli

    (tmp_path / "v.toml").write_text("[sensors]\nx = { arity = " + "[" * 5000 + " }\n")
    (tmp_path / "p.icarus").write_text("P () :means [ x() ]\n")
    result = CliRunner().invoke(cli.main, ["check", str(tmp_path / "p.icarus"), "--vocabulary", str(tmp_path / "v.toml")])
    assert result.exit_code != 0 and "Traceback" not in result.output and result.exception.__class__ is SystemExit
    assert "v.toml" in result.output and "nested too deeply" in result.output


@pytest.mark.parametrize("text, key, expected", [
    ("[sensor]\nx = {}", "sensor", "unknown table"),
    ("[sensors]\nx = 3", "sensors.x", "expected a table"),
    ("[sensors]\nx = { arity = -1 }", "sensors.x.arity", "non-negative integer"),
    ("[sensors]\nx = { returns = \"float\" }", "sensors.x.returns", "expected one of number"),
    ("[actions]\nx = { colour = 1 }", "actions.x.colour", "unknown field"),
    ("[sensors]\nx = {}\n[actions]\nx = {}", "actions.x", "declared twice"),
    ("[sensors\n", "", "not valid TOML"),
    ("[sensors]\nx = { arity = " + "9" * 4301 + " }", "", "not valid TOML: Exceeds the limit"),
    ("[sensors]\nx = { doc = " + "[" * 5000 + "]" * 5000 + " }", "", "nested too deeply"),
    (b"[sensors]\nx = { doc = \"\xff\" }", "", "not a text file (not UTF-8)"),
    (None, "", "cannot be read: No such file"),
])
def test_vocabulary_errors_name_file_key_and_expectation(tmp_path, text, key, expected):
    path = tmp_path / "bad.toml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    elif text is not None:
        path.write_text(text)
    with pytest.raises(ConfigError) as raised:
        load_vocabulary(path)
    assert raised.value.file == str(path) and raised.value.key == key and expected in raised.value.expected


@pytest.mark.parametrize("name", ["True", "FALSE"])
def test_a_truth_value_written_as_a_call_gets_the_keyword_as_hint(name):
    with pytest.raises(IcarusCheckError) as raised:
        loads(f"P () :requires [ {name}() ] :means [ go() ]", VOCAB)
    assert raised.value.diagnostics[0].hint == f"the truth values are written in lower case: {name.lower()}, not {name}()"
