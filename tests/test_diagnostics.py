"""Training diagnostics: counts against independent counts, flips on a case whose answer is known, files, CLI."""

from __future__ import annotations

import dataclasses
import json
import random
from pathlib import Path

import numpy as np
import pytest
from test_cli import DRIVE, ROOT, icarus

import icarus_lang
from icarus_lang.errors import ConfigError
from icarus_lang.freeway.features import FEATURES
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.train import Training
from icarus_lang.learning import Learner, Schedule, SharshaSettings
from icarus_lang.learning.diagnostics import Diagnostics, DiagnosticsSettings, _Reservoir
from icarus_lang.learning.diagnostics_report import Report, flip_rate, picture, warnings
from icarus_lang.learning.values import Encoding
from icarus_lang.models import diagnostics_paths, load_diagnostics, save_diagnostics, save_model
from icarus_lang.rewards import load_reward

AIRPORT = load_reward(ROOT / "rewards" / "airport.toml", FEATURES)


class Counter(icarus_lang.World):
    """A sensor x running through a fixed cycle of values; actions a(x) and b(), which change nothing."""

    def __init__(self, xs=(1.0, 2.0, 3.0, 4.0)):
        super().__init__()
        self.xs, self.t = xs, 0
        self.add_sensor("x", lambda: self.xs[self.t % len(self.xs)])
        self.add_action("a", arity=1)
        self.add_action("b")

    def advance(self):
        self.t += 1


INVESTIGATE = """
Top ()
  :requires [ bind (?x, x()) ]
  :means [ a(?x) b() ]
"""

# Commit mode: High applies only when x > 2, Low only when x < 4, Any always.
COMMIT = """
Top ()
  :requires [ bind (?x, x()) ]
  :means commit [ High(?x) Low(?x) Any() ]

High (?x)
  :requires [ ?x > 2 ]
  :means [ a(?x) ]

Low (?x)
  :requires [ ?x < 4 ]
  :means [ a(?x) ]

Any ()
  :means [ b() ]
"""


def drive_toy(source: str, settings: SharshaSettings, cycles: int, diagnostics: DiagnosticsSettings,
              window_from: int = 0, on_cycle=None):
    """Train (or just run) a program on the Counter world with the diagnostics as its chooser."""
    world = Counter()
    learner = Learner(settings, seed=3)
    interpreter = icarus_lang.Interpreter(icarus_lang.loads(source, world.vocabulary), world)
    recorder = Diagnostics(learner, interpreter.choice_points.values(), window_from, diagnostics)
    interpreter.chooser = recorder
    reward = None
    for cycle in range(cycles):
        if on_cycle is not None:
            on_cycle(cycle, learner, recorder)
        decision = interpreter.decide()
        learner.observe(decision.stack, reward)
        world.advance()
        reward = world.xs[world.t % 4] if decision.action.name == "a" else 2.5
        recorder.end_cycle(reward)
    return learner, recorder, interpreter


def by_option(report: Report, period: str) -> dict[str, tuple[int, int, int, int]]:
    return {r.option: (r.met, r.applicable, r.greedy, r.exploring) for r in report.choices if r.period == period}


def test_freeway_counts_match_an_independent_count_made_around_the_learner():
    cycles, window = 1500, 600
    training = Training(DRIVE, reward=AIRPORT, freeway=FreewaySettings().with_density("high"), seed=4, cycles=cycles,
                        window=window, diagnostics=DiagnosticsSettings(every=250))
    learner = training.learner
    counts: dict[tuple[str, str], list[int]] = {}
    met: dict[tuple[str, str], int] = {}
    original = learner.choose

    def counting_choose(point, frame, candidates):
        pick = original(point, frame, candidates)
        period = "window" if training.cycle >= cycles - window else "training"
        # The greedy option recomputed from the values themselves, not from what the learner stored.
        values = [learner.value_of(c.frame if c.frame is not None else c.value) for c in candidates]
        greedy = candidates[values.index(max(values))]
        for p in {"training", period}:
            met[(p, point.plan)] = met.get((p, point.plan), 0) + 1
            for c in candidates:
                counts.setdefault((p, c.site.key), [0, 0, 0])[0] += 1
            counts.setdefault((p, pick.site.key), [0, 0, 0])[1 if pick is greedy else 2] += 1
        return pick

    learner.choose = counting_choose
    for _ in range(cycles):
        training.step()
    report = training.report()
    assert sum(met.values()) > 500 and any(c[2] for c in counts.values()), "too few choices for a test"
    for period in ("training", "window"):
        recorded = by_option(report, period)
        for option, (m, applicable, greedy, exploring) in recorded.items():
            point = option.split("/")[0]
            assert m == met.get((period, point), 0), (period, option)
            assert [applicable, greedy, exploring] == counts.get((period, option), [0, 0, 0]), (period, option)
    rows = [r for r in report.choices if r.period == "window"]
    assert {(r.first_cycle, r.last_cycle) for r in rows} == {(cycles - window + 1, cycles)}
    # The learning curve: the rewards the drive received, averaged per 250 cycles.
    assert [r.cycle for r in report.curve] == list(range(250, cycles + 1, 250))
    assert sum(r.mean_reward * r.cycles for r in report.curve) == pytest.approx(training.drive.reward_sum)
    assert sum(r.picks for r in report.curve) == sum(v for (p, _), v in met.items() if p == "training")


