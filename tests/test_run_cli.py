"""``icarus run``: metrics table, trace, live view, errors, interruption."""

from __future__ import annotations

import sys

import pytest
from test_cli import DRIVE, icarus


def test_run_prints_the_behaviour_metrics(tmp_path):
    result = icarus("run", str(DRIVE), "--density", "high", "--cycles", "600", "--seed", "3", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "density 25 cars/mile/lane (75 cars), seed 3: behaviour over 600 cycles" in out
    for metric in ("speed_deviation", "following_distance", "lane_changes", "speed_changes", "cutoffs",
                   "collisions", "passed", "lane_left", "lane_center", "lane_right"):
        assert metric in out


def test_run_is_reproducible_and_windowed(tmp_path):
    args = ("run", str(DRIVE), "--cycles", "400", "--seed", "9", "--window", "100")
    first, second = icarus(*args, cwd=tmp_path), icarus(*args, cwd=tmp_path)
    assert first.returncode == 0 and first.stdout == second.stdout
    assert "behaviour over 100 cycles" in first.stdout


def test_trace_prints_one_line_per_cycle(tmp_path):
    result = icarus("run", str(DRIVE), "--cycles", "25", "--trace", cwd=tmp_path)
    assert result.returncode == 0
    lines = [l for l in result.stdout.splitlines() if l.strip()[:1].isdigit()]
    assert len(lines) == 25 and all("Drive" in l and "()" in l for l in lines)
    assert lines[0].split()[0] == "1" and lines[-1].split()[0] == "25"


def test_custom_density_and_config(tmp_path):
    config = tmp_path / "road.toml"
    config.write_text("[freeway]\nroad_length = 10560\n[freeway.idm]\ntime_headway = 1.2\n")
    result = icarus("run", str(DRIVE), "--cycles", "50", "--density", "12.5", "--config", str(config), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "density 12.5 cars/mile/lane (75 cars)" in result.stdout


def test_bad_inputs_are_clean_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    for text, message in [("[freeway]\nroad_lenght = 3\n", "freeway.road_lenght: unknown setting"),
                          ("[freeway.idm]\ntime_headway = \"slow\"\n", "freeway.idm.time_headway: expected a finite number"),
                          ("[road]\n", "road: unknown table; expected [freeway]"),
                          ("[freeway\n", "not valid TOML")]:
        bad.write_text(text)
        result = icarus("run", str(DRIVE), "--cycles", "5", "--config", str(bad), cwd=tmp_path)
        assert result.returncode == 1 and message in result.stderr and "Traceback" not in result.stderr, result.stderr
    result = icarus("run", str(DRIVE), "--density", "medium", cwd=tmp_path)
    assert result.returncode == 1 and "expected low or high or cars per mile per lane" in result.stderr
    plan = tmp_path / "thermo.icarus"
    plan.write_text("T () :objective [ temperature() > 20 ] :means [ heat() ]\n")
    result = icarus("run", str(plan), "--cycles", "5", cwd=tmp_path)
    assert result.returncode == 1 and "unknown plan or function temperature" in result.stderr


def test_an_illegal_action_stops_the_run_with_its_reason(tmp_path):
    plan = tmp_path / "wall.icarus"
    plan.write_text("Drive () :objective [ change-left() ]\n")
    result = icarus("run", str(plan), "--cycles", "20", "--seed", "1", cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "change-left:" in result.stderr


@pytest.mark.skipif(sys.platform == "win32", reason="needs a pseudo-terminal")
def test_watch_draws_and_finishes(tmp_path):
    from test_interrupt import on_terminal

    code, drawn = on_terminal(["run", str(DRIVE), "--watch", "--cycles", "5", "--speed", "1000"], tmp_path)
    assert code == 0, drawn
    assert "freeway" in drawn and "calling stack" in drawn and "Drive" in drawn


@pytest.mark.skipif(sys.platform == "win32", reason="needs a pseudo-terminal")
def test_ctrl_c_ends_a_watch_cleanly(tmp_path):
    from test_interrupt import on_terminal

    code, drawn = on_terminal(["run", str(DRIVE), "--watch", "--speed", "1"], tmp_path, interrupt_when=b"calling stack")
    assert code == 130
    assert "Traceback" not in drawn and "interrupted after" in drawn
    assert "behaviour over" in drawn
