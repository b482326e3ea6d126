"""Each claim's rule at its boundary, and Spearman's rank correlation against scipy's."""

from __future__ import annotations

import random

import pytest
from scipy.stats import spearmanr

from icarus_lang.experiments.claims import evaluate, spearman


@pytest.mark.parametrize("a, b", [
    ([1, 1, 2], [1, 2, 3]),  # 0.866: averaged ranks; ranking ties in order would give 1.0
    ([1, 2, 2, 3], [4, 3, 3, 1]),
    ([5, 5, 5, 1], [1, 2, 3, 4]),
    ([3, 1, 2, 2, 1], [1, 1, 1, 2, 2]),
    ([0.5, 0.25, 0.75], [10, 30, 20]),
])
def test_spearman_with_ties_is_scipys(a, b):
    assert spearman(a, b) == pytest.approx(spearmanr(a, b).statistic, abs=1e-12)
    assert spearman(b, a) == pytest.approx(spearmanr(a, b).statistic, abs=1e-12)


def test_spearman_of_the_issues_case_and_random_tied_samples():
    assert spearman([1, 1, 2], [1, 2, 3]) == pytest.approx(3 ** 0.5 / 2)
    rng = random.Random(7)
    for _ in range(200):
        n = rng.randrange(3, 9)
        a = [rng.randrange(4) for _ in range(n)]
        b = [rng.randrange(4) for _ in range(n)]
        if len(set(a)) > 1 and len(set(b)) > 1:
            assert spearman(a, b) == pytest.approx(spearmanr(a, b).statistic, abs=1e-12), (a, b)


def test_spearman_of_a_constant_is_zero():
    assert spearman([2, 2, 2], [1, 2, 3]) == 0.0
    assert spearman([1, 2, 3], [4, 4, 4]) == 0.0


def cell(mean: float, ci95: float | None = 0.5) -> dict:
    return {"mean": float(mean), "ci95": ci95, "n": 10}


def profile(speed_deviation, following_distance, lane_changes, speed_changes, cutoffs, lanes=(0.3, 0.4, 0.3)):
    values = dict(speed_deviation=speed_deviation, following_distance=following_distance, lane_changes=lane_changes,
                  speed_changes=speed_changes, cutoffs=cutoffs, lane_left=lanes[0], lane_center=lanes[1],
                  lane_right=lanes[2])
    return {k: cell(v) for k, v in values.items()}


def claim(claims, start: str):
    (found,) = [c for c in claims if c.statement.startswith(start)]
    return found


def only(low: dict, high: dict | None = None, rage: dict | None = None, collisions: int | None = 0):
    summary = {"paper": {"low": low, "high": high or {}}, "road-rage": {"low": rage} if rage else {}}
    return evaluate(summary, collisions)


def test_an_extreme_names_the_drivers_from_the_extreme_with_their_means():
    low = {"airport": profile(1, 150, 90, 40, 5), "safe": profile(6, 400, 50, 80, 4),
           "goldfish": profile(3, 120, 5, 10, 1), "reckless": profile(2, 200, 60, 30, 8),
           "crowd-lover": profile(4, 130, 70, 50, 3), "crowd-hater": profile(5, 300, 80, 60, 2)}
    low["safe"]["speed_deviation"]["ci95"] = None
    claims = only(low)
    lowest = claim(claims, "The airport driver has the lowest deviation")
    assert lowest.holds is True and lowest.section == "3.2"
    assert lowest.evidence == ("lowest first: airport 1 ± 0.5, reckless 2 ± 0.5, goldfish 3 ± 0.5, "
                               "crowd-lover 4 ± 0.5, crowd-hater 5 ± 0.5, safe 6")
    highest = claim(claims, "The safe driver has the highest deviation")
    assert highest.holds is True and highest.evidence.startswith("highest first: safe 6, crowd-hater 5 ± 0.5, ")
    assert claim(claims, "The goldfish driver has the shortest following").holds is True
    assert claim(claims, "The airport driver makes the most lane changes").holds is True
    # a driver second at its extreme fails
    low["goldfish"]["speed_deviation"]["mean"] = 0.5
    assert claim(only(low), "The airport driver has the lowest deviation").holds is False
    # a table run beside the paper's six is not one of its drivers: it does not take their extremes
    mine = {**low, "mine": profile(0, 10, 900, 1, 99)}
    assert claim(only(mine), "The airport driver makes the most lane changes").holds is True
    # the paper ranks its six drivers: with some of them not run, "the most" is not measured
    two = {"airport": low["airport"], "safe": low["safe"]}
    partial = claim(only(two), "The airport driver makes the most lane changes")
    assert partial.holds is None
    assert partial.evidence == ("not measured: the paper ranks its six drivers, and goldfish, reckless, crowd-lover, "
                                "crowd-hater were not run at low density")
    assert claim(only({"airport": low["airport"]}), "The airport driver has the lowest").holds is None


@pytest.mark.parametrize("shares, slight, strong", [
    ((0.3, 0.4, 0.3), True, False),
    ((0.4, 0.3, 0.3), False, False),
    ((0.2, 0.3, 0.5), False, True),  # exactly half the time in the right lane is strong enough
    ((0.25, 0.26, 0.49), False, False),  # the right lane most used, but under half the time
])
def test_lane_preferences(shares, slight, strong):
    low = {"crowd-lover": profile(1, 1, 1, 1, 1, lanes=shares), "crowd-hater": profile(1, 1, 1, 1, 1, lanes=shares)}
    claims = only(low)
    lover = claim(claims, "The crowd lover evolves a slight preference")
    assert lover.holds is slight
    assert claim(claims, "The crowd hater evolves a strong preference").holds is strong
    assert lover.evidence.startswith(f"time per lane: left {shares[0]:.2f}, center {shares[1]:.2f}, "
                                     f"right {shares[2]:.2f}")
    assert claim(only({}), "The crowd lover").holds is None


