"""Error output stays linear in the input: a window around the caret on long lines, at most a few diagnostics shown."""

from __future__ import annotations

import time
import tracemalloc

import pytest
from click.testing import CliRunner

import icarus_lang
from icarus_lang import cli
from icarus_lang.errors import MAX_SHOWN, QUOTE_WIDTH, Diagnostic
from icarus_lang.freeway.vocabulary import freeway_vocabulary
from icarus_lang.nodes import Span

# The reproducer was 16,000 plans named after the action cruise on one line (144 KB, 48,000
# tokens), now past the token limit; 5,000 of them (15,000 tokens, 45 KB) are the same bug within it.
CALLS = 5_000
CRUISE = "cruise() " * CALLS


def test_a_long_line_is_quoted_as_a_window_around_the_caret():
    line = "x" * 5000 + "BAD" + "y" * 5000
    d = Diagnostic("error", "bad", Span("f", 1, 5001, 1, 5004), line)
    _, quoted, caret = d.render().splitlines()
    quoted, caret = quoted.split("| ", 1)[1], caret.split("| ", 1)[1]
    assert len(quoted) <= QUOTE_WIDTH + 6 and quoted.startswith("...") and quoted.endswith("...")
    # The caret still points at BAD inside the window.
    start = caret.index("^")
    assert quoted[start:start + 3] == "BAD" and caret.count("^") == 3


@pytest.mark.parametrize("column", [1, 30, 99, 100])
def test_a_caret_near_either_end_of_a_long_line_stays_on_its_character(column):
    line = "".join(chr(ord("a") + i % 26) for i in range(400))
    for at in (column, len(line) - column + 1):
        d = Diagnostic("error", "e", Span("f", 1, at, 1, at + 1), line)
        _, quoted, caret = d.render().splitlines()
        quoted, caret = quoted.split("| ", 1)[1], caret.split("| ", 1)[1]
        assert quoted[caret.index("^")] == line[at - 1]


def test_a_short_line_is_quoted_whole():
    d = Diagnostic("error", "e", Span("f", 1, 3, 1, 4), "ab?cd")
    assert d.render().splitlines()[1:] == [" 1 | ab?cd", "   |   ^"]


def test_the_reproducer_checks_in_linear_time_with_a_short_message():
    started = time.process_time()
    with pytest.raises(icarus_lang.IcarusCheckError) as raised:
        icarus_lang.loads(CRUISE, freeway_vocabulary(), file="cruise.icarus")
    message = str(raised.value)
    seconds = time.process_time() - started
    assert len(raised.value.diagnostics) == CALLS  # all found, few shown
    assert message.splitlines()[0] == f"{CALLS:,} errors in plan file"
    assert message.endswith(f"... and {CALLS - MAX_SHOWN:,} more errors")
    assert len(message) < 4000
    assert seconds < 2, seconds  # about 0.2 s of CPU; 16,000 calls took 49 s quoting the line each time


def test_the_original_reproducer_is_refused_as_too_long_at_once():
    started = time.process_time()
    with pytest.raises(icarus_lang.IcarusSyntaxError, match="the file is too long: about 48,000 tokens"):
        icarus_lang.loads("cruise() " * 16_000, freeway_vocabulary(), file="cruise.icarus")
    assert time.process_time() - started < 0.5


def test_diagnostics_on_one_line_share_its_text():
    # Quoting the line in each error would take 4,000 x 36 KB = 144 MB.
    tracemalloc.start()
    with pytest.raises(icarus_lang.IcarusCheckError) as raised:
        icarus_lang.loads("cruise() " * 4000, freeway_vocabulary(), file="cruise.icarus")
    str(raised.value)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert len(raised.value.diagnostics) == 4000
    assert peak < 40 * 2**20, peak


def test_icarus_check_prints_the_first_errors_and_a_count(tmp_path):
    plan = tmp_path / "cruise.icarus"
    plan.write_text(CRUISE)
    result = CliRunner().invoke(cli.main, ["check", str(plan)])
    assert result.exit_code == 1
    assert result.output.count(": error: ") == MAX_SHOWN
    assert f"... and {CALLS - MAX_SHOWN:,} more errors" in result.output
    assert f"{CALLS:,} errors" in result.output
    assert len(result.output) < 5000  # it wrote 3.46 GB


