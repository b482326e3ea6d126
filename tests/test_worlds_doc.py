"""docs/worlds.md: its Agent example runs as printed and prints what the page shows; its CLI lines are real."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = (ROOT / "docs" / "worlds.md").read_text(encoding="utf-8")


def block_after(marker: str, language: str) -> str:
    match = re.search(rf"{re.escape(marker)}\s*```{language}\n(.*?)```", DOC, re.S)
    assert match, f"no ```{language} block after {marker} in docs/worlds.md"
    return match.group(1)


def test_the_agent_example_prints_what_the_page_shows(tmp_path):
    shutil.copytree(ROOT / "examples" / "room", tmp_path / "examples" / "room")
    script = tmp_path / "example.py"
    script.write_text(block_after("<!-- worlds-example -->", "python"))
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "examples" / "room")}
    result = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout == block_after("<!-- worlds-output -->", "")
    assert (tmp_path / "models" / "thrifty-room.json").is_file()


def test_the_command_lines_name_files_that_exist():
    for path in re.findall(r"(examples/room/[\w.]+)", DOC):
        assert (ROOT / path).is_file(), path


def test_the_rooms_state_methods_are_the_examples():
    """The page's state() and restore() are those of examples/room/room.py, line for line."""
    shown = block_after("<!-- room-state -->", "python")
    source = (ROOT / "examples" / "room" / "room.py").read_text(encoding="utf-8")
    assert "\n".join("    " + line if line else "" for line in shown.splitlines()) in source


def test_the_vocabulary_example_declares_what_the_page_says(tmp_path):
    import icarus_lang
    from icarus_lang.world import load_vocabulary

    file = tmp_path / "room.toml"
    file.write_text(block_after("<!-- vocabulary-example -->", "toml"), encoding="utf-8")
    vocabulary = load_vocabulary(file)
    assert vocabulary.sensors["temperature"].returns == "number" and vocabulary.sensors["window-open"].returns == "boolean"
    assert vocabulary.actions["heat"].arities == (1,) and vocabulary.facts["adjacent"].arity == 2
    icarus_lang.loads("Warm () :requires [ temperature() < 19 *not* (window-open()) ] :means [ heat(2) ]", vocabulary)
