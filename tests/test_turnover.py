"""Traffic turnover (FreewaySettings.turnover): cars replaced by new ones with fresh desired speeds."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from icarus_lang.freeway.params import MPH, FreewaySettings
from icarus_lang.freeway.road import Road
from icarus_lang.freeway.world import FreewayWorld
from icarus_lang.settings import load_settings


def step(road: Road, cycles: int) -> list[np.ndarray]:
    desired = []
    for cycle in range(cycles):
        road.step(cycle % road.settings.mobil.interval == 0)
        desired.append(road.v0.copy())
    return desired


def test_without_turnover_desired_speeds_never_change():
    road = Road(FreewaySettings(), np.random.default_rng(3))
    start = road.v0.copy()
    assert all(np.array_equal(v0, start) for v0 in step(road, 2000))


def test_cars_are_replaced_at_the_rate_turnover_sets():
    """Each car leaves with probability dt / turnover per step: after t seconds a share 1 - exp(-t / turnover)
    of the cars has been replaced at least once (binomial over 100 seeds x 24 cars: within 4 standard errors)."""
    settings = replace(FreewaySettings(), turnover=20.0)
    cycles = 100  # 20 s: the expected share replaced is 1 - (1 - 0.01)^100
    expected = 1 - (1 - settings.dt / settings.turnover) ** cycles
    assert math.isclose(expected, 1 - math.exp(-1), rel_tol=0.01)
    changed = total = 0
    for seed in range(100):
        road = Road(settings, np.random.default_rng(seed))
        start = road.v0.copy()
        changed_once = np.zeros(road.n, dtype=bool)
        for v0 in step(road, cycles):
            changed_once |= v0 != start
        changed, total = changed + int(changed_once.sum()), total + road.n
    se = math.sqrt(expected * (1 - expected) / total)
    assert abs(changed / total - expected) < 4 * se


def test_new_cars_draw_from_the_desired_speed_distribution_and_go_home():
    """Replaced desired speeds stay within the bounds, and each car's home lane follows its new desired speed."""
    settings = replace(FreewaySettings(), turnover=5.0)
    road = Road(settings, np.random.default_rng(1))
    step(road, 500)
    mph = road.v0 / MPH
    assert mph.min() >= settings.speed_min and mph.max() <= settings.speed_max
    edge = 0.4307 * settings.speed_sd
    home = np.where(mph > settings.speed_mean + edge, 0, np.where(mph < settings.speed_mean - edge, 2, 1))
    np.testing.assert_array_equal(road.home, home)


def test_turnover_keeps_lane_speeds_from_freezing():
    """Without turnover each lane settles into one platoon at its slowest car's desired speed; with it the
    lanes' speeds keep changing (the standard deviation of a lane's mean speed over time, mph)."""
    def lane_speed_sd(turnover: float) -> float:
        road = Road(replace(FreewaySettings(), turnover=turnover), np.random.default_rng(2))
        speeds = []
        for cycle in range(6000):
            road.step(cycle % road.settings.mobil.interval == 0)
            if cycle >= 3000 and cycle % 25 == 0:
                speeds.append([road.v[road.lane == lane].mean() / MPH for lane in range(3)])
        return float(np.std(speeds, axis=0).max())

    assert lane_speed_sd(0.0) < 0.5
    assert lane_speed_sd(65.0) > 1.0


def test_a_restored_world_continues_the_same_turnover():
    settings = replace(FreewaySettings(), turnover=10.0)
    world = FreewayWorld(settings, seed=4)
    for _ in range(300):
        world.advance()
    saved = world.state()
    later = [world.advance() and world.road.v0.copy() for _ in range(300)]
    again = FreewayWorld(settings, seed=4)
    again.restore(saved)
    assert all(np.array_equal(again.advance() and again.road.v0, v0) for v0 in later)


def test_a_negative_turnover_is_refused(tmp_path):
    config = tmp_path / "traffic.toml"
    config.write_text("[freeway]\nturnover = -1.0\n")
    problem = load_settings(config).freeway.check()
    assert problem is not None and "turnover" in problem
