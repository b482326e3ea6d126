"""Experiments: claims on synthetic results, and small experiments end to end (files, figures, resume)."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from test_cli import ROOT, icarus

from icarus_lang.experiments.claims import evaluate, spearman
from icarus_lang.experiments.protocol import ProtocolSettings
from icarus_lang.experiments.runner import run_jobs
from icarus_lang.experiments.summary import mean_ci
from icarus_lang.settings import load_settings

OUTSIDE = Path("/work/shared/tools")
METRICS = ("speed_deviation", "following_distance", "lane_changes", "speed_changes", "cutoffs",
           "lane_left", "lane_center", "lane_right")


def cells(**values):
    return {k: {"mean": float(v), "ci95": 0.1, "n": 10} for k, v in values.items()}


def paper_like(scale_high: float = 1.0) -> dict:
    """A summary in which every claim of the paper holds."""
    low = {
        "airport": cells(speed_deviation=1, following_distance=150, lane_changes=90, speed_changes=40, cutoffs=5,
                         lane_left=.4, lane_center=.4, lane_right=.2),
        "safe": cells(speed_deviation=6, following_distance=400, lane_changes=50, speed_changes=80, cutoffs=4,
                      lane_left=.3, lane_center=.4, lane_right=.3),
        "goldfish": cells(speed_deviation=3, following_distance=120, lane_changes=5, speed_changes=10, cutoffs=1,
                          lane_left=.3, lane_center=.3, lane_right=.4),
        "reckless": cells(speed_deviation=2, following_distance=200, lane_changes=60, speed_changes=50, cutoffs=12,
                          lane_left=.4, lane_center=.3, lane_right=.3),
        "crowd-lover": cells(speed_deviation=4, following_distance=250, lane_changes=30, speed_changes=30,
                             cutoffs=3, lane_left=.3, lane_center=.4, lane_right=.3),
        "crowd-hater": cells(speed_deviation=5, following_distance=300, lane_changes=40, speed_changes=35,
                             cutoffs=2, lane_left=.2, lane_center=.1, lane_right=.7),
    }
    high = {d: {m: {**c, "mean": c["mean"] * (1.5 if m in ("speed_deviation", "speed_changes") else 0.6)}
                for m, c in cs.items()} for d, cs in low.items()}
    rage = {"road-rage": cells(cutoffs=30, following_distance=60), "reckless": cells(cutoffs=2, following_distance=200)}
    return {"paper": {"low": low, "high": high}, "road-rage": {"low": rage}}


def test_every_claim_holds_on_results_made_to_hold():
    claims = evaluate(paper_like(), total_collisions=0)
    assert len(claims) == 17
    assert all(c.holds is True for c in claims), [(c.statement, c.evidence) for c in claims if not c.holds]


@pytest.mark.parametrize("change, statement", [
    (("low", "goldfish", "speed_deviation", 0.5), "The airport driver has the lowest deviation"),
    (("low", "airport", "speed_deviation", 7), "The safe driver has the highest deviation"),
    (("low", "airport", "following_distance", 500), "The safe driver has the longest following distance"),
    (("low", "safe", "following_distance", 100), "The goldfish driver has the shortest following distance"),
    (("low", "reckless", "lane_changes", 95), "The airport driver makes the most lane changes"),
    (("low", "crowd-lover", "lane_changes", 2), "The goldfish driver makes the fewest lane changes"),
    (("low", "safe", "cutoffs", 0), "The goldfish driver performs the fewest cutoffs"),
    (("low", "airport", "cutoffs", 20), "The reckless teenager performs the most cutoffs"),
    (("low", "crowd-lover", "lane_left", 0.45), "slight preference for the middle lane"),
    (("low", "crowd-hater", "lane_right", 0.45), "strong preference for the right lane"),
])
def test_each_claim_fails_when_its_result_is_changed(change, statement):
    summary = paper_like()
    density, driver, metric, value = change
    summary["paper"][density][driver][metric]["mean"] = value
    claims = {c.statement: c for c in evaluate(summary, 0)}
    (claim,) = [c for s, c in claims.items() if statement in s]
    assert claim.holds is False, claim
    others = [c for c in claims.values() if c is not claim and c.holds is False]
    assert len(others) <= 2  # a change touches its own claim (and at most a related one)


@pytest.mark.parametrize("metric, value, statement", [
    ("following_distance", 1000, "At high density following distances shrink"),
    ("lane_changes", 5000, "At high density there are fewer lane changes"),
])
def test_a_density_shift_fails_when_half_the_drivers_go_the_other_way(metric, value, statement):
    summary = paper_like()
    for driver in ("airport", "safe", "goldfish"):  # three of six: not most
        summary["paper"]["high"][driver][metric]["mean"] = value
    (claim,) = [c for c in evaluate(summary, 0) if statement in c.statement]
    assert claim.holds is False, claim
    assert claim.evidence.startswith("3 of 6 drivers")


def test_orderings_across_densities_and_collisions_and_road_rage():
    summary = paper_like()
    high = summary["paper"]["high"]
    for metric in ("speed_deviation", "following_distance", "lane_changes", "speed_changes", "cutoffs"):
        values = [high[d][metric]["mean"] for d in high]
        for d, v in zip(high, reversed(values)):  # reverse the drivers' order at high density
            high[d][metric]["mean"] = v
    def claim(claims, start):
        (found,) = [c for c in claims if c.statement.startswith(start)]
        return found

    claims = evaluate(summary, 3)
    assert claim(claims, "The behaviour profiles keep their shape").holds is False
    assert claim(claims, "No driver causes a collision").holds is False
    summary = paper_like()
    summary["road-rage"]["low"]["road-rage"]["cutoffs"]["mean"] = 15  # 7.5 times the reckless teenager's 2
    assert claim(evaluate(summary, 0), "The road-rage driver performs").holds is False


@pytest.mark.parametrize("first", ["safe", "goldfish"])
def test_a_tie_at_the_extreme_holds_whichever_driver_is_listed_first(first):
    summary = paper_like()
    low = summary["paper"]["low"]
    low["safe"]["cutoffs"]["mean"] = low["goldfish"]["cutoffs"]["mean"] = 0.0
    summary["paper"]["low"] = {first: low.pop(first), **low}
    (claim,) = [c for c in evaluate(summary, 0) if c.statement.startswith("The goldfish driver performs the fewest")]
    assert claim.holds is True
    assert claim.evidence.endswith("(tied with safe)")


def test_missing_drivers_are_not_measured():
    claims = evaluate({"paper": {"low": {"safe": cells(speed_deviation=1)}}}, None)
    assert all(c.holds is None for c in claims)


def test_statistics():
    mean, ci, n = mean_ci([1.0, 2.0, 3.0, 4.0])
    # t(0.975, 3) = 3.182 from the printed tables; beyond 30 degrees of freedom it is not 1.96: t(0.975, 40) = 2.021
    assert (mean, n) == (2.5, 4) and ci == pytest.approx(3.182 * (1.6666667 ** 0.5) / 2, rel=2e-4)
    values = [float(v % 7) for v in range(41)]
    m = sum(values) / 41
    sd = (sum((v - m) ** 2 for v in values) / 40) ** 0.5
    assert mean_ci(values)[1] == pytest.approx(2.021 * sd / 41 ** 0.5, rel=2e-4)
    assert spearman([1, 2, 3], [10, 20, 30]) == pytest.approx(1.0)
    assert spearman([1, 2, 3], [3, 2, 1]) == pytest.approx(-1.0)
    assert spearman([1, 1, 2], [5, 5, 9]) == pytest.approx(1.0)
    # Ties take their average rank: ranks [1.5, 1.5, 3] against [1, 2, 3] correlate 0.866, not 1.
    assert spearman([1, 1, 2], [1, 2, 3]) == pytest.approx(3 ** 0.5 / 2)


def tiny(tmp_path: Path, name: str) -> list[str]:
    return ["experiment", "--drivers", "safe,crowd-lover", "--runs", "2", "--cycles", "600", "--window", "300",
            "--densities", "low,high", "--out", str(tmp_path / name), "--workers", "2"]


def test_a_small_experiment_end_to_end_is_deterministic_and_resumes(tmp_path):
    first = icarus(*tiny(tmp_path, "a"), cwd=ROOT)
    assert first.returncode == 0, first.stderr
    out = tmp_path / "a"
    for name in ("runs.csv", "runs.json", "summary.csv", "summary.json", "claims.md", "claims.json",
                 "figure3-profile.png", "figure4-lanes.png", "figure5-densities.png", "figure6-road-rage.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    runs = json.loads((out / "runs.json").read_text())
    assert len(runs) == 2 * 2 * 2 + 2 * 2  # drivers x runs x densities, and section 3.5's two drivers
    policies = json.loads((out / "policies.json").read_text())
    assert len(policies) == 2 * 2 * (2 + 1)  # first and random x seeds x (two densities and section 3.5's)
    assert len(list((out / "runs").rglob("*.json"))) == len(runs) + len(policies)
    assert (out / "figure3-profile.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "the paper's claims" in first.stdout and "summary: mean" in first.stdout
    assert "policy quality" in first.stdout and "driver identified from one run" in first.stdout
    rows = list(csv.DictReader(io.StringIO((out / "runs.csv").read_text())))
    assert len(rows) == len(runs) and {r["cycles"] for r in rows} == {"600"} and {r["window"] for r in rows} == {"300"}
    assert not any(r["driver"].startswith("policy-") for r in rows)  # the fixed policies stay out of runs.csv
    report = json.loads((out / "claims.json").read_text())
    # Every claim of the paper's 17 is listed; with two drivers at both densities section 3.4's are not measured
    unmeasured = [c["statement"] for c in report["claims"] if c["section"] == "3.4"
                  and c["holds"] is None and c["evidence"] == "fewer than three drivers were run at both densities"]
    assert len(unmeasured) == 5 and "At high density there are fewer lane changes" in unmeasured
    assert len(report["claims"]) == 17 and {r["driver"] for r in report["policy_quality"]} == {
        "safe", "crowd-lover", "road-rage", "reckless"}
    assert set(report["reliability"]["identification"]) == {"low", "high"}
    markdown = (out / "claims.md").read_text()
    assert "## Policy quality" in markdown and "## Reliability" in markdown
    for tool in ("claims.py", "separability.py"):  # the outside checkers still read runs.csv
        if (OUTSIDE / tool).is_file():
            checked = subprocess.run([sys.executable, str(OUTSIDE / tool), str(out)], capture_output=True, text=True)
            assert checked.returncode == 0 and "Traceback" not in checked.stderr, checked.stderr
    # Same seeds, same numbers, in a fresh folder and with one worker.
    second = icarus(*tiny(tmp_path, "b")[:-2], "--workers", "1", cwd=ROOT)
    assert second.returncode == 0
    strip = lambda rs: [{**r, "seconds": 0} for r in rs]  # noqa: E731 - wall time differs
    assert strip(json.loads((tmp_path / "b" / "runs.json").read_text())) == strip(runs)
    assert strip(json.loads((tmp_path / "b" / "policies.json").read_text())) == strip(policies)
    for name in ("claims.md", "claims.json"):  # the bootstrap is seeded: the same runs, the same report
        assert (tmp_path / "b" / name).read_text() == (out / name).read_text(), name
    assert (tmp_path / "b" / "summary.csv").read_text().count("\n") == (out / "summary.csv").read_text().count("\n")
    # Rerunning resumes: nothing is run again.
    again = icarus(*tiny(tmp_path, "a"), cwd=ROOT)
    assert again.returncode == 0 and "0 runs made" in again.stdout
    assert f"{len(runs) + len(policies)} reused" in again.stdout


def test_a_failing_run_is_reported_and_the_others_are_saved(tmp_path):
    protocol = ProtocolSettings(drivers=("airport",), runs=2, cycles=200, window=100, densities=("low",),
                                road_rage=False, fixed_policies=False)
    jobs = protocol.jobs()
    jobs.append(dataclasses.replace(jobs[0], seed=99, reward="rewards/no-such-driver.toml"))
    outcome = run_jobs(jobs, tmp_path, str(ROOT), workers=1)
    assert len(outcome.results) == 2 and len(outcome.failures) == 1
    failure = outcome.failures[0]
    assert failure.job.seed == 99 and "no-such-driver" in failure.error


def test_a_saved_run_is_run_again_once_a_file_it_read_has_changed(tmp_path):
    import shutil

    rewards = tmp_path / "rewards"
    rewards.mkdir()
    for driver in ("airport", "safe"):
        shutil.copy(ROOT / "rewards" / f"{driver}.toml", rewards)
    shutil.copytree(ROOT / "plans", tmp_path / "plans")
    protocol = ProtocolSettings(drivers=("airport", "safe"), runs=1, cycles=200, window=100, densities=("low",),
                                road_rage=False, rewards="rewards", fixed_policies=False)
    first = run_jobs(protocol.jobs(), tmp_path / "out", str(tmp_path), workers=1)
    assert first.ran == 2 and not first.failures
    safe = rewards / "safe.toml"
    safe.write_text(safe.read_text().replace("tti-ahead = 0.1", "tti-ahead = 0.5"))
    again = run_jobs(protocol.jobs(), tmp_path / "out", str(tmp_path), workers=1)
    assert (again.ran, again.reused) == (1, 1)  # the edited safe driver only
    (rerun,) = [r for r in again.results if r["job"]["driver"] == "safe"]
    assert rerun["inputs"]["reward"] != [r for r in first.results if r["job"]["driver"] == "safe"][0]["inputs"]["reward"]


def test_a_new_default_setting_in_the_code_also_makes_saved_runs_stale(monkeypatch):
    from icarus_lang import settings
    from icarus_lang.experiments.runner import inputs
    from icarus_lang.learning import SharshaSettings

    job = ProtocolSettings(drivers=("safe",), runs=1, densities=("low",), road_rage=False).jobs()[0]
    before = inputs(job, str(ROOT))
    monkeypatch.setattr(settings, "load_settings", lambda path: settings.Settings(learner=SharshaSettings(gamma=0.9)))
    after = inputs(job, str(ROOT))
    assert after["settings"] != before["settings"]
    assert {k: v for k, v in after.items() if k != "settings"} == {k: v for k, v in before.items() if k != "settings"}


def test_protocol_from_toml(tmp_path):
    path = tmp_path / "e.toml"
    path.write_text('[experiment]\ndrivers = ["safe", "airport"]\nruns = 3\ncycles = 1000\nwindow = 5000\n')
    protocol = load_settings(path).experiment.with_options()
    assert protocol.drivers == ("safe", "airport") and protocol.runs == 3 and protocol.window == 1000
    assert protocol.config == str(path)  # its runs read the same file's [freeway] and [learner] tables
    assert len(protocol.jobs()) == 2 * 3 * 2 + 2 * 3 + 2 * 3 * (2 + 1)  # and first and random on 3 skills x densities
    assert len(protocol.with_options(fixed_policies=False).jobs()) == 2 * 3 * 2 + 2 * 3
    path.write_text('[experiment]\nrun = 3\n')
    result = icarus("experiment", "--config", str(path), cwd=tmp_path)
    assert result.returncode == 1 and "experiment.run: unknown setting" in result.stderr


def test_the_ray_backend_gives_the_local_results(tmp_path):
    pytest.importorskip("ray")
    local = icarus(*tiny(tmp_path, "local")[:-2], "--workers", "2", "--runs", "1", cwd=ROOT)
    distributed = icarus(*tiny(tmp_path, "ray")[:-2], "--backend", "ray", "--runs", "1", cwd=ROOT)
    assert local.returncode == 0 and distributed.returncode == 0, distributed.stderr
    strip = lambda rs: [{**r, "seconds": 0} for r in rs]  # noqa: E731
    assert strip(json.loads((tmp_path / "ray" / "runs.json").read_text())) == \
        strip(json.loads((tmp_path / "local" / "runs.json").read_text()))


def test_reward_search_writes_the_best_table_and_resumes(tmp_path):
    pytest.importorskip("optuna")
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.rewards import load_reward

    out = tmp_path / "search"
    args = ["search", str(ROOT / "rewards" / "search" / "road-rage.toml"), "--runs", "1", "--cycles", "400",
            "--window", "200", "--out", str(out), "--workers", "2"]
    result = icarus(*args, "--trials", "3", cwd=ROOT)
    assert result.returncode == 0, result.stderr
    best = load_reward(out / "best.toml", FEATURES)  # the best table is a reward table users can train with
    space = tomllib.loads((ROOT / "rewards" / "search" / "road-rage.toml").read_text())
    assert set(best.weights) == set(space["search"]["weights"])
    trials = json.loads((out / "trials.json").read_text())
    assert len(trials) == 3
    baseline = trials[0]["weights"]  # the space's baseline table, evaluated first
    assert baseline == load_reward(ROOT / space["search"]["baseline"], FEATURES).weights
    summary = json.loads((out / "best.json").read_text())
    feasible = [t for t in trials if t["shortfall"] < 0]  # the space says must_beat: the best that out-earns them
    best = max(feasible, key=lambda t: t["score"]) if feasible else min(trials, key=lambda t: t["shortfall"])
    assert summary["best"]["trial"] == best["trial"]
    more = icarus(*args, "--trials", "4", cwd=ROOT)
    assert more.returncode == 0 and len(json.loads((out / "trials.json").read_text())) == 4
    # Resuming another protocol in the same folder would reuse runs made for the old one: refused.
    other = icarus(*[a if a != "400" else "500" for a in args], "--trials", "5", cwd=ROOT)
    assert other.returncode == 1 and "different search (changed: cycles)" in other.stderr
    assert "Traceback" not in other.stderr
    renamed = tmp_path / "renamed.toml"  # another space file, another study name, the same folder
    renamed.write_text((ROOT / "rewards" / "search" / "road-rage.toml").read_text().replace(
        'name = "road rage"', 'name = "tailgater"'))
    elsewhere = icarus("search", str(renamed), *args[2:], "--trials", "5", cwd=ROOT)
    assert elsewhere.returncode == 1 and "holds the study 'road rage', not 'tailgater'" in elsewhere.stderr


def test_a_search_that_must_beat_fixed_policies_scores_each_table_against_their_runs(tmp_path):
    pytest.importorskip("optuna")
    space = tmp_path / "space.toml"
    space.write_text('[search]\nname = "cutter"\nplan = "plans/drive-flexible.icarus"\nmust_beat = ["first", "random"]\n'
                     "[search.objective]\ncutoffs = 1.0\n[search.weights]\ncutoff = [0.0, 50.0]\nlane-change = [-20.0, 20.0]\n"
                     "speed-deviation = [-0.5, 0.0]\n")
    out = tmp_path / "search"
    result = icarus("search", str(space), "--runs", "2", "--cycles", "400", "--window", "200", "--out", str(out),
                    "--workers", "2", "--trials", "4", cwd=ROOT)
    assert result.returncode == 0, result.stderr
    runs = [json.loads(p.read_text()) for p in (out / "runs").rglob("*.json")]
    fixed = {policy: [r["feature_means"] for r in runs if r["job"].get("policy") == policy] for policy in ("first", "random")}
    assert [len(v) for v in fixed.values()] == [2, 2]  # one run a seed, shared by every trial
    trials = json.loads((out / "trials.json").read_text())
    for trial in trials:
        mine = [r for r in runs if r["job"]["driver"] == f"trial-{trial['trial']:04d}"]
        trained = sum(r["window_reward"] for r in mine) / 2
        earned = [sum(sum(w * means[f] for f, w in trial["weights"].items()) for means in fixed[p]) / 2 for p in fixed]
        assert trial["rewards"]["trained"] == pytest.approx(trained)
        assert trial["shortfall"] == pytest.approx(max(earned) - trained)
    feasible = [t for t in trials if t["shortfall"] < 0]
    best = json.loads((out / "best.json").read_text())
    expected = max(feasible, key=lambda t: t["score"]) if feasible else min(trials, key=lambda t: t["shortfall"])
    assert best["best"]["trial"] == expected["trial"] and best["feasible"] == len(feasible)
    assert "reward per cycle: trained" in (out / "best.toml").read_text()
    assert ("no trial's trained runs out-earned first, random" in result.stderr) == (not feasible)
    import optuna  # the sampler sees the shortfall as the trial's constraint: above 0 is infeasible
    study = optuna.load_study(study_name="cutter", storage=f"sqlite:///{out / 'study.db'}")
    by_number = {t["trial"]: t["shortfall"] for t in trials}
    for trial in study.trials:
        assert trial.constraints["shortfall"] == pytest.approx(by_number[trial.number], abs=1e-9)
        assert (trial.constraints["shortfall"] > 0) == (by_number[trial.number] >= 0)
    # The same folder with the constraint dropped is another search, and the refusal says what changed.
    space.write_text(space.read_text().replace('must_beat = ["first", "random"]\n', ""))
    other = icarus("search", str(space), "--runs", "2", "--cycles", "400", "--window", "200", "--out", str(out),
                   "--trials", "5", cwd=ROOT)
    assert other.returncode == 1 and "different search (changed: must_beat)" in other.stderr


def test_search_space_errors(tmp_path):
    from icarus_lang.errors import ConfigError
    from icarus_lang.experiments.search import load_space

    path = tmp_path / "s.toml"
    for text, key in [("[search.weights]\nspeed = [0, 1]\n[search.objective]\ncutoffs = 1\n", "search.weights.speed"),
                      ("[search.weights]\ncutoff = [1, 0]\n[search.objective]\ncutoffs = 1\n", "search.weights.cutoff"),
                      ("[search.weights]\ncutoff = [0, 1]\n[search.objective]\ncuts = 1\n", "search.objective.cuts"),
                      ("[search]\nmust_beat = \"first\"\n[search.weights]\ncutoff = [0, 1]\n[search.objective]\ncutoffs = 1\n",
                       "search.must_beat"),
                      ("[search]\nmust_beat = [\"fastest\"]\n[search.weights]\ncutoff = [0, 1]\n[search.objective]\ncutoffs = 1\n",
                       "search.must_beat"),
                      ("[search]\nmust_beat = [\"first\", \"first\"]\n[search.weights]\ncutoff = [0, 1]\n"
                       "[search.objective]\ncutoffs = 1\n", "search.must_beat"),
                      ("[other]\n", "search")]:
        path.write_text(text)
        with pytest.raises(ConfigError) as raised:
            load_space(path)
        assert raised.value.key == key


def test_a_search_refuses_a_must_beat_preference_its_skill_has_no_option_for(tmp_path):
    space = tmp_path / "s.toml"
    space.write_text(f'[search]\nplan = "{ROOT / "plans" / "drive.icarus"}"\nmust_beat = ["prefer-7"]\n'
                     '[search.weights]\ncutoff = [0, 1]\n[search.objective]\ncutoffs = 1\n')
    result = icarus("search", str(space), "--trials", "1", "--runs", "1", "--cycles", "100", "--out",
                    str(tmp_path / "out"), cwd=tmp_path)
    assert result.returncode == 1 and "search.must_beat: prefer-7: the skill's choice points have at most 4" \
        in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()  # refused before any trial


def test_ctrl_c_stops_an_experiment_cleanly_and_keeps_the_saved_runs(tmp_path):
    import os
    import signal
    import subprocess
    import time

    from test_cli import icarus_command

    out = tmp_path / "stopped"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    process = subprocess.Popen([icarus_command(), "experiment", "--drivers", "safe", "--runs", "30", "--cycles", "4000",
                                "--window", "100", "--densities", "low", "--no-road-rage", "--no-fixed-policies", "--workers", "1",
                                "--out", str(out)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env=env)
    deadline = time.monotonic() + 60  # interrupt once a run is saved: a loaded machine may take long to start
    while not list((out / "runs").rglob("*.json")) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in err and "interrupted" in err
    saved = list((out / "runs").rglob("*.json"))
    assert 0 < len(saved) < 30
    for path in saved:  # every saved run is whole
        assert json.loads(path.read_text())["metrics"]["cycles"] == 100  # the window of a whole run


def test_figures_measure_a_metric_the_safe_driver_never_shows_against_the_drivers_mean():
    from icarus_lang.experiments.figures import _ratio, _unit

    low = paper_like()["paper"]["low"]
    assert _unit(low, "cutoffs") == (4.0, False)  # the safe driver's, as in the paper
    low["safe"]["lane_changes"]["mean"] = 0.0  # the safe driver never changes lanes
    unit, of_mean = _unit(low, "lane_changes")
    assert of_mean and unit == pytest.approx((90 + 0 + 5 + 60 + 30 + 40) / 6)
    assert _ratio(low, "airport", "lane_changes", unit) == pytest.approx(90 / unit)
    for driver in low:
        low[driver]["lane_changes"]["mean"] = 0.0
    assert _unit(low, "lane_changes") == (None, True)  # nothing to measure against: the panel stays empty


def test_a_job_is_saved_as_the_plain_dict_saved_results_have_always_held():
    from icarus_lang.experiments.protocol import Job

    trained, fixed = ProtocolSettings(drivers=("safe",), runs=1, densities=("low",), road_rage=False,
                                      policies=("first",)).jobs()
    assert list(trained.to_json().items()) == [
        ("study", "paper"), ("plan", "plans/drive.icarus"), ("reward", "rewards/safe.toml"), ("driver", "safe"),
        ("density", "low"), ("seed", 0), ("cycles", 32_000), ("window", 20_000), ("config", "")]
    assert list(fixed.to_json()) == ["study", "plan", "reward", "driver", "policy", "density", "seed", "cycles",
                                     "window", "config"]
    assert (fixed.to_json()["policy"], fixed.to_json()["reward"]) == ("first", "")
    assert (trained.name, fixed.name) == ("paper/low/safe/seed0", "policies/paper/low/first/seed0")
    assert Job.from_json(fixed.to_json()) == fixed and Job.from_json(trained.to_json()) == trained


@pytest.mark.parametrize("module, key", [("icarus_lang.freeway.world", "freeway_world"),
                                         ("icarus_lang.learning.sharsha", "learner_behaviour"),
                                         ("icarus_lang.interpreter", "interpreter_behaviour")])
def test_saved_runs_are_run_again_when_the_worlds_the_learners_or_the_interpreters_rules_change(
        tmp_path, monkeypatch, module, key):
    import importlib

    rules = importlib.import_module(module)
    protocol = ProtocolSettings(drivers=("safe",), runs=1, cycles=200, window=100, densities=("low",),
                                road_rage=False, fixed_policies=False)
    first = run_jobs(protocol.jobs(), tmp_path, str(ROOT), workers=1)
    assert first.ran == 1 and first.results[0]["inputs"][key] == str(rules.BEHAVIOUR)
    assert run_jobs(protocol.jobs(), tmp_path, str(ROOT), workers=1).reused == 1
    monkeypatch.setattr(rules, "BEHAVIOUR", rules.BEHAVIOUR + 1)  # what a seed gives has changed
    again = run_jobs(protocol.jobs(), tmp_path, str(ROOT), workers=1)
    assert (again.ran, again.reused) == (1, 0)


def test_the_stopwatch_counts_the_cpu_of_finished_workers(tmp_path):
    import re
    from concurrent.futures import ProcessPoolExecutor

    from icarus_lang.cli.progress import Stopwatch

    watch = Stopwatch()
    with ProcessPoolExecutor(max_workers=2) as pool:  # work done only in children, counted once they end
        list(pool.map(_spin, [0.3, 0.3]))
    wall, cpu = map(float, re.fullmatch(r"([\d.,]+) s \(CPU ([\d,]+) s\)", watch.text()).groups())
    assert wall > 0 and cpu >= 0.5  # two workers, 0.3 s of CPU each; rounded to the second


def _spin(seconds: float) -> None:
    import time

    end = time.process_time() + seconds
    while time.process_time() < end:
        pass


def test_a_sumo_ring_of_one_density_refuses_other_densities_and_bad_ones_before_any_run(tmp_path):
    for world, densities, code, says in (("sumo:8", "high", 2, "--world sumo:8 is the ring at low density alone"),
                                         ("sumo:0", None, 1, "--world sumo:0: '0': expected low, high or a density")):
        result = icarus("experiment", "--world", world, *(("--densities", densities) if densities else ()),
                        "--out", str(tmp_path / "out"), cwd=ROOT)
        assert result.returncode == code and says in result.stderr and "Traceback" not in result.stderr, result.stderr
        assert not (tmp_path / "out").exists()


def test_section_3_4_says_which_density_was_not_run():
    summary = {"paper": {"low": {d: {"lane_changes": {"mean": 1.0, "ci95": None}} for d in ("safe", "airport")}}}
    claims = [c for c in evaluate(summary, 0) if c.section == "3.4"]
    assert len(claims) == 5 and all(c.holds is None for c in claims)
    assert all(c.evidence == "section 3.4 compares low and high density, and no high-density runs were made"
               for c in claims)


def test_a_density_has_one_name_so_that_its_runs_are_reported_together(tmp_path):
    from icarus_lang.experiments.protocol import ProtocolSettings, protocol_from_table

    assert ProtocolSettings().with_options(densities=("8", "12.0", "low", "25")).densities == ("low", "12", "high")
    protocol = protocol_from_table({"densities": [8.0, "30"], "road_rage_density": "25"}, "x.toml")
    assert protocol.densities == ("low", "30") and protocol.road_rage_density == "high"


def test_the_runs_made_are_counted_in_words():
    from icarus_lang.cli.progress import run_count

    assert (run_count(0), run_count(1), run_count(1200)) == ("0 runs", "1 run", "1,200 runs")


@pytest.mark.parametrize("table, message", [
    ("seed = -1", "experiment.seed: must not be negative, found -1"),
    ("runs = 0", "experiment.runs: must be at least 1, found 0"),
    ("window = -5", "experiment.window: must be at least 1, found -5"),
    ('drivers = ["safe", "saef"]', "experiment.drivers: no reward table 'saef' in rewards/; did you mean safe?"),
])
def test_an_experiment_table_that_cannot_run_is_an_error_before_any_run(tmp_path, table, message):
    config = tmp_path / "exp.toml"
    config.write_text(f"[experiment]\n{table}\n")
    result = icarus("experiment", "--config", str(config), "--out", str(tmp_path / "out"), cwd=ROOT)
    assert result.returncode == 1 and f"{config}: {message}" in result.stderr, result.stderr
    assert "Traceback" not in result.stderr and not (tmp_path / "out").exists()


def test_a_driver_without_a_reward_table_names_those_there_are(tmp_path):
    result = icarus("experiment", "--drivers", "safe,airprot", "--out", str(tmp_path / "out"), cwd=ROOT)
    assert result.returncode == 2 and not (tmp_path / "out").exists()
    assert "--drivers: no reward table 'airprot' in rewards/; did you mean airport?" in result.stderr
    tables = sorted(p.stem for p in (ROOT / "rewards").glob("*.toml"))
    assert f"(the drivers there: {', '.join(tables)})" in result.stderr


def test_the_ray_backend_without_ray_says_how_to_install_it(tmp_path, monkeypatch):
    from icarus_lang.errors import IcarusError

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError, as where it is not installed
    job = ProtocolSettings(drivers=("safe",), runs=1, cycles=20, window=10, densities=("low",),
                           road_rage=False).jobs()[0]
    with pytest.raises(IcarusError, match=r"the ray backend needs Ray: pip install 'icarus-lang\[ray\]'"):
        run_jobs([job], tmp_path / "out", str(ROOT), backend="ray")


def test_reward_search_without_optuna_says_so_first(tmp_path, monkeypatch):
    from click.testing import CliRunner

    from icarus_lang import cli

    monkeypatch.setitem(sys.modules, "optuna", None)  # import optuna raises ImportError, as where it is not installed
    monkeypatch.chdir(ROOT)
    result = CliRunner().invoke(cli.main, ["search", str(ROOT / "rewards" / "search" / "road-rage.toml"), "--runs",
                                           "1", "--cycles", "400", "--out", str(tmp_path / "search")])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert result.output.strip() == "error: reward search needs Optuna: pip install 'icarus-lang[search]'"


def test_the_default_drivers_without_their_folder_say_where_to_run(tmp_path):
    result = icarus("experiment", "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert result.returncode == 1 and not (tmp_path / "out").exists()
    assert result.stderr.strip() == ("error: the paper's drivers: no folder rewards/ of reward tables here (run from "
                                     "the project's folder, or set experiment.rewards in a --config file)")
    config = tmp_path / "c.toml"
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "safe.toml").write_text((ROOT / "rewards" / "safe.toml").read_text())
    config.write_text(f'[experiment]\nrewards = "{tmp_path / "tables"}"\n')
    result = icarus("experiment", "--config", str(config), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert f"{config}: experiment.rewards: no reward table 'airport' in {tmp_path / 'tables'}/" in result.stderr
    assert "(the drivers there: safe)" in result.stderr
