"""icarus_lang.heap.settled: the objects alive at a loop's start are left out of the cycle collector's passes
for the loop, what the loop makes is still collected, and everything is collectable again after it."""

from __future__ import annotations

import gc

import pytest

from icarus_lang.heap import settled


class Node:
    def __init__(self):
        self.other = self


def test_objects_alive_at_the_start_are_frozen_for_the_loop_and_thawed_after_it():
    before = gc.get_freeze_count()  # 0, or Python 3.12's few hundred of its own until a loop has thawed them
    with settled():
        assert gc.get_freeze_count() > before + 1000  # the imports, the test's own objects
        Node()  # a cycle made in the loop, garbage at once
        assert gc.collect() >= 1  # still the collector's to free
    assert gc.get_freeze_count() == 0


def test_an_exception_in_the_loop_thaws_the_objects_too():
    with pytest.raises(RuntimeError):
        with settled():
            raise RuntimeError("a run that fails")
    assert gc.get_freeze_count() == 0


def test_a_run_of_the_experiment_leaves_nothing_frozen():
    from pathlib import Path

    from icarus_lang.experiments.protocol import Job
    from icarus_lang.experiments.runner import run_job

    root = Path(__file__).resolve().parent.parent
    run_job(Job("paper", "plans/drive.icarus", "rewards/safe.toml", "safe", "low", 1, 200, 100), str(root))
    assert gc.get_freeze_count() == 0