def test_commit_mode_counts_greedy_picks_from_what_applied():
    # High applies at x > 2, Low at x < 4, Any always. The test knows what applies, so it knows the greedy pick:
    # the first applicable option in the order of the commit values. The diagnostics see only the options tried:
    # a pick is greedy for them when every option valued above it was tried and did not apply, so where the
    # ranking skipped an option that would not have applied either they count exploring: never fewer than truly.
    settings = SharshaSettings(epsilon=Schedule(0.3, 0.3, shape="constant"))
    applies = {"High": lambda x: x > 2, "Low": lambda x: x < 4, "Any": lambda x: True}
    expected, truth = {}, {}

    def record(cycle, learner, recorder):
        if cycle:
            return
        original = learner.rank

        def rank(point, frame, candidates):
            order = original(point, frame, candidates)
            x = frame.bindings["?x"]
            values = [learner._commit_value(frame, c) for c in candidates]
            by_value = sorted(range(len(candidates)), key=lambda i: -values[i])
            greedy = next(candidates[i].site.callee for i in by_value if applies[candidates[i].site.callee](x))
            names = [c.site.callee for c in order]
            taken = next(name for name in names if applies[name](x))
            tried = names[:names.index(taken) + 1]
            for name in names:
                expected.setdefault(name, [0, 0, 0])[0] += name in tried and applies[name](x)
                truth.setdefault(name, [0, 0, 0])[0] += name in tried and applies[name](x)
            ahead = [candidates[i].site.callee for i in by_value]
            ahead = ahead[:ahead.index(taken)]
            expected[taken][1 if all(name in tried for name in ahead) else 2] += 1
            truth[taken][1 if taken == greedy else 2] += 1
            return order

        learner.rank = rank

    _, recorder, _ = drive_toy(COMMIT, settings, 400, DiagnosticsSettings(every=100), on_cycle=record)
    got = {option.split(":")[1]: list(counts[1:]) for option, counts in by_option(recorder.report(), "training").items()}
    assert got == expected
    assert expected["Any"][0] < 400  # options not tried are not counted as applicable
    assert all(got[name][2] >= truth[name][2] and sum(got[name]) == sum(truth[name]) for name in got)
    assert sum(row[2] for row in truth.values()) > 0 and got != truth  # the test saw both kinds of pick


def test_flips_on_a_hand_made_case():
    # a(?x) is valued x, b() 2.5: greedy is a at x = 3, 4 and b at 1, 2. After the first evaluation b's value is
    # raised to 3.5, which turns exactly the situations with x = 3 to b; nothing changes afterwards.
    settings = SharshaSettings(learn=False, exploration="greedy", normalize=False)
    every = 8

    def set_weights(cycle, learner, recorder):
        for key, vf in learner.functions.items():  # features: a: bias, ?x, a's argument; b: bias, ?x
            callee = key.split(">")[-1].split("@")[0]
            if callee == "a":
                vf.weights = [0.0, 0.0, 1.0]
            elif callee == "b":
                vf.weights = [2.5 if cycle < every else 3.5, 0.0]

    _, recorder, _ = drive_toy(INVESTIGATE, settings, 3 * every, DiagnosticsSettings(every=every, sample=100),
                               window_from=every, on_cycle=set_weights)
    report = recorder.report()
    first, second = report.flips
    # The first comparison (cycles 8 -> 16) holds the 8 situations met by cycle 8: two of them had x = 3.
    assert (first.cycle, first.compared, first.flipped) == (2 * every, every, 2)
    assert (second.cycle, second.compared, second.flipped) == (3 * every, 2 * every, 0)
    assert first.window == second.window == 1
    assert flip_rate(report, "Top") == (pytest.approx(2 / (3 * every)), 2)


