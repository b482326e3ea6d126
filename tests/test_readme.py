"""The README's embedding example runs exactly as printed and prints what the README says."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

README = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")


def block_after(marker: str, language: str) -> str:
    match = re.search(rf"{re.escape(marker)}\s*```{language}\n(.*?)```", README, re.S)
    assert match, f"no ```{language} block after {marker} in README.md"
    return match.group(1)


def printed_by(marker: str, folder: Path, timeout: float) -> str:
    """What the README's python block after ``marker`` prints, run as a script in ``folder``."""
    script = folder / "example.py"
    script.write_text(block_after(marker, "python"))
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_embedding_example_runs_and_prints_what_the_readme_shows(tmp_path):
    assert printed_by("<!-- embedding-example -->", tmp_path, 60) == block_after("It prints:", "")


def test_learning_example_runs_and_prints_the_numbers_the_readme_shows(tmp_path):
    printed = block_after("<!-- learning-output -->", "")
    # Trained by the test: a change in learning changes the numbers, and fails here.
    assert printed_by("<!-- learning-example -->", tmp_path, 300) == printed
    rows = {tuple(line.split()[:2]): line.split()[2:] for line in printed.splitlines()[1:]}
    assert rows["thrifty", "untrained"][0] == "0%" and int(rows["thrifty", "trained"][0].rstrip("%")) > 50


def test_the_learning_examples_world_and_skill_are_the_ones_shipped_for_the_command_line():
    code = block_after("<!-- learning-example -->", "python")
    world = re.search(r"^class Room\(.*?(?=^\S)", code, re.S | re.M).group(0)
    room = Path(__file__).resolve().parent.parent / "examples" / "room"
    assert world.strip() in (room / "room.py").read_text(encoding="utf-8")
    skill = re.search(r'^SKILL = """\n(.*?)"""', code, re.S | re.M).group(1)
    assert skill.strip() in (room / "thermostat.icarus").read_text(encoding="utf-8")


def test_ci_runs_the_readme_test_command():
    ci = (Path(__file__).resolve().parent.parent / ".ci" / "run").read_text(encoding="utf-8")
    assert "<!-- test-command -->" in ci  # .ci/run reads the command from the README, not a copy
    assert block_after("<!-- test-command -->", "bash").strip().startswith("python3 -m venv .venv")


def test_main_command_trains_the_safe_driver_on_files_that_exist():
    command = block_after("<!-- main-command -->", "bash").strip()
    assert command.startswith("python3 -m venv .venv && .venv/bin/pip install . && ")
    assert ".venv/bin/icarus train plans/drive.icarus --reward rewards/safe.toml" in command
    root = Path(__file__).resolve().parent.parent
    assert (root / "plans" / "drive.icarus").is_file() and (root / "rewards" / "safe.toml").is_file()
