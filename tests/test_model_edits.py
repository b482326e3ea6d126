"""Learned values survive edits of the plan file: value functions are keyed by the plans' structure
(learning/paths.py), so a model trained on an earlier version of a file keeps what still fits."""

from __future__ import annotations

import json
import re

import pytest
from test_cli import DRIVE, ROOT, icarus

import icarus_lang
from icarus_lang.errors import ConfigError
from icarus_lang.freeway.features import FEATURES
from icarus_lang.freeway.train import Training
from icarus_lang.freeway.vocabulary import freeway_vocabulary
from icarus_lang.learning.paths import carry_over
from icarus_lang.models import load_model, save_model
from icarus_lang.rewards import load_reward

TEXT = DRIVE.read_text()
CYCLES = 1500


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """A model of plans/drive.icarus trained long enough to have met every choice point's options."""
    training = Training(DRIVE, reward=load_reward(ROOT / "rewards" / "safe.toml", FEATURES), cycles=CYCLES, seed=3)
    while training.cycle < CYCLES:
        training.step()
    path = tmp_path_factory.mktemp("edits") / "safe.json"
    save_model(training.model(), path)
    return path


def plans_of(text: str) -> list[str]:
    """The file cut into its plans, each with the comment lines above its head."""
    return re.split(r"\n\n(?=;|[A-Za-z])", text.strip())


def carried(model_path, text: str, tmp_path):
    edited = tmp_path / "drive.icarus"
    edited.write_text(text)
    loaded = load_model(model_path, edited)
    return loaded, carry_over(loaded.functions, icarus_lang.load(edited, freeway_vocabulary()))


def test_comments_whitespace_and_the_order_of_plans_keep_every_value(model, tmp_path):
    header, drive, *others = plans_of(TEXT)
    assert drive.startswith("Drive ()") and len(others) == 14
    text = "\n\n\n".join([header, drive, *reversed(others)])  # Drive stays first: the first plan is the top one
    text = text.replace("; An impending collision", "; (edited) An impending collision")
    text = text.replace(":means [ hard-brake() ]", ":means\n      [   hard-brake()   ]")
    names = [p.name for p in icarus_lang.parse(text).plans]
    assert names[0] == "Drive" and names[1:] == [p.name for p in icarus_lang.parse(TEXT).plans][:0:-1]
    loaded, result = carried(model, text, tmp_path)
    assert result.vanished == [] and set(result.kept) == set(loaded.functions)
    original = load_model(model, DRIVE)
    assert {k: vf.weights for k, vf in result.kept.items()} == {k: vf.weights for k, vf in original.functions.items()}
    assert len(result.kept) >= 15  # every choice point's options and the actions below them were met


def test_renaming_one_options_callee_drops_exactly_that_options_functions(model, tmp_path):
    # Avoid-trouble-ahead's move-left option now calls veer-left, a copy of move-left (Avoid-trouble-behind
    # still calls move-left).
    text = TEXT.replace("   move-left (?art)\n   move-right (?art) ]\n\n; Keep speed",
                        "   veer-left (?art)\n   move-right (?art) ]\n\n; Keep speed")
    copy = re.search(r"move-left \(\?art\)\n  :requires.*?\n\n", TEXT, re.S).group()
    text += "\n" + copy.replace("move-left (?art)", "veer-left (?art)")
    loaded, result = carried(model, text, tmp_path)
    through = "Drive>Avoid-trouble-ahead@objective>move-left@means/2"
    expected = sorted(k for k in loaded.functions if k == through or k.startswith(through + ">"))
    assert len(expected) == 2  # the option's plan frame and the change-left action below it
    assert sorted(key for key, _ in result.vanished) == expected
    assert {why for _, why in result.vanished} == {"no such calling path"}
    assert set(result.kept) == set(loaded.functions) - set(expected)  # move-right's, after it, among them


