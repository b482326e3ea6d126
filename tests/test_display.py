"""What the CLI shows: readable at 80 columns, numbers without float noise, plurals, a trace that explains itself."""

from __future__ import annotations

import io
import re
from pathlib import Path

from click.testing import CliRunner
from conftest import make_world
from rich.console import Console

import icarus_lang
from icarus_lang import cli, display
from icarus_lang.freeway.vocabulary import freeway_vocabulary
from icarus_lang.learning.values import ValueFunction
from icarus_lang.runtime import Action

ROOT = Path(__file__).resolve().parent.parent


def rendered(renderable, width: int = 80) -> str:
    console = Console(file=io.StringIO(), width=width, color_system=None)
    console.print(renderable)
    return console.file.getvalue()


def test_action_arguments_show_without_float_noise():
    assert display.action(Action("heat-low", (13.752500000000001, 10.0), None, None)) == "heat-low(13.75, 10)"
    assert display.action(Action("go", (), None, None)) == "go()"
    assert display.action(Action("say", ("hi", 3), None, None)) == "say('hi', 3)"


def _values(name: str, weights: list[float], rows: list[list[float]]) -> ValueFunction:
    """A learned value function: these weights, its statistics those of these observations."""
    vf = ValueFunction("shown", ["bias", name])
    vf.weights = weights
    for row in rows:
        vf.observe(row)
    return vf


def test_the_coefficient_table_keeps_whole_names_at_80_columns():
    world = make_world({"s": 1.0}, actions=("go",))
    source = ("Top () :means [ Avoid-trouble-ahead-of-the-car() ]\n"
              "Avoid-trouble-ahead-of-the-car () :requires [ bind (?time-to-impact-ahead, s()) ]\n"
              "  :means [ Move-into-the-left-lane(?time-to-impact-ahead) go() ]\n"
              "Move-into-the-left-lane (?t) :means [ go() ]\n")
    program = icarus_lang.loads(source, world.vocabulary)
    key = "Top>Avoid-trouble-ahead-of-the-car@means/0>Move-into-the-left-lane@means/0"
    feature = "Avoid-trouble-ahead-of-the-car.?time-to-impact-ahead"
    functions = {key: _values(feature, [0.5, -1.25], [[1.0, 2.5], [1.0, 6.5]])}  # mean 4.5, std 2
    text = rendered(display.coefficients_table(program, functions))
    assert max(len(line) for line in text.splitlines()) <= 80
    assert "…" not in text
    # The first column, its wrapped lines joined: every name is there whole.
    first = "".join(line.split("│")[1].strip() for line in text.splitlines() if line.count("│") == 5)
    assert feature in first
    assert "Avoid-trouble-ahead-of-the-car › Move-into-the-left-lane".replace(" ", "") in first.replace(" ", "")
    assert "-1.2500" in text and "4.5" in text


def test_the_coefficient_table_says_when_it_shows_only_the_largest():
    world = make_world({"s": 1.0}, actions=("go",))
    source = "Top () :means [ A() go() ]\nA () :requires [ bind (?x, s()) bind (?y, s()) ] :means [ go() ]\n"
    program = icarus_lang.loads(source, world.vocabulary)
    vf = ValueFunction("shown", ["bias", "A.?x", "A.?y"])
    vf.weights = [0.5, -0.25, 2.0]
    functions = {"Top>A@means/0": vf}
    whole, cut = display.coefficients_table(program, functions), display.coefficients_table(program, functions, top=2)
    assert whole.title == display.coefficients_table(program, functions, top=3).title  # nothing left out
    assert cut.title == whole.title + " (the bias and the 1 largest of each option; icarus show --model lists all)"
    names = [cell.plain.strip() for cell in cut.columns[0]._cells]
    assert names == ["Top › A", "bias", "A.?y"]  # |2.0| > |-0.25|


def test_check_says_1_plan_and_1_choice_point(tmp_path):
    plan = tmp_path / "one.icarus"
    plan.write_text("P () :means [ cruise() hard-brake() ]\n")
    result = CliRunner().invoke(cli.main, ["check", str(plan)])
    assert result.exit_code == 0 and ": 1 plan, 1 choice point, top plan P" in " ".join(result.output.split())
    plan.write_text("P () :means [ Q() R() ]\nQ () :means [ cruise() ]\nR () :means [ cruise() hard-brake() ]\n")
    result = CliRunner().invoke(cli.main, ["check", str(plan)])
    assert ": 3 plans, 2 choice points, top plan P" in " ".join(result.output.split())


