"""Interruption and output off a terminal: real processes are interrupted or killed, then checked for leftovers."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import time
from pathlib import Path

import pytest
from test_cli import ROOT, icarus, icarus_command

linux_only = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads processes from /proc")


def environment(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "COLUMNS")}
    return {**env, **extra}


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([icarus_command(), *args], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=environment())


def children(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def alive(pid: int) -> bool:
    """Running (a zombie waiting for a reaper has exited)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def wait_for(condition, seconds: float, what: str):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    pytest.fail(f"timed out waiting for {what}")


def experiment_args(out: Path, runs: int) -> list[str]:
    return ["experiment", "--drivers", "safe", "--runs", str(runs), "--cycles", "2000", "--window", "100",
            "--densities", "low", "--no-road-rage", "--workers", "2", "--out", str(out)]


@linux_only
def test_ctrl_c_on_a_local_pool_drops_the_queued_runs_at_once_and_keeps_only_finished_ones(tmp_path):
    # The reproducer: runs on 2 workers, Ctrl-C after the first; it used to run every queued run, then drop it.
    out = tmp_path / "stopped"
    process = start(*experiment_args(out, 24))
    saved = wait_for(lambda: list((out / "runs").rglob("*.json")), 60, "a first finished run")
    workers = children(process.pid)
    assert len(workers) == 2
    interrupted = time.monotonic()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    stopping = time.monotonic() - interrupted
    assert process.returncode == 130 and "Traceback" not in err and "interrupted" in err
    assert stopping < 4.0  # a run takes 1-2 s here: the 22 or so still queued would take 11 s or more
    kept = list((out / "runs").rglob("*.json"))
    assert len(saved) <= len(kept) <= len(saved) + 2  # at most the two running then finished meanwhile
    for path in kept:  # only whole runs
        assert json.loads(path.read_text())["metrics"]["cycles"] == 100
    assert not list(out.rglob("*.tmp"))
    assert not [pid for pid in workers if alive(pid)]