def test_a_plan_that_binds_one_more_variable_drops_the_functions_whose_features_changed(model, tmp_path):
    text = TEXT.replace("safe-slow-down (?tti, ?rd, ?rt)\n  :requires [ velocity() > 0 ]",
                        "safe-slow-down (?tti, ?rd, ?rt)\n  :requires [ velocity() > 0 bind (?v, velocity()) ]")
    assert text != TEXT
    loaded, result = carried(model, text, tmp_path)
    changed = sorted(k for k in loaded.functions if ">safe-slow-down@" in k)
    assert changed and sorted(key for key, _ in result.vanished) == changed
    assert {why for _, why in result.vanished} == {"its features changed"}


def old_key(key: str, text: str) -> str:
    """A structural key as icarus-model version 1 wrote it, each step callee@line:column of its call: an
    option's from its span, any other call found in the text of its field (the n-th ``callee(`` there)."""
    program = icarus_lang.loads(text, freeway_vocabulary())
    lines = text.splitlines()
    first, *steps = key.split(">")
    caller, parts = program.plans[first], [first]
    for step in steps:
        callee, where = step.split("@")
        where, _, nth = where.partition("#")
        if where.startswith("means/"):
            span = caller.means.options[int(where.split("/")[1])].span
            line, column = span.line, span.column
        else:
            statements = {"objective": caller.objective, "requires": caller.requires}[where]
            start, end = statements[0].span.line, statements[-1].span.end_line
            region = "\n".join(lines[start - 1:end])  # from the start of the field's first line
            index = [m.start() for m in re.finditer(re.escape(callee) + r"\s*\(", region)][int(nth or 1) - 1]
            before = region[:index]
            line, column = start + before.count("\n"), index - (before.rfind("\n") + 1) + 1
        parts.append(f"{callee}@{line}:{column}")
        caller = program.plans.get(callee)
    return ">".join(parts)


def test_a_version_1_model_loads_with_its_own_file_and_is_refused_with_an_edited_one(model, tmp_path):
    data = json.loads(model.read_text())
    old = {**data, "version": 1,
           "value_functions": {old_key(k, TEXT): vf for k, vf in data["value_functions"].items()}}
    assert "Drive>Avoid-trouble-ahead@15:12" in old["value_functions"]  # as the old format had it
    path = tmp_path / "old.json"
    path.write_text(json.dumps(old))
    loaded = load_model(path, DRIVE)
    assert set(loaded.functions) == set(data["value_functions"])
    assert all(vf.key == key for key, vf in loaded.functions.items())
    edited = tmp_path / "drive.icarus"
    edited.write_text(TEXT.replace("; An impending", "; Edited: an impending"))
    with pytest.raises(ConfigError, match="version 1.*line and column.*icarus train --resume"):
        load_model(path, edited)


def test_show_prints_what_carried_over_and_what_vanished(model, tmp_path):
    edited = tmp_path / "drive.icarus"
    edited.write_text(TEXT.replace("   safe-slow-down (?tti, ?rd, ?rt)\n", ""))  # one option fewer
    result = icarus("show", str(edited), "--model", str(model), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    keys = json.loads(model.read_text())["value_functions"]
    # safe-slow-down's frame and its decelerate go, and the options after it move up one place: theirs go too.
    gone = [k for k in keys if re.search(r"Avoid-trouble-ahead@objective>[a-z-]+@means/[123]", k)]
    assert len(gone) == 6
    assert "changed since the model was trained" in result.stderr
    assert f"{len(keys) - len(gone)} of {len(keys)} value functions carry over" in result.stderr
    assert f"{len(gone)} vanished:" in result.stderr and "... and 2 more" in result.stderr
    assert f"  {sorted(gone)[0]} (no such calling path)" in result.stderr


def test_a_checkpoint_of_the_older_format_is_not_continued_but_its_model_trains_on(model, tmp_path):
    from icarus_lang import checkpoint

    path = tmp_path / "safe.json"
    path.write_text(model.read_text())
    checkpoint.state_path(path).write_text(json.dumps({"format": "icarus-training-state", "version": 1}))
    resume = checkpoint.read_resume(path, DRIVE)
    assert resume.state is None and resume.model is not None
    assert "older icarus (version 1)" in resume.warning
