"""Behaviour metrics counted from recorded cycles: collisions, speed changes, an empty window."""

from __future__ import annotations

import pytest

from icarus_lang.freeway.features import FEATURES, METRICS, Metrics

BASE = dict.fromkeys(FEATURES, 0.0)


def test_a_recorded_collision_is_counted_once_per_cycle():
    m = Metrics()
    m.record("cruise", {**BASE, "collision": 1.0}, 1, 20.0)
    m.record("cruise", BASE, 1, 20.0)
    m.record("hard-brake", {**BASE, "collision": 1.0, "lane-change": 1.0}, 2, 5.0)
    summary = m.summary()
    assert summary["collisions"] == 2 and summary["cycles"] == 3
    assert summary["lane_changes"] == 1 and summary["cutoffs"] == 0


def test_a_speed_change_is_a_speed_action_unlike_the_last_cycles():
    m = Metrics()
    # accelerate starts one; decelerate and then hard-brake are one change (both slow down);
    # a cycle without a speed action ends it, so the next accelerate is a new one.
    actions = ("accelerate", "accelerate", "decelerate", "hard-brake", "cruise", "accelerate", None, "accelerate",
               "accelerate")
    for action in actions:
        m.record(action, BASE, 0, None)
    assert m.summary()["speed_changes"] == 4  # of 9 cycles: counting the other cycles instead would give 5


def test_an_empty_window_and_a_window_without_a_car_ahead():
    summary = Metrics().summary()
    assert summary["speed_deviation"] == 0.0 and summary["following_distance"] is None
    assert (summary["lane_left"], summary["lane_center"], summary["lane_right"], summary["cycles"]) == (0, 0, 0, 0)
    m = Metrics()
    m.record("cruise", {**BASE, "speed-deviation": 3.0, "passed": 1.0}, 2, None)
    m.record("cruise", {**BASE, "speed-deviation": 1.0, "cutoff": 1.0}, 2, None)
    summary = m.summary()
    assert summary["following_distance"] is None and summary["speed_deviation"] == pytest.approx(2.0)
    assert (summary["passed"], summary["cutoffs"], summary["lane_right"]) == (1, 1, 1.0)


def test_the_summary_gives_every_documented_metric_and_the_time_per_lane():
    m = Metrics()
    for lane in (0, 1, 1, 2, 2, 2):
        m.record("cruise", BASE, lane, None)
    summary = m.summary()
    assert list(summary) == list(METRICS)
    assert (summary["lane_left"], summary["lane_center"], summary["lane_right"]) == \
        pytest.approx((1 / 6, 2 / 6, 3 / 6))
