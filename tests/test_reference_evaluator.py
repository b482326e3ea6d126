"""The reference evaluator (icarus_lang/reference.py) against hand-derived results, and the compiled closures against it.

The reference is checked on its own against the golden programs, the
examples of docs/language.md and the rule table of test_semantics.py; then
the compiled interpreter must give the same outcome, calling stack, choices
and errors as the reference, cycle after cycle, on generated programs and
sensor values (hypothesis) and on plans/drive.icarus in the freeway.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import make_world
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_docs import EXAMPLES, _header, _result, _world
from test_golden import CASES, _name, load_case
from test_semantics import ACTIONS, RULES

import icarus_lang
from icarus_lang.choice import OptionSite
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.world import FreewayWorld
from icarus_lang.reference import Reference
from icarus_lang.runtime import Outcome

DRIVE = Path(__file__).resolve().parent.parent / "plans" / "drive.icarus"

# -- the reference alone, against results worked out by hand -----------------


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_reference_on_golden_programs(path):
    spec, world, interpreter = load_case(path)
    reference = Reference(interpreter.program, world)
    for number, cycle in enumerate(spec["cycles"], 1):
        world.scene = cycle["sensors"]
        decision = reference.decide()
        assert repr(decision.value) == cycle["expect"], number
        assert [_name(e) for e in decision.stack] == cycle["stack"], number
        if "candidates" in cycle:
            chooser = next(f for f in decision.stack if isinstance(f, icarus_lang.Frame) and f.candidates)
            assert [c.site.callee for c in chooser.candidates] == cycle["candidates"], number


RUNNABLE = [e for e in EXAMPLES if _header(e, "expect")]


@pytest.mark.parametrize("source", RUNNABLE, ids=[f"example{i + 1}" for i in range(len(RUNNABLE))])
def test_reference_on_the_language_documents_examples(source):
    world = _world(source)
    reference = Reference(icarus_lang.loads(source, world.vocabulary), world)
    expected = _header(source, "expect").split()
    assert [_result(reference.decide().value) for _ in expected] == expected


@pytest.mark.parametrize("source, sensors, expected", RULES, ids=[r[0][:60] for r in RULES])
def test_reference_on_the_rule_table(source, sensors, expected):
    world = make_world(sensors, ACTIONS)
    assert repr(Reference(icarus_lang.loads(source, world.vocabulary), world).decide().value) == expected


# -- the compiled closures against the reference ------------------------------


class Rotating:
    """A chooser whose picks depend only on how often it was asked, so both evaluators get the same."""

    def __init__(self):
        self.asked = 0

    def choose(self, point, frame, candidates):
        self.asked += 1
        return candidates[self.asked % len(candidates)]

    def rank(self, point, frame, candidates):
        self.asked += 1
        turn = self.asked % len(candidates)
        return [*candidates[turn:], *candidates[:turn]]


def _site(site) -> tuple:
    if isinstance(site, OptionSite):
        return site.key, site.kind, site.params
    return "call", site.callee, site.span.line, site.span.column


def _frame(frame) -> tuple:
    if isinstance(frame, icarus_lang.Action):
        return repr(frame), _site(frame.site)
    if frame is None:
        return ()
    choice = frame.choice.site.key if frame.choice else None
    candidates = [(c.site.key, repr(c.args), repr(c.value), _frame(c.frame) if c.frame is not frame else ())
                  for c in frame.candidates]
    site = _site(frame.site) if frame.site else None
    return frame.name, repr(frame.args), repr(sorted(frame.bindings.items())), site, choice, candidates


def outcome(evaluator) -> tuple:
    """Everything a cycle shows: its value and calling stack, frame by frame, and the action; or its error."""
    try:
        decision = evaluator.decide()
    except icarus_lang.IcarusRuntimeError as error:
        return ("error", str(error), repr(error.stack)), None
    stack = [_frame(f) for f in decision.stack]
    context = repr(sorted(decision.stack[-1].context.items())) if decision.stack else ""
    return (repr(decision.value), stack, context), decision.action


class Thing:
    """An object a sensor returns (a car); its speed is read by a sensor with an argument."""

    def __init__(self, speed):
        self.speed = speed

    def __repr__(self):
        return f"Thing({self.speed})"


NUMBERS = st.sampled_from([None, 0, 1, 2, -1, 3, 0.5, -1.5, 2.25, 10.0])
SCENE = st.fixed_dictionaries({
    "n0": NUMBERS, "n1": NUMBERS, "flag": st.sampled_from([True, False, None]),
    "car": st.one_of(st.none(), st.builds(Thing, NUMBERS)),
    "road": st.lists(st.tuples(st.sampled_from("abc"), st.sampled_from("abc")), max_size=4),
})


def generated_world():
    world, scene = icarus_lang.World(), {}
    for name in ("n0", "n1"):
        world.add_sensor(name, lambda name=name: scene[name], returns="number")
    world.add_sensor("flag", lambda: scene["flag"], returns="boolean")
    world.add_sensor("car", lambda: scene["car"], returns="object")
    world.add_sensor("speed", lambda thing: thing.speed, arity=1, returns="number")
    world.add_facts("road", lambda: scene["road"], arity=2)
    world.add_action("go", arity=(0, 1, 2))
    world.add_action("stop")
    return world, scene


# The forms each field draws from, repeats weighting them: objectives like Drive's, requirements that bind
# and test, options that call plans and actions, so that most programs reach their choice points.
ANYWHERE = ("compare", "bind", "flag", "car", "truth", "action", "fact", "not", "sequence", "plan", "plan")
OBJECTIVE = ("not", "not", "plan", "plan", "compare", "action", "sequence", "flag")
REQUIRES = ("bind", "bind", "compare", "compare", "flag", "car", "fact", "not", "plan")
OPTIONS = ("plan", "plan", "plan", "action", "action", "sequence", "compare", "flag")
NEGATED = ("plan", "plan", "compare", "flag", "sequence", "bind")
STEPS = ("action", "action", "plan", "compare", "flag", "bind")


class Source:
    """Draws a well-formed plan file: variables bound before use, plans calling only later plans."""

    def __init__(self, draw, plans: int):
        self.draw, self.plans, self.fresh = draw, plans, 0
        self.arity = [0] + [draw(st.integers(0, 2)) for _ in range(plans - 1)]

    def pick(self, *choices):
        return self.draw(st.sampled_from(choices))

    def program(self) -> str:
        return "\n".join(self.plan(i) for i in range(self.plans))

    def plan(self, index: int) -> str:
        params = [f"?p{k}" for k in range(self.arity[index])]
        text = f"P{index} ({', '.join(params)})"
        objective, requires = self.draw(st.integers(-2, 3)), self.draw(st.integers(-1, 3))
        if objective >= 0:
            text += f" :objective [ {self.clauses(index, objective, dict.fromkeys(params, 'number'), OBJECTIVE)} ]"
        scope = dict.fromkeys(params, "number")
        if requires >= 0:
            text += f" :requires [ {self.clauses(index, requires, scope, REQUIRES)} ]"
        options = self.draw(st.integers(-1, 4))
        if options >= 0:
            means = " ".join(self.statement(index, dict(scope), 2, OPTIONS) for _ in range(options))
            text += f" :means {self.pick('', '', 'commit')} [ {means} ]"
        return text

    def clauses(self, index: int, count: int, scope: dict, forms) -> str:
        return " ".join(self.statement(index, scope, 2, forms) for _ in range(count))

    def statement(self, index: int, scope: dict, depth: int, forms=None) -> str:
        forms = [f for f in forms or ANYWHERE if (depth > 0 or f not in ("not", "sequence"))
                 and (index + 1 < self.plans or f != "plan")] or ["action"]
        form = self.pick(*forms)
        if form == "compare":
            # No outer parentheses: a statement that opened with one could read as the call of the one before.
            left, right = self.expr(scope, 1, outer=False), self.expr(scope, 1, outer=False)
            return f"{left} {self.pick('<', '<=', '>', '>=', '=', '!=')} {right}"
        if form == "bind":
            old = [v for v, kind in scope.items() if kind == "number"]
            if old and self.draw(st.booleans()):
                return f"bind ({self.pick(*old)}, {self.expr(scope, 1)})"  # unifies
            name = self.new_var()
            if self.draw(st.booleans()):
                scope[name] = "object"
                return f"bind ({name}, car())"
            value = self.expr(scope, 1)
            scope[name] = "number"
            return f"bind ({name}, {value})"
        if form in ("flag", "car"):
            return f"{form}()"
        if form == "truth":
            return self.pick("true", "false")
        if form == "action":
            return self.pick("stop()", "go()", f"go({self.expr(scope, 1)})",
                             f"go({self.expr(scope, 0)}, {self.expr(scope, 0)})")
        if form == "fact":
            first = self.pick('"a"', '"b"', self.new_var())
            second = self.new_var() if self.draw(st.booleans()) else first if first.startswith("?") else '"c"'
            for name in {first, second}:
                if name.startswith("?"):
                    scope[name] = "string"
            return f"road({first}, {second})"
        if form == "not":
            return f"*not* ({self.statement(index, dict(scope), depth - 1, NEGATED)})"
        if form == "sequence":
            steps = [self.statement(index, dict(scope), depth - 1, STEPS) for _ in range(self.draw(st.integers(1, 3)))]
            return f"sequence [ {' '.join(steps)} ]"
        callee = self.draw(st.integers(index + 1, self.plans - 1))
        return f"P{callee}({', '.join(self.expr(scope, 1) for _ in range(self.arity[callee]))})"

    def expr(self, scope: dict, depth: int, outer: bool = True) -> str:
        numbers = [v for v, kind in scope.items() if kind == "number"]
        objects = [v for v, kind in scope.items() if kind == "object"]
        forms = ["constant", "sensor"] + ["var"] * bool(numbers) + ["speed"] * bool(objects)
        if depth > 0:
            forms += ["arith", "builtin"]
        form = self.pick(*forms)
        if form == "constant":
            return self.pick("0", "1", "2.5", "3")
        if form == "sensor":
            return self.pick("n0()", "n1()")
        if form == "var":
            return self.pick(*numbers)
        if form == "speed":
            return f"speed({self.pick(*objects)})"
        if form == "arith":
            arith = f"{self.expr(scope, depth - 1)} {self.pick('+', '-', '*', '+', '-', '/')} {self.expr(scope, depth - 1)}"
            return f"({arith})" if outer else arith
        if self.draw(st.booleans()):
            return f"abs({self.expr(scope, depth - 1)})"
        return f"{self.pick('min', 'max')}({self.expr(scope, depth - 1)}, {self.expr(scope, depth - 1)})"

    def new_var(self) -> str:
        self.fresh += 1
        return f"?v{self.fresh}"


@st.composite
def programs(draw):
    return Source(draw, draw(st.integers(1, 5))).program()


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(programs(), st.lists(SCENE, min_size=1, max_size=12))
def test_compiled_closures_equal_the_reference_on_generated_programs(source, scenes):
    world, scene = generated_world()
    try:
        program = icarus_lang.loads(source, world.vocabulary)
    except icarus_lang.IcarusCheckError as error:
        raise AssertionError(f"the generator wrote a program the checker rejects:\n{source}\n{error}") from None
    compiled = icarus_lang.Interpreter(program, world, Rotating())
    reference = Reference(program, world, Rotating())
    for number, values in enumerate(scenes * 3, 1):  # each scene thrice: sequences advance and reset
        scene.update(values)
        assert outcome(compiled)[0] == outcome(reference)[0], f"cycle {number}\n{source}"


@pytest.mark.parametrize("density", ["low", "high"])
def test_compiled_closures_equal_the_reference_on_the_freeway(density):
    world = FreewayWorld(FreewaySettings().with_density(density), seed=5)
    program = icarus_lang.load(DRIVE, world.vocabulary)
    compiled = icarus_lang.Interpreter(program, world, Rotating())
    reference = Reference(program, world, Rotating())
    actions = set()
    for cycle in range(1500):
        expected, _ = outcome(reference)
        seen, action = outcome(compiled)
        assert seen == expected, cycle
        actions.add(action.name)
        world.execute(action)
        world.advance()
    assert {"cruise", "accelerate", "decelerate", "change-left"} <= actions  # several situations met


def test_outcome_names_each_of_the_three_values_and_nothing_else():
    world = make_world({"d": 20.0}, ("brake",))
    reference = Reference(icarus_lang.loads("P () :requires [ d() < 50 ] :means [ brake() ]", world.vocabulary),
                          world)
    assert reference.decide().outcome is Outcome.ACTION
    assert [Outcome.of(v) for v in (True, False)] == [Outcome.TRUE, Outcome.FALSE]
    with pytest.raises(TypeError):
        Outcome.of(1)  # 1 == True, but a number is not an outcome