def _hold_a_temporary_folder(job, root):
    """A run that holds a temporary folder until it is stopped, as a SUMO world's start holds its files."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="icarus-held-", dir=root):
        Path(root, "started").write_text("")
        time.sleep(60)


@linux_only
def test_a_pool_worker_stopped_mid_run_exits_at_once_and_its_with_blocks_clean_up(tmp_path):
    from concurrent.futures import ProcessPoolExecutor

    from icarus_lang.experiments.runner import _guarded, _stop, _worker_start

    pool = ProcessPoolExecutor(max_workers=2, initializer=_worker_start, initargs=(os.getpid(),))
    pool.submit(_guarded, None, str(tmp_path), _hold_a_temporary_folder)
    wait_for(lambda: (tmp_path / "started").exists() and list(tmp_path.glob("icarus-held-*")), 30, "the run's folder")
    stopping = time.monotonic()
    _stop(pool)  # one worker in the run, the other idle: both terminated
    assert time.monotonic() - stopping < 3.0  # each exited on SIGTERM, neither waited for the 5 s kill
    assert not list(tmp_path.glob("icarus-held-*"))


@linux_only
def test_kill_9_of_an_experiment_leaves_no_pool_worker_behind(tmp_path):
    process = start(*experiment_args(tmp_path / "killed", 4))
    workers = wait_for(lambda: len(children(process.pid)) == 2 and children(process.pid), 30, "two pool workers")
    time.sleep(0.5)  # into their first runs
    process.kill()
    process.wait(timeout=10)
    wait_for(lambda: not [pid for pid in workers if alive(pid)], 5, "the orphaned workers to exit")


def trials(out: Path) -> list[tuple[int, str, dict]]:
    """(number, state, params) of every trial in the study, from its database."""
    with sqlite3.connect(out / "study.db") as db:
        rows = db.execute("SELECT trial_id, number, state FROM trials ORDER BY number").fetchall()
        params = {}
        for trial_id, name, value in db.execute("SELECT trial_id, param_name, param_value FROM trial_params"):
            params.setdefault(trial_id, {})[name] = value
    return [(number, state, params.get(trial_id, {})) for trial_id, number, state in rows]


@linux_only
def test_a_search_killed_mid_batch_resumes_with_the_uninterrupted_proposals(tmp_path):
    pytest.importorskip("optuna")
    space = str(ROOT / "rewards" / "search" / "road-rage.toml")
    args = ["--trials", "4", "--runs", "1", "--cycles", "100", "--window", "50", "--workers", "2"]
    whole = icarus("search", space, *args, "--out", str(tmp_path / "whole"), cwd=ROOT)
    assert whole.returncode == 0, whole.stderr
    expected = [params for _, state, params in trials(tmp_path / "whole") if state == "COMPLETE"]
    assert len(expected) == 4 and len({json.dumps(p, sort_keys=True) for p in expected}) == 4

    out = tmp_path / "killed"
    process = start("search", space, *args, "--out", str(out))
    second_batch = lambda: (out / "tables" / "trial-0003.toml").exists() and len(children(process.pid)) == 2  # noqa: E731
    wait_for(second_batch, 60, "the second batch of trials to start")
    workers = children(process.pid)
    process.kill()
    process.wait(timeout=10)
    wait_for(lambda: not [pid for pid in workers if alive(pid)], 5, "the orphaned workers to exit")
    assert [state for _, state, _ in trials(out)] == ["COMPLETE", "COMPLETE", "RUNNING", "RUNNING"]

    resumed = icarus("search", space, *args, "--out", str(out), cwd=ROOT)
    assert resumed.returncode == 0, resumed.stderr
    after = trials(out)
    assert [state for _, state, _ in after] == ["COMPLETE", "COMPLETE", "FAIL", "FAIL", "COMPLETE", "COMPLETE"]
    # The resumed search proposes what the uninterrupted one did, the killed trials' tables first:
    # neither the first batch again (a sampler seeded once per process) nor something new.
    assert [params for _, state, params in after if state == "COMPLETE"] == expected
    assert len(json.loads((out / "trials.json").read_text())) == 4


def test_train_off_a_terminal_prints_plain_progress_lines_with_the_mean_reward(tmp_path):
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward

    result = icarus("train", "plans/drive.icarus", "--reward", "rewards/safe.toml", "--iterations", "1000",
                    "--window", "500", "--out", str(tmp_path / "m.json"), cwd=ROOT)
    assert result.returncode == 0, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith("training ")]
    assert [line.split(":")[1].split("(")[0].strip() for line in lines] == ["cycle 500/1,000", "cycle 1,000/1,000"]
    assert all(" cycles/s" in line for line in lines)
    # The mean reward printed is the mean over the cycles since the previous line, as trained here.
    training = Training(ROOT / "plans/drive.icarus", reward=load_reward(ROOT / "rewards/safe.toml", FEATURES),
                        freeway=FreewaySettings().with_density("low"), seed=0, cycles=1000, window=500)
    rewards = []
    for _ in range(1000):
        training.step()
        rewards.append(training.drive.reward)
    shown = [float(line.rsplit("mean reward", 1)[1]) for line in lines]
    assert shown == [round(sum(rewards[:500]) / 500, 3), round(sum(rewards[500:]) / 500, 3)]
    # 1,000 cycles end inside the exploration schedule (to 12,000): said, not silently measured.
    assert "warning: exploration" in result.stderr and "ends at cycle 12,000" in result.stderr


def on_terminal(args: list[str], cwd: Path, interrupt_when: bytes | None = None) -> tuple[int, str]:
    """Run icarus with a pseudo-terminal as stdout and stderr (Ctrl-C once it drew ``interrupt_when``).

    Returns the exit code and what it drew.
    """
    import pty
    import select

    leader, follower = pty.openpty()
    process = subprocess.Popen([icarus_command(), *args], cwd=cwd, stdout=follower, stderr=follower,
                               env=environment(COLUMNS="120"))
    os.close(follower)
    drawn = b""
    deadline = time.monotonic() + 300
    while True:
        if time.monotonic() > deadline:  # fail, not hang, if the command never ends
            process.kill()
            raise AssertionError(f"icarus {' '.join(args)} still running after 300 s; it drew: {drawn[-2000:]!r}")
        if interrupt_when is not None and interrupt_when in drawn:
            process.send_signal(signal.SIGINT)
            interrupt_when = None
        if not select.select([leader], [], [], 0.1)[0]:
            if process.poll() is not None:
                break
            continue
        try:
            chunk = os.read(leader, 65536)
        except OSError:  # the terminal closed: the command ended
            break
        if not chunk:
            break
        drawn += chunk
    os.close(leader)
    return process.wait(timeout=30), drawn.decode("utf-8", "replace")


def test_watch_off_a_terminal_refuses_clearly():
    refused = icarus("run", "plans/drive.icarus", "--watch", "--cycles", "5", cwd=ROOT)
    assert refused.returncode == 2 and "--watch draws a live view and needs a terminal" in refused.stderr
    assert "Traceback" not in refused.stderr and refused.stdout == ""


def test_piped_tables_keep_their_full_width(tmp_path):
    from icarus_lang.freeway.features import METRICS

    result = subprocess.run([icarus_command(), "run", "plans/drive.icarus", "--cycles", "50"], cwd=ROOT,
                            capture_output=True, text=True, env=environment(), timeout=60)
    assert result.returncode == 0, result.stderr
    assert "…" not in result.stdout
    rows = {line.split("│")[1].strip(): line.split("│")[3].strip() for line in result.stdout.splitlines()
            if line.startswith("│")}
    assert rows == dict(METRICS)  # every definition whole on its row, none wrapped or cut at 80 columns
    narrow = subprocess.run([icarus_command(), "run", "plans/drive.icarus", "--cycles", "50"], cwd=ROOT,
                            capture_output=True, text=True, env=environment(COLUMNS="60"), timeout=60)
    assert max(len(line) for line in narrow.stdout.splitlines()) <= 60  # an explicit COLUMNS still rules


@pytest.mark.parametrize("cycles, window, start, warned", [
    (32_000, 20_000, 0, False),  # the paper's protocol: the window starts at 12,000, as exploration ends
    (32_000, 20_001, 0, True),
    (16_000, 10_000, 0, True),  # window from cycle 6,000
    (4_000, 1_000, 0, True),  # ends exploring
    (4_000, 1_000, 16_000, False),  # resumed after 16,000 cycles: exploration is over
    (4_000, 2_000, 9_000, True),  # resumed at 9,000: the window starts at 11,000
    (4_000, 1_000, 9_000, False),  # ... and this one at 12,000
])
def test_the_exploration_warning_compares_the_window_with_the_schedule(cycles, window, start, warned):
    from icarus_lang.experiments.runner import exploration_warning
    from icarus_lang.learning.settings import SharshaSettings

    learner = SharshaSettings()
    assert learner.epsilon.cycles == 12_000 and learner.epsilon.end == 0
    measured_from = start + cycles - window
    assert (exploration_warning(learner, cycles, window, start) is not None) is warned
    assert warned is (measured_from < 12_000)


def test_no_exploration_warning_without_exploration_that_ends():
    import dataclasses

    from icarus_lang.experiments.runner import exploration_warning
    from icarus_lang.learning.settings import Schedule, SharshaSettings

    assert exploration_warning(SharshaSettings(exploration="greedy"), 100, 50) is None
    assert exploration_warning(SharshaSettings(learn=False), 100, 50) is None
    assert exploration_warning(SharshaSettings(epsilon=Schedule(0.1, 0.1, shape="constant")), 100, 50) is None
    short = dataclasses.replace(SharshaSettings(), epsilon=Schedule(0.2, 0.0, cycles=50))
    assert exploration_warning(short, 100, 50) is None and exploration_warning(short, 100, 51) is not None


def test_ray_workers_running_other_code_than_the_command_are_refused(tmp_path, monkeypatch):
    # The reproducer: the workers import icarus_lang from the folder Ray starts in (here a stale checkout,
    # one comment apart), the driver from its install; nothing noticed. Now the first result is refused.
    ray = pytest.importorskip("ray")
    import shutil

    from icarus_lang.errors import IcarusError
    from icarus_lang.experiments.protocol import ProtocolSettings
    from icarus_lang.experiments.runner import code_identity, package_digest, run_jobs

    stale = tmp_path / "checkout"
    shutil.copytree(ROOT / "icarus_lang", stale / "icarus_lang", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "grammar", stale / "grammar")
    with (stale / "icarus_lang" / "rewards.py").open("a") as file:
        file.write("# edited after the install\n")
    grammar = (ROOT / "grammar" / "icarus.lark").read_text(encoding="utf-8")
    assert package_digest(stale / "icarus_lang", grammar) != code_identity()["digest"]
    assert package_digest(ROOT / "icarus_lang", grammar) == code_identity()["digest"]

    job = ProtocolSettings(drivers=("safe",), runs=1, cycles=20, window=10, densities=("low",),
                           road_rage=False).jobs()[0]
    monkeypatch.chdir(stale)  # enough today for Ray workers to import it; PYTHONPATH makes sure
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": str(stale)}})
    try:
        with pytest.raises(IcarusError, match="the Ray workers run other icarus_lang code"):
            run_jobs([job], tmp_path / "out", str(ROOT), backend="ray")
    finally:
        ray.shutdown()
    assert not list((tmp_path / "out").rglob("*.json"))  # nothing made by the stale code was kept


def test_a_ray_search_starts_ray_once_and_sizes_its_batches_by_the_cluster(tmp_path, monkeypatch):
    # The reproducer: a search on Ray started and stopped a Ray instance for every batch, and sized
    # its batches by the local core count. Here the cluster has 3 CPUs, a core count no machine here has.
    ray = pytest.importorskip("ray")
    pytest.importorskip("optuna")
    from icarus_lang.experiments import search

    started, batches, real_init = [], [], ray.init

    def init(**options):
        started.append(options)
        return real_init(**options, num_cpus=3)

    def run_jobs(jobs, *args, **kwargs):
        batches.append((len(jobs), ray.is_initialized()))
        return real_run_jobs(jobs, *args, **kwargs)

    real_run_jobs = search.run_jobs
    monkeypatch.setattr(ray, "init", init)
    monkeypatch.setattr(search, "run_jobs", run_jobs)
    monkeypatch.chdir(ROOT)
    space = search.load_space(ROOT / "rewards" / "search" / "road-rage.toml")
    assert os.cpu_count() != 3
    result = search.run_search(space, tmp_path / "s", trials=4, runs=1, cycles=60, window=30, seed=0, workers=None,
                               backend="ray")
    assert len(started) == 1 and not ray.is_initialized()  # started once, and stopped at the end
    assert batches == [(2, True), (3, True), (1, True)]  # the must_beat policies' runs (one a seed), then trials
    assert result["trials"] == 4


@pytest.mark.parametrize("width", [40, 63, 64, 80, 100, 140])
def test_the_progress_bar_keeps_the_rate_and_the_mean_reward_whole_on_a_narrow_terminal(monkeypatch, width):
    import io

    from rich.console import Console

    from icarus_lang.cli import progress as shown

    monkeypatch.setattr(shown, "errors", Console(file=io.StringIO(), width=width, force_terminal=True,
                                                  color_system=None))
    bar = shown.progress()
    bar.add_task("training safe driver", total=32_000, completed=7_253, rate="7,253 cycles/s  mean reward -0.107")
    line = Console(file=io.StringIO(), width=width, force_terminal=True, color_system=None)
    line.print(bar.make_tasks_table(bar.tasks))
    text = line.file.getvalue()
    assert "7,253 cycles/s  mean reward -0.107" in text and "…" not in text and ("23%" in text or "7253/32000" in text)
    assert ("training safe driver" in text) == (width >= 64)  # below, the name goes first: the command says it
    named = shown.progress(named=True)  # several short tasks one after another (train --against) keep theirs
    named.add_task("driving prefer-2", total=32_000, completed=7_253, rate="")
    line = Console(file=io.StringIO(), width=width, force_terminal=True, color_system=None)
    line.print(named.make_tasks_table(named.tasks))
    assert "driving prefer-2" in line.file.getvalue() and "…" not in line.file.getvalue()


def _parent_of_the_worker(job, root):
    return {"parent": os.getppid(), "worker": os.getpid()}


@linux_only
def test_pool_workers_are_children_of_the_command_whatever_the_pythons_default(tmp_path):
    """So the CPU time a command reports (os.times' children) counts them: under forkserver, Python 3.14's
    default start method, they would be the fork server's children and their CPU time would go uncounted."""
    from icarus_lang.experiments.protocol import ProtocolSettings
    from icarus_lang.experiments.runner import run_local

    jobs = ProtocolSettings(drivers=("safe",), runs=2, cycles=10, window=10, densities=("low",), road_rage=False,
                            fixed_policies=False).jobs()
    found = []
    run_local(jobs, str(tmp_path), 2, lambda job, result, failure: found.append(result or failure),
              _parent_of_the_worker)
    assert [r["parent"] for r in found] == [os.getpid()] * 2 and len({r["worker"] for r in found}) >= 1


def test_the_progress_bar_prints_a_task_as_written_not_as_markup_or_emoji(monkeypatch):
    import io

    from rich.console import Console

    from icarus_lang.cli import progress as shown

    monkeypatch.setattr(shown, "errors", Console(file=io.StringIO(), width=140, force_terminal=True,
                                                  color_system=None))
    bar = shown.progress()
    bar.add_task("experiment in worlds/:smile:/w.py:make [b]x[/b]", total=10, rate="")
    line = Console(file=io.StringIO(), width=140, force_terminal=True, color_system=None)
    line.print(bar.make_tasks_table(bar.tasks))
    assert "experiment in worlds/:smile:/w.py:make [b]x[/b]" in line.file.getvalue()