def test_diagnostics_leave_training_unchanged_and_value_situations_as_the_learner_does():
    def train(diagnostics):
        training = Training(DRIVE, reward=AIRPORT, freeway=FreewaySettings().with_density("high"), seed=5, cycles=1200,
                            window=400, diagnostics=diagnostics)
        for _ in range(1200):
            training.step()
        return training

    plain, observed = train(None), train(DiagnosticsSettings(every=300, sample=50))
    # Before folding the traces: the sample is valued with the weights as Learner.value applies them.
    recorder, learner = observed.diagnostics, observed.learner
    for state in recorder._points.values():
        situations = state.reservoir.items
        if not situations:
            continue
        picks = recorder.greedy_picks(situations, recorder.weights)
        for situation, pick in zip(situations, picks):
            values = {}
            for option, key, x in situation.options:
                encoding = Encoding(learner.functions[key], x)
                encoding.x = x
                values[option] = learner.value(encoding)
            assert max(values, key=lambda o: (values[o], -o)) == pick
    assert json.dumps(plain.model().to_json()) == json.dumps(observed.model().to_json())


def test_the_reservoir_is_a_uniform_sample():
    n, size, trials = 1000, 50, 400
    inclusions = np.zeros(10)
    rng = random.Random(11)
    for _ in range(trials):
        reservoir = _Reservoir(size, rng)
        for item in range(1, n + 1):
            reservoir.seen = item
            if item == reservoir.due:
                reservoir.put(item)
        assert len(set(reservoir.items)) == size
        np.add.at(inclusions, (np.array(reservoir.items) - 1) // (n // 10), 1)
    expected = trials * size / 10
    assert np.all(np.abs(inclusions - expected) < 0.1 * expected), inclusions


@pytest.fixture(scope="module")
def small_report():
    training = Training(DRIVE, reward=AIRPORT, freeway=FreewaySettings().with_density("high"), seed=2, cycles=900,
                        window=300, diagnostics=DiagnosticsSettings(every=200, sample=40))
    for _ in range(900):
        training.step()
    return training.model(), training.report()


def test_the_csv_files_and_picture_are_written_beside_the_model_and_read_back(small_report, tmp_path):
    model, report = small_report
    path = tmp_path / "m" / "airport.json"
    assert load_diagnostics(path) is None  # a model without diagnostics still loads, and has none
    save_model(model, path)
    written = save_diagnostics(report, path, picture(report, "airport"))
    paths = diagnostics_paths(path)
    assert sorted(written) == sorted(paths.values()) and all(p.parent == path.parent for p in written)
    assert load_diagnostics(path) == report
    assert not list(path.parent.glob(".*.tmp"))
    import matplotlib.image

    image = matplotlib.image.imread(paths["picture"])
    assert image.shape[0] > 400 and image.shape[1] > 600 and image.std() > 0  # drawn, not blank
    assert paths["curve"].read_text().splitlines()[0] == "cycle,cycles,mean_reward,mean_abs_td_error,picks,exploring"


def test_malformed_diagnostics_name_the_file_line_and_column(small_report, tmp_path):
    _, report = small_report
    path = tmp_path / "airport.json"
    save_diagnostics(report, path)
    choices = diagnostics_paths(path)["choices"]
    lines = choices.read_text().splitlines()
    cells = lines[2].split(",")
    cells[5] = "many"  # the met column
    lines[2] = ",".join(cells)
    choices.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError) as error:
        load_diagnostics(path)
    assert str(choices) in str(error.value) and "line 3" in str(error.value) and "met" in str(error.value)


