"""Every ```icarus example in docs/language.md runs, and does what its comments say."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from conftest import make_world, run_cycles

import icarus_lang

DOC = Path(__file__).resolve().parent.parent / "docs" / "language.md"
EXAMPLES = re.findall(r"```icarus\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)


def _header(source: str, key: str) -> str | None:
    match = re.search(rf"^; {key}: (.*)$", source, re.M)
    return match.group(1).strip() if match else None


def _world(source: str) -> icarus_lang.World:
    sensors = {}
    for item in filter(None, (_header(source, "sensors") or "").split(",")):
        name, _, value = item.partition("=")
        sensors[name.strip()] = json.loads(value)
    actions = [a.strip() for a in (_header(source, "actions") or "").split(",") if a.strip()]
    facts = {}
    for name, value in re.findall(r"^; facts: ([\w-]+) = (.*)$", source, re.M):
        facts[name] = [tuple(row) for row in json.loads(value)]
    return make_world(sensors, actions, facts)


def _result(value) -> str:
    return repr(value) if isinstance(value, icarus_lang.Action) else str(value)


def test_the_reference_has_examples():
    assert len(EXAMPLES) >= 20


@pytest.mark.parametrize("source", EXAMPLES, ids=[f"example{i + 1}" for i in range(len(EXAMPLES))])
def test_example(source):
    world = _world(source)
    error, warning, expect = _header(source, "expect error"), _header(source, "expect warning"), _header(source, "expect")
    if error:
        with pytest.raises(icarus_lang.IcarusCheckError) as raised:
            icarus_lang.loads(source, world.vocabulary)
        assert any(error in d.message for d in raised.value.diagnostics), raised.value
        return
    if warning:
        program = icarus_lang.loads(source, world.vocabulary)
        assert any(warning in d.message for d in program.warnings), program.warnings
        return
    wanted = re.findall(r'\w[\w-]*\([^)]*\)|True|False', expect)
    got = run_cycles(source, world, cycles=len(wanted))
    assert [_result(v) for v in got] == wanted
