"""The installed ``icarus`` command, run as a user runs it: from another directory, reading its output."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DRIVE = ROOT / "plans" / "drive.icarus"


def icarus_command() -> str:
    beside = Path(sys.executable).parent / "icarus"
    found = str(beside) if beside.exists() else shutil.which("icarus")
    if not found:
        pytest.fail("the icarus command is not installed: run the README's test command (pip install '.[test]')")
    return found


def icarus(*args: str, cwd: Path, columns: int = 200) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["COLUMNS"] = str(columns)
    return subprocess.run([icarus_command(), *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=180)


def test_version(tmp_path):
    result = icarus("--version", cwd=tmp_path)
    assert result.returncode == 0 and result.stdout.startswith("icarus, version ")


@pytest.mark.parametrize("command", [(), ("check",), ("show",)])
def test_help_everywhere(tmp_path, command):
    result = icarus(*command, "--help", cwd=tmp_path)
    assert result.returncode == 0 and "Usage:" in result.stdout


def installed_python() -> str:
    python = Path(icarus_command()).parent / "python"
    return str(python if python.exists() else sys.executable)


def test_the_command_lives_in_the_package_and_installs_no_top_level_cli_module(tmp_path):
    code = ("import importlib.metadata as m, importlib.util as u; "
            "print([e.value for e in m.entry_points(group='console_scripts', name='icarus')]); "
            "print(u.find_spec('cli'))")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    result = subprocess.run([installed_python(), "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert result.stdout.split("\n")[:2] == ["['icarus_lang.cli:main']", "None"], result.stderr
    module = subprocess.run([installed_python(), "-m", "icarus_lang", "--version"], cwd=tmp_path,
                            capture_output=True, text=True, env=env)
    assert module.returncode == 0 and module.stdout.startswith("icarus, version "), module.stderr
    checkout = subprocess.run([installed_python(), str(ROOT / "cli.py"), "check", str(DRIVE)], cwd=tmp_path,
                              capture_output=True, text=True, env=env)
    assert checkout.returncode == 0 and "top plan Drive" in checkout.stdout, checkout.stderr


def test_the_installed_package_ships_its_grammar(tmp_path):
    code = ("import icarus_lang, importlib.resources as r; "
            "print(icarus_lang.__file__); print(r.files('icarus_lang').joinpath('grammar/icarus.lark').is_file())")
    result = subprocess.run([installed_python(), "-c", code], cwd=tmp_path,
                            capture_output=True, text=True, env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    location, shipped = result.stdout.split()
    if (Path(location).parent.parent / "grammar").is_dir():
        pytest.skip("an editable install reads grammar/ from the checkout; the README's install is not editable")
    assert shipped == "True", location


def test_check_clean_file(tmp_path):
    result = icarus("check", str(DRIVE), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "15 plans, 3 choice points, top plan Drive" in result.stdout


def test_a_status_line_is_never_broken_at_a_narrow_width(tmp_path):
    result = icarus("check", str(DRIVE), cwd=tmp_path, columns=40)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count("\n") == 1 and f"ok {DRIVE}: 15 plans" in result.stdout  # a pipe or grep sees one line


def test_check_reports_every_problem_with_caret_and_no_traceback(tmp_path):
    bad = tmp_path / "bad.icarus"
    bad.write_text("Drive ()\n  :objective [ *not* (Emergency-brak())\n     Cruise(3) ]\n"
                   "Cruise () :requires [ ?x > 1 ] :means [ cruise() ]\n")
    result = icarus("check", str(bad), cwd=tmp_path)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    lines = result.stderr.splitlines()
    assert f"{bad}:2:23: error: unknown plan or function Emergency-brak" in lines
    assert f"{bad}:3:6: error: plan Cruise takes 0 arguments, not 1" in lines
    assert f"{bad}:4:23: error: variable ?x is used before it is bound" in lines
    caret = lines[lines.index(f"{bad}:4:23: error: variable ?x is used before it is bound") + 2]
    assert caret.split("|", 1)[1] == " " * 23 + "^^"
    assert lines[-1] == "3 errors"


def test_check_syntax_error(tmp_path):
    bad = tmp_path / "bad.icarus"
    bad.write_text("Drive ()\n  :objective [ a(), b() ]\n")
    result = icarus("check", str(bad), cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert f"{bad}:2:19: error: unexpected ','" in result.stderr
    assert "hint: statements in a field are separated by spaces or new lines, not commas" in result.stderr


def test_check_warnings_make_the_file_unclean(tmp_path):
    plan = tmp_path / "warn.icarus"
    plan.write_text("Drive () :objective [ cruise() accelerate() ]\n")
    result = icarus("check", str(plan), cwd=tmp_path)
    assert result.returncode == 1 and "warning: this statement is never reached" in result.stderr


def test_check_missing_file_is_a_usage_error(tmp_path):
    result = icarus("check", "nope.icarus", cwd=tmp_path)
    assert result.returncode == 2 and "does not exist" in result.stderr and "Traceback" not in result.stderr


def test_check_against_a_toml_vocabulary(tmp_path):
    (tmp_path / "v.toml").write_text("[sensors]\ntemperature = {}\n[actions]\nheat = {}\nidle = {}\n")
    plan = tmp_path / "t.icarus"
    plan.write_text("T () :objective [ temperature() > 20 ] :means [ heat() ]\n")
    assert icarus("check", str(plan), "--vocabulary", "v.toml", cwd=tmp_path).returncode == 0
    result = icarus("check", str(plan), cwd=tmp_path)  # the freeway has no temperature sensor
    assert result.returncode == 1 and "unknown plan or function temperature" in result.stderr
    (tmp_path / "bad.toml").write_text("[sensors]\ntemperature = { arity = -1 }\n")
    result = icarus("check", str(plan), "--vocabulary", "bad.toml", cwd=tmp_path)
    assert result.returncode == 1 and "sensors.temperature.arity" in result.stderr and "Traceback" not in result.stderr
    for command in ("check", "show"):  # two vocabularies at once is a usage error, not one silently ignored
        both = icarus(command, str(plan), "--vocabulary", "v.toml", "--world", "none", cwd=tmp_path)
        assert both.returncode == 2 and "give one of them" in both.stderr, both.stderr


def test_show_draws_the_plan_tree(tmp_path):
    result = icarus("show", str(DRIVE), cwd=tmp_path)
    assert result.returncode == 0
    out = result.stdout
    assert out.startswith("Drive ()")
    assert out.count("◆ choice point (investigate)") == 3
    for option in ("option 1: safe-cruise(?tti, ?rd, ?art)", "option 4: move-right (?art)",
                   "option 1: ignore-car-behind (?ttib, ?rdb)"):
        assert option in out
    assert "hard-brake()  action" in out and "move-left  shown above" not in out


@pytest.mark.parametrize("command", [
    ("run", "plans/drive.icarus", "--cycles", "10"),
    ("train", "plans/drive.icarus", "--reward", "rewards/safe.toml", "--iterations", "10"),
    ("run", "plans/cartpole.icarus", "--binding", "bindings/cartpole.toml", "--cycles", "10"),
    ("experiment", "--runs", "1", "--cycles", "10"),
])
def test_a_negative_seed_is_a_usage_error(tmp_path, command):
    result = icarus(*command, "--seed", "-1", cwd=ROOT)
    assert result.returncode == 2 and "Invalid value for '--seed': -1 is not in the range x>=0" in result.stderr
    assert "Traceback" not in result.stderr
