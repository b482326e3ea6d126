"""docs/gymnasium.md and the README's Gymnasium section: the examples run, and the tables are the code's."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

from icarus_lang.envs import ACTION_NAMES
from icarus_lang.envs.binding import load_binding
from icarus_lang.envs.observation import layout
from icarus_lang.freeway.params import FreewaySettings

ROOT = Path(__file__).resolve().parent.parent
DOC = (ROOT / "docs" / "gymnasium.md").read_text(encoding="utf-8")
README = (ROOT / "README.md").read_text(encoding="utf-8")


def blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", text, re.S)


def run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_the_python_example_prints_what_the_page_shows():
    code = re.search(r"<!-- gym-example -->\s*```python\n(.*?)```", DOC, re.S).group(1)
    printed = re.search(r"It prints:\s*```\n(.*?)```", DOC, re.S).group(1)
    result = run(code)
    assert result.returncode == 0, result.stderr
    assert result.stdout == printed


def test_the_freeway_snippet_runs():
    result = run(blocks(DOC, "python")[0])
    assert result.returncode == 0, result.stderr


def test_the_observation_table_is_the_layout_in_order():
    rows = re.findall(r"^\| (\d+) \| `([^`]+)` \| (-?\d+) to (-?\d+) \| (.*) \|$", DOC, re.M)
    components = layout(FreewaySettings())
    assert [(int(i), name) for i, name, *_ in rows] == [(i, c.name) for i, c in enumerate(components)]
    assert [(float(low), float(high), doc) for _, _, low, high, doc in rows] == \
           [(c.low, c.high, c.doc) for c in components]


def test_the_action_table_is_the_envs_action_order():
    rows = re.findall(r"^\| (\d) \| `([a-z-]+)` \| (?!-?\d+ to )", DOC, re.M)
    assert rows == [(str(i), name) for i, name in enumerate(ACTION_NAMES)]


def test_the_binding_shown_is_the_shipped_one():
    shown = tomllib.loads(blocks(DOC, "toml")[0])
    shipped = tomllib.loads((ROOT / "bindings" / "cartpole.toml").read_text(encoding="utf-8"))
    assert shown == shipped
    load_binding(ROOT / "bindings" / "cartpole.toml")


def test_the_commands_shown_use_files_that_exist():
    commands = [line for text in (DOC, README) for line in text.splitlines()
                if line.startswith("$ icarus train") and ("--env" in line or "--binding" in line)]
    assert len(commands) >= 4
    for command in commands:
        for word in command.split():
            if word.endswith((".icarus", ".toml")) and word.startswith(("plans/", "bindings/", "rewards/")):
                assert (ROOT / word).is_file(), command


SECTION = README.split("## Gymnasium, both ways", 1)[1].split("\n## ", 1)[0]


def test_the_readmes_python_runs_and_prints_its_number():
    freeway, cartpole = blocks(SECTION, "python")
    assert run(freeway).returncode == 0
    result = run(cartpole)
    assert result.returncode == 0, result.stderr
    assert result.stdout == re.search(r"# (\d+) steps balanced", cartpole).group(1) + "\n"


def test_the_readme_gives_the_measured_numbers():
    section = SECTION
    table = re.findall(r"^\| (CartPole-v1|MountainCar-v0) .*$", section, re.M)
    assert table == ["CartPole-v1", "MountainCar-v0"]
    assert "benchmarks/gym_examples.py" in section and "docs/gymnasium.md" in section
    assert "icarus/Freeway-v0" in section
