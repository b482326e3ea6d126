"""``icarus experiment --world sumo``: the paper's protocol, claims and reliability report on SUMO traffic.

Skipped without the ``[sumo]`` extra. The runs are a few hundred cycles, after SUMO's 60 s warm-up.
"""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from test_cli import ROOT, icarus_command

from icarus_lang.errors import ConfigError
from icarus_lang.experiments.protocol import ProtocolSettings, protocol_from_table
from icarus_lang.experiments.summary import METRIC_ORDER

OUTSIDE = Path("/work/shared/tools")
TINY = ["--drivers", "safe,reckless", "--runs", "1", "--cycles", "300", "--window", "200"]


def experiment(*args: str, tmp: Path) -> subprocess.CompletedProcess:
    """``icarus experiment --world ...`` with its temporary files in ``tmp``, to see that none is left there."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(COLUMNS="200", TMPDIR=str(tmp))
    return subprocess.run([icarus_command(), "experiment", *args], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=120)


def test_a_sumo_job_names_its_world_and_a_freeway_job_is_saved_as_before():
    sumo = ProtocolSettings(drivers=("safe",), runs=1, densities=("low",), road_rage=False, world="sumo").jobs()
    assert {job.world for job in sumo} == {"sumo"} and all(job.to_json()["world"] == "sumo" for job in sumo)
    freeway = ProtocolSettings(drivers=("safe",), runs=1, densities=("low",), road_rage=False).jobs()
    assert all("world" not in job.to_json() for job in freeway)
    with pytest.raises(ConfigError, match="unknown world 'carla'"):
        ProtocolSettings().with_options(world="carla")
    assert protocol_from_table({"world": "sumo"}, "x.toml").world == "sumo"
    with pytest.raises(ConfigError, match="unknown world"):
        protocol_from_table({"world": "mars"}, "x.toml")


def test_a_saved_sumo_run_is_stale_once_what_sumo_is_given_changes(monkeypatch):
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.sumo import network

    before = network.setup_digest(FreewaySettings())
    assert network.setup_digest(FreewaySettings()) == before
    monkeypatch.setattr(network, "NETCONVERT_OPTIONS", network.NETCONVERT_OPTIONS[:-1])
    assert network.setup_digest(FreewaySettings()) != before
    monkeypatch.undo()
    monkeypatch.setattr(network, "_routes", lambda s: "<routes/>")
    assert network.setup_digest(FreewaySettings()) != before


def test_the_paper_protocol_on_sumo_end_to_end_on_a_pool_resumes_and_leaves_no_files(tmp_path):
    pytest.importorskip("libsumo")
    out = tmp_path / "sumo"
    first = experiment("--world", "sumo", *TINY, "--workers", "2", "--out", str(out), tmp=tmp_path)
    assert first.returncode == 0, first.stderr
    assert "the paper's claims" in first.stdout and "driver identified from one run" in first.stdout
    rows = list(csv.DictReader(io.StringIO((out / "runs.csv").read_text())))
    assert list(rows[0]) == ["study", "density", "driver", "seed", "cycles", "window", *METRIC_ORDER,
                             "reward_mean", "window_reward", "seconds"]  # the freeway's columns
    # two drivers x two densities, and section 3.5's two drivers on the flexible skill
    assert sorted((r["study"], r["density"], r["driver"]) for r in rows) == sorted(
        [("paper", d, k) for d in ("low", "high") for k in ("safe", "reckless")]
        + [("road-rage", "low", "road-rage"), ("road-rage", "low", "reckless")])
    assert all(r["collisions"] == "0" for r in rows if r["driver"] == "safe")
    runs = json.loads((out / "runs.json").read_text())
    assert all(r["job"]["world"] == "sumo" and r["inputs"]["sumo"] and r["inputs"]["sumo_setup"] for r in runs)
    from icarus_lang.sumo.world import BEHAVIOUR  # runs saved by code with other rules are not reused

    assert all(r["inputs"]["sumo_world"] == str(BEHAVIOUR) for r in runs)
    policies = json.loads((out / "policies.json").read_text())
    assert len(policies) == 2 * 3  # first and random at both densities and on section 3.5's skill
    report = json.loads((out / "claims.json").read_text())
    assert report["claims"] and {r["driver"] for r in report["policy_quality"]} == {"safe", "reckless", "road-rage"}
    assert "## Policy quality" in (out / "claims.md").read_text()
    for tool in ("claims.py", "separability.py"):  # the outside checkers read its runs.csv
        if (OUTSIDE / tool).is_file():
            checked = subprocess.run([sys.executable, str(OUTSIDE / tool), str(out)], capture_output=True, text=True)
            assert checked.returncode == 0 and "Traceback" not in checked.stderr, checked.stderr
    assert not list(tmp_path.glob("icarus-sumo-*"))  # each worker's SUMO files went as its simulations started
    again = experiment("--world", "sumo", *TINY, "--out", str(out), tmp=tmp_path)
    assert again.returncode == 0 and "0 runs made" in again.stdout and f"{len(runs) + len(policies)} reused" in again.stdout
    # sumo:high is that density alone; run in this process, after no other simulation, it gives what a pool
    # worker gave after others
    alone = experiment("--world", "sumo:high", "--drivers", "reckless", *TINY[2:], "--no-road-rage",
                       "--no-fixed-policies", "--workers", "1", "--out", str(tmp_path / "alone"), tmp=tmp_path)
    assert alone.returncode == 0, alone.stderr
    [mine] = json.loads((tmp_path / "alone" / "runs.json").read_text())
    [pooled] = [r for r in runs if r["job"] == mine["job"]]
    assert {**mine, "seconds": 0} == {**pooled, "seconds": 0}


def test_without_the_extra_the_experiment_says_which_to_install(tmp_path):
    blocker = tmp_path / "block" / "libsumo.py"
    blocker.parent.mkdir()
    blocker.write_text("raise ImportError('blocked', name='libsumo')\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(blocker.parent)
    done = subprocess.run([icarus_command(), "experiment", "--world", "sumo", "--out", str(tmp_path / "x")],
                          cwd=ROOT, capture_output=True, text=True, env=env, timeout=60)
    assert done.returncode == 1 and "Traceback" not in done.stderr and "icarus-lang[sumo]" in done.stderr
    assert not (tmp_path / "x").exists()


def test_ctrl_c_stops_a_sumo_experiment_on_a_pool_at_once_keeping_whole_runs(tmp_path):
    pytest.importorskip("libsumo")
    import signal
    import time

    from test_interrupt import alive, children, environment, wait_for

    out, temporary = tmp_path / "stopped", tmp_path / "tmp"
    temporary.mkdir()
    process = subprocess.Popen([icarus_command(), "experiment", "--world", "sumo", "--drivers", "safe", "--runs", "20",
                                "--cycles", "3000", "--window", "100", "--densities", "low", "--no-road-rage",
                                "--no-fixed-policies", "--workers", "2", "--out", str(out)], cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=environment(TMPDIR=str(temporary)))
    wait_for(lambda: list((out / "runs").rglob("*.json")), 60, "a first finished run")
    workers = children(process.pid)
    started = time.monotonic()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in err and "interrupted" in err
    assert time.monotonic() - started < 4.0  # the queued runs are dropped, not run
    kept = list((out / "runs").rglob("*.json"))
    assert 0 < len(kept) < 20 and all(json.loads(p.read_text())["metrics"]["cycles"] == 100 for p in kept)
    wait_for(lambda: not [pid for pid in workers if alive(pid)], 5, "the pool workers to exit")
    assert not list(temporary.glob("icarus-sumo-*"))  # a worker stopped while SUMO read its files removed them


def test_a_sumo_experiment_on_ray_gives_the_local_pools_runs(tmp_path):
    pytest.importorskip("libsumo")
    pytest.importorskip("ray")
    # Ray's sockets live under its temporary folder, whose path must stay short: TMPDIR is left as it is.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    args = ["experiment", "--world", "sumo:low", "--drivers", "safe", *TINY[2:], "--no-road-rage",
            "--no-fixed-policies"]
    local = subprocess.run([icarus_command(), *args, "--workers", "1", "--out", str(tmp_path / "local")], cwd=ROOT,
                           capture_output=True, text=True, env=env, timeout=120)
    ray = subprocess.run([icarus_command(), *args, "--backend", "ray", "--out", str(tmp_path / "ray")], cwd=ROOT,
                         capture_output=True, text=True, env=env, timeout=300)
    assert local.returncode == 0 and ray.returncode == 0, ray.stderr
    [mine] = json.loads((tmp_path / "ray" / "runs.json").read_text())
    [pooled] = json.loads((tmp_path / "local" / "runs.json").read_text())
    assert mine["job"]["world"] == "sumo" and {**mine, "seconds": 0} == {**pooled, "seconds": 0}