def test_a_long_chain_of_plans_checks_in_linear_time():
    # Reachability used to sweep every plan once per round, a round per plan of the chain.
    def cpu(plans):
        source = "\n".join(f"P{i} () :means [ P{i + 1}() ]" for i in range(plans)) + f"\nP{plans} () :means [ cruise() ]"
        program, vocabulary, times = icarus_lang.parse(source), freeway_vocabulary(), []
        for _ in range(3):  # the fastest of three: a collection of the suite's garbage can land in any one
            started = time.process_time()
            icarus_lang.check(program, vocabulary)
            times.append(time.process_time() - started)
        return min(times)

    small, large = cpu(200), cpu(1600)  # 1,600 plans: 14,400 tokens, within the limit
    assert large < 8 * small * 3, (small, large)  # 8 times the plans: quadratic would be 64 times


@pytest.mark.parametrize("before, cells", [("日本語", 6), ("e\u0301te", 3), ("plain", 5)])
def test_the_caret_stands_under_its_character_as_a_terminal_draws_the_line(before, cells):
    # A wide character takes two cells and a combining accent none: the caret counts cells, the column characters.
    line = f'"{before}" = bogus()'
    column = line.index("bogus") + 1
    _, quoted, caret = Diagnostic("error", "e", Span("f", 1, column, 1, column + 5), line).render().splitlines()
    assert caret.split("| ", 1)[1] == " " * (cells + 5) + "^" * 5
    assert quoted.split("| ", 1)[1] == line


def test_a_syntax_error_ends_with_its_count_as_check_errors_do(tmp_path):
    plan = tmp_path / "broken.icarus"
    plan.write_text("plan Drive\n")
    result = CliRunner().invoke(cli.main, ["check", str(plan)])
    assert result.exit_code == 1
    assert result.output.splitlines()[0] == f"{plan}:1:6: error: unexpected 'Drive'; expected '('"
    assert result.output.splitlines()[-1] == "1 error"


def test_a_runtime_error_quotes_its_line_of_the_plan_file(tmp_path):
    plan = tmp_path / "div0.icarus"
    plan.write_text("Drive ()\n  :requires [ bind (?x, 1 / 0) ]\n  :means [ cruise() ]\n")
    result = CliRunner().invoke(cli.main, ["run", str(plan), "--cycles", "3"])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert result.output.splitlines()[-4:] == [
        f"{plan}:2:25: error: in plan Drive: division by zero",
        " 2 |   :requires [ bind (?x, 1 / 0) ]",
        "   |                         ^^^^^",
        "  in Drive()"]
    plan.write_bytes(b"\xff")  # gone, or not text, by the time the error is shown: the message alone
    from icarus_lang.errors import IcarusRuntimeError

    error = IcarusRuntimeError("division by zero", "Drive", Span(str(plan), 2, 25, 2, 30), (("Drive", (), None),))
    assert cli.app._runtime_diagnostic(error) is None and str(error).startswith(f"{plan}:2:25: in plan Drive:")


def test_a_runtime_error_in_training_quotes_its_line_and_says_what_was_kept(tmp_path):
    plan = tmp_path / "div0.icarus"
    plan.write_text("Drive ()\n  :requires [ bind (?x, 1 / 0) ]\n  :means [ cruise() ]\n")
    reward = tmp_path / "safe.toml"
    reward.write_text('name = "safe"\n[weights]\ncollision = -1.0\n')
    result = CliRunner().invoke(cli.main, ["train", str(plan), "--reward", str(reward), "--iterations", "50",
                                           "--out", str(tmp_path / "m.json")])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert result.output.splitlines()[-5:] == [
        f"{plan}:2:25: error: in plan Drive: division by zero",
        " 2 |   :requires [ bind (?x, 1 / 0) ]",
        "   |                         ^^^^^",
        "  in Drive()",
        "error: training stopped at cycle 0: no model was saved"]