def densities(low_values: dict, high_values: dict):
    low = {d: profile(*v) for d, v in low_values.items()}
    high = {d: profile(*v) for d, v in high_values.items()}
    return only(low, high)


LOW = {"a": (1, 100, 10, 5, 1), "b": (2, 200, 20, 6, 2), "c": (3, 300, 30, 7, 3)}


def test_orderings_across_densities_metric_by_metric():
    same = densities(LOW, {d: (v[0] + 1, v[1] - 50, v[2] - 5, v[3] + 1, v[4]) for d, v in LOW.items()})
    shape = claim(same, "The behaviour profiles keep their shape")
    assert shape.holds is True and "(holds if every one is at least +0.80)" in shape.evidence
    assert shape.evidence.endswith("the extreme driver changes 0 times (the paper: 2)")
    for start in ("At high density it is harder", "At high density following distances shrink",
                  "At high density there are fewer lane changes", "At high density there are more speed changes"):
        assert claim(same, start).holds is True, start
    # one metric's order reversed: its rho is -1, under 0.8
    flipped = {d: (v[0], v[1], v[2], v[3], 4 - v[4]) for d, v in LOW.items()}
    assert claim(densities(LOW, flipped), "The behaviour profiles keep").holds is False
    # a tie in one metric at high density: its rho is 0.866, still at least 0.8
    tied = {d: (*v[:4], 1 if d != "c" else 2) for d, v in LOW.items()}
    shape = claim(densities(LOW, tied), "The behaviour profiles keep")
    assert shape.holds is True and "cutoffs +0.87 " in shape.evidence
    # no change at all across densities: not harder, not shorter, not fewer, not more
    still = densities(LOW, LOW)
    for start in ("At high density it is harder", "At high density following distances shrink",
                  "At high density there are fewer lane changes", "At high density there are more speed changes"):
        assert claim(still, start).holds is False, start
    assert claim(densities(dict(list(LOW.items())[:2]), LOW), "The behaviour profiles keep").holds is None


def test_density_means_are_over_the_drivers_run_at_both():
    low = {**LOW, "d": (100, 1, 1, 1, 1)}  # not run at high density: not counted
    high = {d: (v[0] + 1, *v[1:]) for d, v in LOW.items()}
    harder = claim(densities(low, high), "At high density it is harder")
    assert harder.holds is True
    assert harder.evidence == "3 of 3 drivers (holds if more than half); mean over drivers: low 2, high 3"


def test_a_density_shift_holds_when_most_drivers_shift_whatever_one_drivers_counts_do_to_the_mean():
    # lane changes (the third metric): a and b make fewer at high density, c makes hundreds more
    high = {"a": (1, 100, 5, 5, 1), "b": (2, 200, 15, 6, 2), "c": (3, 300, 500, 7, 3)}
    fewer = claim(densities(LOW, high), "At high density there are fewer lane changes")
    assert fewer.holds is True
    assert fewer.evidence == "2 of 3 drivers (holds if more than half); mean over drivers: low 20, high 173"
    # only c makes fewer, by many: the mean falls, but most drivers do not
    high = {"a": (1, 100, 10, 5, 1), "b": (2, 200, 21, 6, 2), "c": (3, 300, 1, 7, 3)}
    assert claim(densities(LOW, high), "At high density there are fewer lane changes").holds is False
    # half of the drivers is not most: two of four
    low = {**LOW, "d": (4, 400, 40, 8, 4)}
    high = {"a": (1, 100, 9, 5, 1), "b": (2, 200, 19, 6, 2), "c": (3, 300, 30, 7, 3), "d": (4, 400, 40, 8, 4)}
    assert claim(densities(low, high), "At high density there are fewer lane changes").holds is False


@pytest.mark.parametrize("collisions, holds", [(None, None), (0, True), (1, False)])
def test_collisions(collisions, holds):
    found = claim(only({}, collisions=collisions), "No driver causes a collision")
    assert found.holds is holds
    if collisions is not None:
        assert found.evidence == f"{collisions} collisions over all runs"


@pytest.mark.parametrize("rage, reckless, holds, ratio", [
    (30, 3, True, "10"),  # exactly ten times holds
    (29.9, 3, False, "9.97"),
    (5, 0, True, "inf"),  # any cutoffs against none
    (0, 0, False, "0"),
])
def test_road_rage_is_ten_times_the_reckless_teenager(rage, reckless, holds, ratio):
    study = {"road-rage": {"cutoffs": cell(rage)}, "reckless": {"cutoffs": cell(reckless)}}
    found = claim(only({}, rage=study), "The road-rage driver performs at least ten times")
    assert found.holds is holds and found.section == "3.5"
    assert found.evidence.endswith(f"ratio {ratio}")
    assert claim(only({}, rage={"reckless": {"cutoffs": cell(1)}}), "The road-rage driver").holds is None
    assert claim(only({}), "The road-rage driver").holds is None