def test_a_plan_named_after_an_action_says_an_action():
    world = make_world(actions=("go",))
    try:
        icarus_lang.loads("go () :means [ go() ]", world.vocabulary)
    except icarus_lang.IcarusCheckError as error:
        assert "plan go has the name of an action" in str(error)
    else:
        raise AssertionError("a plan named go loaded")


def test_the_trace_has_a_legend_named_arguments_and_the_options_that_applied():
    result = CliRunner().invoke(cli.main, ["run", str(ROOT / "plans" / "drive.icarus"), "--trace", "--cycles", "3"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0].startswith("each line: the cycle, then the calling stack")
    cycles = [line for line in lines if re.match(r"\s+\d+ Drive", line)]
    assert len(cycles) == 3
    program = icarus_lang.load(ROOT / "plans" / "drive.icarus", freeway_vocabulary())
    for line in cycles:
        for call in re.findall(r"([A-Za-z-]+)\(([^)]*)\)", line):
            name, args = call
            if name in program.plans and args:  # a plan's arguments carry its parameters' names
                params = [p.name for p in program.plans[name].params]
                assert [a.split("=")[0] for a in args.split(", ")] == params
        for point, applied in re.findall(r"([A-Za-z-]+)\[\d+/\d+\]\{([^}]*)\}", line):
            options = {o.name for o in program.plans[point].means.options if hasattr(o, "name")}
            assert applied and set(applied.split()) <= options


def test_search_defaults_to_8_runs_and_documents_its_backend():
    result = CliRunner().invoke(cli.main, ["search", "--help"], terminal_width=200)
    text = " ".join(result.output.split())
    assert "Training runs per trial (fewer make the scores noisy). [default: 8; x>=1]" in text
    assert "--backend [local|ray] Where trials run" in text


def test_the_choices_table_says_what_it_counts(tmp_path):
    from icarus_lang.models import load_diagnostics

    model, root = tmp_path / "m.json", Path(__file__).resolve().parent.parent
    result = CliRunner().invoke(cli.main, ["train", str(root / "plans" / "drive.icarus"), "--reward",
                                           str(root / "rewards" / "safe.toml"),
                                           "--iterations", "300", "--window", "100", "--out", str(model)])
    assert result.exit_code == 0, result.output
    table = display.choices_table(load_diagnostics(model))
    assert table.caption == display.CHOICES_CAPTION
    assert "An option that applied alone ran and learned its value" in " ".join(result.output.split())


def test_two_options_that_call_one_plan_each_show_their_own_value():
    world = make_world({"s": 1.0}, actions=("go",))
    source = ("Top () :means [ Steer() ]\n"
              "Steer () :requires [ bind (?a, s()) bind (?b, s()) ] :means [ Push(?a) Push(?b) ]\n"
              "Push (?side) :means [ go() ]\n")
    program = icarus_lang.loads(source, world.vocabulary)
    first, second = ValueFunction("0", ["bias"]), ValueFunction("1", ["bias"])
    first.weights, second.weights = [1.5], [-2.5]
    functions = {"Top>Steer@means/0>Push@means/0": first, "Top>Steer@means/0>Push@means/1": second}
    assert [(point, index, name) for point, index, name, _ in display.choice_functions(program, functions)] == [
        ("Steer", 0, "0:Push"), ("Steer", 1, "1:Push")]
    tree = rendered(display.plan_tree(program, functions))
    lines = [line for line in tree.splitlines() if "option" in line or "value =" in line]
    assert len(lines) == 4 and "option 1" in lines[0] and "1.5" in lines[1] and "-2.5" not in lines[1]
    assert "option 2" in lines[2] and "-2.5" in lines[3] and "1.5" not in lines[3]
    table = rendered(display.coefficients_table(program, functions))
    assert "Steer › 0:Push" in table and "Steer › 1:Push" in table