def test_warnings_for_rare_choice_points_and_untried_options(small_report):
    _, report = small_report
    rows = [r for r in report.choices if r.period == "training"]
    met = {r.choice_point: r.met for r in rows}
    assert any(met.values())
    found = warnings(report, min_met=max(met.values()) + 1)
    for point, m in met.items():
        expected = f"choice point {point} was met {m:,} times" if m else f"choice point {point} never came up"
        assert any(w.startswith(expected) for w in found), (point, found)
    assert not any("was met" in w for w in warnings(report, min_met=0))
    for row in rows:
        untried = row.met > 0 and row.greedy + row.exploring == 0
        assert any(w.startswith(f"option {row.option} was never chosen") for w in found) == untried
    tried = next(r for r in rows if r.greedy + r.exploring)
    edited = dataclasses.replace(report, choices=[dataclasses.replace(r, greedy=0, exploring=0) if r is tried else r
                                                  for r in report.choices])
    assert f"option {tried.option} was never chosen in training (it applied {tried.applicable:,} times): " \
        "its value is untrained" in warnings(edited, 0)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    folder = tmp_path_factory.mktemp("diagnostics")
    model = folder / "models" / "airport.json"
    result = icarus("train", str(DRIVE), "--reward", str(ROOT / "rewards" / "airport.toml"), "--iterations", "1500",
                    "--window", "500", "--seed", "1", "--density", "high", "--out", str(model), "--min-met", "100000",
                    cwd=folder)
    return folder, model, result


def test_train_prints_the_summary_and_warns_and_saves_the_files(trained):
    folder, model, result = trained
    assert result.returncode == 0, result.stderr
    report = load_diagnostics(model)
    assert report is not None and report.cycles == 1500
    assert "choices: training / final window (cycles 1,001-1,500)" in result.stdout
    assert "learning curve, first and last of 2 points (cycles 1-1,000 -> 1,001-1,500)" in result.stdout
    for row in report.choices:
        if row.period == "training" and row.met:
            assert f"choice point {row.choice_point} was met {row.met:,} times in training, fewer than 100,000" \
                in " ".join(result.stderr.split())
    assert diagnostics_paths(model)["picture"].stat().st_size > 10_000


def show(model: Path):
    """``icarus show DRIVE --model MODEL`` in this process (a new one per call would cost seconds)."""
    from click.testing import CliRunner

    from icarus_lang import cli

    return CliRunner().invoke(cli.main, ["show", str(DRIVE), "--model", str(model)], env={"COLUMNS": "200"})


def test_show_model_reads_the_diagnostics_beside_it(trained, tmp_path):
    folder, model, _ = trained
    report = load_diagnostics(model)
    shown = show(model)
    assert shown.exit_code == 0, shown.output
    busiest = max((r for r in report.choices if r.period == "training"), key=lambda r: r.greedy)
    window = next(r for r in report.choices if r.period == "window" and r.option == busiest.option)
    line = next(line for line in shown.stdout.splitlines() if busiest.option.split("/")[1] in line and "/" in line)
    assert f"{busiest.greedy:,} / {window.greedy:,}" in line
    # Without the files beside it, the model still shows, and says it has none.
    alone = tmp_path / "alone.json"
    alone.write_bytes(model.read_bytes())
    shown = show(alone)
    assert shown.exit_code == 0 and "no training diagnostics beside" in shown.stdout
    # Files of another training are not passed off as this model's.
    for name, path in diagnostics_paths(model).items():
        if name != "picture":
            diagnostics_paths(alone)[name].write_text(path.read_text().replace(",1500,", ",1499,"))
    shown = show(alone)
    assert shown.exit_code == 0 and "belong to another training" in " ".join(shown.stderr.split())
    assert "choices: training" not in shown.stdout


def test_check_does_not_import_matplotlib(tmp_path):
    import subprocess
    import sys

    code = ("import sys; from icarus_lang import cli; from click.testing import CliRunner; "
            f"r = CliRunner().invoke(cli.main, ['check', {str(DRIVE)!r}]); "
            "assert r.exit_code == 0, r.output; print('matplotlib' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=Path(ROOT))
    assert result.stdout.strip() == "False", result.stderr


def test_the_example_in_docs_learning_runs_in_a_world_of_its_own():
    import re
    import subprocess
    import sys

    text = (ROOT / "docs" / "learning.md").read_text(encoding="utf-8")
    code = re.search(r"<!-- diagnostics-example -->\s*```python\n(.*?)```", text, re.S).group(1)
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    rows, found = result.stdout.splitlines()
    assert "Thermostat/0:heat" in rows and "Thermostat/1:wait" in rows and found == "[]"


def test_a_learning_curve_of_one_point_says_so(trained):
    from icarus_lang.display import learning_curve

    _, model, _ = trained
    report = load_diagnostics(model)
    one = dataclasses.replace(report, curve=report.curve[:1])
    text = learning_curve(one).plain
    assert text.startswith("learning curve, one point (cycles 1-1,000): mean reward ") and "->" not in text
    assert learning_curve(report).plain.startswith("learning curve, first and last of 2 points")
