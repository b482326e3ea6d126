"""The freeway world: physics invariants, sensors on hand-made scenes, determinism, the skill in it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import icarus_lang
from icarus_lang.freeway.features import FEATURES, Metrics
from icarus_lang.freeway.params import MOBIL, MPH, FreewaySettings, describe
from icarus_lang.freeway.road import Road
from icarus_lang.freeway.run import Drive
from icarus_lang.freeway.vocabulary import ACTIONS, SENSORS
from icarus_lang.freeway.world import FreewayWorld, IllegalAction

ROOT = Path(__file__).resolve().parent.parent
DRIVE = ROOT / "plans" / "drive.icarus"


def drive_program(world):
    return icarus_lang.load(DRIVE, world.vocabulary)


def sense(world, name, *args):
    """A sensor's value, read through the table plans read it from."""
    return world.sensor_functions[name](*args)


def act(world, name):
    world.execute(icarus_lang.Action(name, (), None, None))


def lane_gaps(world: FreewayWorld) -> np.ndarray:
    """Bumper-to-bumper gaps between consecutive traffic cars in each lane, computed from scratch."""
    s, gaps = world.settings, []
    for lane in range(s.lanes):
        xs = np.sort(world.road.x[world.road.lane == lane])
        if len(xs) > 1:
            gaps.append((np.roll(xs, -1) - xs) % s.road_length - s.car_length)
    return np.concatenate(gaps) if gaps else np.array([np.inf])


@pytest.mark.parametrize("density", ["low", "high"])
@pytest.mark.parametrize("seed", [11, 12])
def test_physics_invariants_over_long_runs(density, seed):
    world = FreewayWorld(FreewaySettings().with_density(density), seed)
    drive = Drive(drive_program(world), world)
    cars, lanes_seen = world.n, set()
    expected = round(world.settings.density * 3 * world.settings.road_length / 5280)
    assert cars == expected
    min_gap, speeds = np.inf, [[], [], []]
    for cycle in range(6000):
        drive.step()
        min_gap = min(min_gap, lane_gaps(world).min())
        assert len(world.road.x) == cars and np.all((world.road.x >= 0) & (world.road.x < world.settings.road_length))
        assert np.all((world.road.v >= 0) & (world.road.v <= world.road.v0 + 0.5 * MPH))
        assert 0 <= world.av <= world.settings.agent.max_speed * MPH
        lanes_seen.update(np.unique(world.road.lane).tolist())
        if cycle % 10 == 0:
            for lane in range(3):
                speeds[lane].extend(world.road.v[world.road.lane == lane].tolist())
    assert min_gap > 0, "two traffic cars touched"
    assert lanes_seen <= {0, 1, 2}
    assert drive.metrics.collisions == 0
    left, center, right = (np.mean(s) / MPH for s in speeds)
    assert right < center < left  # traffic sorts into lanes by speed, slowest on the right
    shares = [len(s) for s in speeds]
    assert min(shares) > 0.15 * sum(shares)  # and every lane is used


def test_density_is_constant():
    world = FreewayWorld(FreewaySettings().with_density(17.5), seed=3)
    before = sorted(zip(world.road.lane.tolist(), range(world.n)))
    for _ in range(500):
        world.execute(None)
        world.advance()
    assert world.n == round(17.5 * 3) and len(world.road.x) == world.n
    assert len({car for _, car in before}) == world.n


def test_same_seed_same_trajectory_bit_for_bit():
    def trajectory(seed):
        world = FreewayWorld(FreewaySettings().with_density("high"), seed)
        drive = Drive(drive_program(world), world)
        states = []
        for _ in range(1500):
            step = drive.step()
            states.append((world.road.x.copy(), world.road.v.copy(), world.road.lane.copy(), world.ax, world.av,
                           repr(step.decision.action)))
        return states

    a, b, c = trajectory(5), trajectory(5), trajectory(6)
    assert all(np.array_equal(p[0], q[0]) and np.array_equal(p[1], q[1]) and np.array_equal(p[2], q[2])
               and p[3:] == q[3:] for p, q in zip(a, b))
    assert not np.array_equal(a[-1][0], c[-1][0])


def test_the_road_steps_its_traffic_without_the_world():
    """The warm-up is the road alone: a road built and stepped from the seed, with no agent's car
    and no world, reaches the traffic the world placed its car into."""
    settings = FreewaySettings().with_density("high")
    world = FreewayWorld(settings, seed=9, warmup=10.0)
    road = Road(settings, np.random.default_rng(9))
    for cycle in range(50):
        road.step(cycle % settings.mobil.interval == 0)
    for got, want in ((road.x, world.road.x), (road.v, world.road.v), (road.lane, world.road.lane)):
        np.testing.assert_array_equal(got, want)


def test_the_world_provides_exactly_its_declared_vocabulary():
    world = FreewayWorld.from_scene([(1, 300, 50)], (1, 100, 60))
    assert set(world.vocabulary.sensors) == {s.name for s in SENSORS}
    assert set(world.vocabulary.actions) == {a.name for a in ACTIONS}


def test_a_sensor_the_vocabulary_does_not_declare_is_refused():
    class Extra(FreewayWorld):
        def _sensors(self):
            return {**super()._sensors(), "altitude": lambda: 0.0}

    with pytest.raises(TypeError, match="does not declare altitude"):
        Extra.from_scene([(1, 300, 50)], (1, 100, 60))


# A hand-made scene. Agent in the center lane at x = 1000 ft, 60 mph.
#   car 0: center, 1200 ft, 40 mph   -> ahead, gap 1200 - 1000 - 15 = 185 ft
#   car 1: center,  920 ft, 70 mph   -> behind, gap 1000 - 920 - 15 = 65 ft (wants 70: stays)
#   car 2: left,   1100 ft, 65 mph   -> ahead left, gap 85 ft
#   car 3: left,    990 ft, 55 mph   -> behind left, gap 10 - 15 = -5 ft (alongside)
#   car 4: right,  1700 ft, 60 mph   -> ahead right, gap 685 ft: beyond the 500 ft sensor range
SCENE = [(1, 1200, 40), (1, 920, 70), (0, 1100, 65), (0, 990, 55), (2, 1700, 60)]
AGENT = (1, 1000, 60)


# Traffic that never changes lanes, so that a scene stays as drawn while features are checked
# (MOBIL's politeness would otherwise move a slow car out of the faster agent's way).
STILL = replace(FreewaySettings(), mobil=replace(MOBIL(), threshold=1e9))


def scene():
    return FreewayWorld.from_scene(SCENE, AGENT, STILL)


def test_sensors_on_a_hand_made_scene():
    w = scene()
    closing_ahead = (60 - 40) * MPH  # ft/s
    closing_behind = (70 - 60) * MPH
    assert sense(w, "velocity") == pytest.approx(60)
    assert sense(w, "target-speed") == 62 and sense(w, "lane") == 2
    assert sense(w, "car-ahead-center").id == 0 and sense(w, "car-behind-center").id == 1
    assert sense(w, "velocity", sense(w, "car-ahead-center")) == pytest.approx(40)
    assert sense(w, "distance-ahead") == pytest.approx(185) and sense(w, "distance-behind") == pytest.approx(65)
    assert sense(w, "time-to-impact") == pytest.approx(185 / closing_ahead)
    assert sense(w, "time-to-impact-behind") == pytest.approx(65 / closing_behind)
    assert sense(w, "car-ahead-left").id == 2 and sense(w, "car-behind-left").id == 3
    assert sense(w, "car-ahead-right") is None and sense(w, "car-behind-right") is None  # 685 ft: out of range
    assert sense(w, "distance", w.cars[2]) == pytest.approx(85) and sense(w, "distance", w.cars[1]) == pytest.approx(-65)
    assert sense(w, "lane-clear-left") is False  # car 3 is alongside
    assert sense(w, "lane-clear-right") is True
    assert sense(w, "cars-near-left") == 2 and sense(w, "cars-near-right") == 0
    assert sense(w, "nearby-cars") == 3  # car 1 behind (65 ft), cars 2 and 3 on the left; car 0 at 185 ft is not near
    assert sense(w, "changing-lanes") is False


def test_missing_cars_are_none():
    w = FreewayWorld.from_scene([(2, 4000, 60)], (0, 100, 50))
    assert sense(w, "car-ahead-center") is None and sense(w, "distance-ahead") is None
    assert sense(w, "time-to-impact") is None and sense(w, "time-to-impact-behind") is None
    assert sense(w, "cars-near-left") is None and sense(w, "car-ahead-left") is None
    assert sense(w, "lane-clear-left") is False and sense(w, "lane-clear-right") is True


def test_time_to_impact_is_none_when_not_closing():
    w = FreewayWorld.from_scene([(1, 300, 70)], (1, 100, 60))
    assert sense(w, "car-ahead-center").id == 0 and sense(w, "time-to-impact") is None


def test_lane_clear_needs_the_follower_not_to_brake_hard():
    # right lane: a car 40 ft behind (past the 30 ft minimum) but 30 mph faster: IDM would brake beyond 4 m/s^2
    w = FreewayWorld.from_scene([(2, 45, 85)], (1, 100, 55))
    assert sense(w, "lane-clear-right") is False
    slow = FreewayWorld.from_scene([(2, 45, 50)], (1, 100, 55))
    assert sense(slow, "lane-clear-right") is True


def test_illegal_actions_are_refused_with_a_clear_error():
    w = FreewayWorld.from_scene([(1, 300, 60)], (0, 100, 60))
    with pytest.raises(IllegalAction, match="no lane to the left of the left lane"):
        act(w, "change-left")
    occupied = FreewayWorld.from_scene([(1, 103, 60)], (0, 100, 60))
    with pytest.raises(IllegalAction, match="center lane is occupied: car 0"):
        act(occupied, "change-right")
    act(w, "change-right")
    with pytest.raises(IllegalAction, match="already under way"):
        act(w, "change-right")


def test_a_lane_change_takes_its_time_and_occupies_both_lanes():
    w = FreewayWorld.from_scene([(1, 600, 60), (2, 40, 60)], (2, 300, 60))
    w.execute(icarus_lang.Action("change-left", (), None, None))
    assert sense(w, "lane") == 2 and sense(w, "changing-lanes")
    steps = 0
    while sense(w, "changing-lanes"):
        w.execute(None)
        w.advance()
        steps += 1
    assert steps == round(w.settings.agent.lane_change_time / w.settings.dt)


def test_emergency_brake_scene():
    # A jam: stopped cars across all three lanes, 150 ft ahead of the agent at 62 mph.
    # Impact in 150 / 90.9 = 1.65 s, under the skill's 2.5 s.
    jam = [(lane, 1150, 0) for lane in range(3)]
    world = FreewayWorld.from_scene(jam, (1, 985, 62), desired=[0.1] * 3)
    drive = Drive(drive_program(world), world)
    first = drive.step()
    assert repr(first.decision.action) == "hard-brake()"
    assert [f.name for f in first.decision.stack] == ["Drive", "Emergency-brake", "hard-brake"]
    actions = [repr(drive.step().decision.action) for _ in range(100)]
    assert actions[:8] == ["hard-brake()"] * 8  # braking continues while impact is under 2.5 s away
    # It stops behind the jam (which creeps at 0.1 mph) and keeps at least the 10 ft the skill demands.
    assert world.av < 1 * MPH and drive.metrics.collisions == 0
    assert 5 < sense(world, "distance-ahead") < 20


def test_features_on_hand_made_scenes():
    w = scene()
    w.execute(icarus_lang.Action("cruise", (), None, None))
    f = w.advance()
    assert list(f) == list(FEATURES)  # measured in the order they are documented
    tti = sense(w, "time-to-impact")
    assert f["tti-ahead"] == pytest.approx(min(tti, 100) - 100)
    assert f["speed-deviation"] == pytest.approx(2.0)
    assert f["slowing"] == 0 and f["speeding-up"] == 0 and f["lane-change"] == 0
    assert f["following-distance"] == pytest.approx(sense(w, "distance-ahead"))
    w.execute(icarus_lang.Action("hard-brake", (), None, None))
    f = w.advance()
    assert f["slowing"] == pytest.approx(20.0)
    # A change right in front of a faster car 100 ft behind: a cutoff.
    cut = FreewayWorld.from_scene([(2, 985, 75), (1, 2000, 60)], (1, 1100, 60), STILL)
    cut.execute(icarus_lang.Action("change-right", (), None, None))
    f = cut.advance()
    assert f["lane-change"] == 1 and f["cutoff"] == 1
    polite = FreewayWorld.from_scene([(2, 985, 50), (1, 2000, 60)], (1, 1100, 60), STILL)
    polite.execute(icarus_lang.Action("change-right", (), None, None))
    assert polite.advance()["cutoff"] == 0


def test_being_passed_is_counted_once():
    # A car 30 mph faster in the left lane, 20 ft behind: it passes within a few cycles.
    w = FreewayWorld.from_scene([(0, 980, 90)], (1, 1000, 60), desired=[90])
    total = 0
    for _ in range(40):
        w.execute(None)
        total += w.advance()["passed"]
    assert total == 1


def test_being_passed_lasts_while_a_faster_car_closes_in_beside_the_agent():
    # Left: 30 mph faster, 200 ft behind; right: slower. Only the left car is passing.
    w = FreewayWorld.from_scene([(0, 800, 90), (2, 900, 50)], (1, 1000, 60), desired=[90, 50])
    w.execute(None)
    assert w.advance()["being-passed"] == 1
    seen = []
    for _ in range(60):
        w.execute(None)
        seen.append(w.advance()["being-passed"])
    assert seen[0] == 1 and seen[-1] == 0  # until it has gone past
    assert sum(seen) > 10  # a condition of many cycles, where "passed" is one
    far = FreewayWorld.from_scene([(0, 600, 90)], (1, 1000, 60), desired=[90])  # 400 ft behind: not yet
    far.execute(None)
    assert far.advance()["being-passed"] == 0


def test_metrics_summary_from_known_records():
    m = Metrics()
    base = dict.fromkeys(FEATURES, 0.0)
    m.record("accelerate", {**base, "speed-deviation": 2.0}, 0, 100.0)
    m.record("accelerate", {**base, "speed-deviation": 4.0}, 0, None)
    m.record("decelerate", {**base, "speed-deviation": 6.0, "lane-change": 1.0, "cutoff": 1.0}, 1, 50.0)
    m.record("cruise", {**base, "passed": 2.0}, 2, None)
    summary = m.summary()
    assert summary["speed_deviation"] == pytest.approx(3.0)
    assert summary["following_distance"] == pytest.approx(75.0)
    assert (summary["lane_changes"], summary["cutoffs"], summary["passed"]) == (1, 1, 2)
    assert summary["speed_changes"] == 2  # accelerate (start), decelerate (a new change)
    assert (summary["lane_left"], summary["lane_center"], summary["lane_right"]) == (0.5, 0.25, 0.25)


def test_every_parameter_is_documented():
    text = (ROOT / "docs" / "freeway.md").read_text()
    settings = FreewaySettings()
    for group in (settings, settings.idm, settings.mobil, settings.agent, settings.sensing):
        for name, value, doc in describe(group):
            if not hasattr(value, "__dataclass_fields__"):
                assert doc, f"{type(group).__name__}.{name} has no doc comment"
    for name in FEATURES:
        assert f"`{name}`" in text
    for spec in SENSORS:
        assert f"`{spec.name}(" in text


class RandomChooser:
    """Any choice the skill allows, at random: what an exploring learner may do."""

    def __init__(self, seed: int):
        import random

        self.random = random.Random(seed)

    def choose(self, point, frame, candidates):
        return self.random.choice(candidates)

    def rank(self, point, frame, candidates):
        ordered = list(candidates)
        self.random.shuffle(ordered)
        return ordered


def brute_force_neighbours(world: FreewayWorld):
    """Per lane, the nearest traffic car ahead and behind the agent, by checking every car."""
    L, result = world.settings.road_length, []
    for lane in range(world.settings.lanes):
        cars = [c for c in range(world.n) if world.road.lane[c] == lane]
        if not cars:
            result.append((None, None))
            continue
        ahead = min(cars, key=lambda c: (float(world.road.x[c]) - world.ax) % L)
        behind = min(cars, key=lambda c: (world.ax - float(world.road.x[c])) % L)
        result.append((ahead, behind))
    return result


@pytest.mark.parametrize("density", ["low", "high"])
def test_neighbour_tracking_matches_brute_force(density):
    world = FreewayWorld(FreewaySettings().with_density(density), seed=3)
    drive = Drive(drive_program(world), world, RandomChooser(3))
    for cycle in range(3000):
        drive.step()
        tracked = [(a[0] if a else None, b[0] if b else None) for a, b in zip(world.neighbourhood.ahead, world.neighbourhood.behind)]
        assert tracked == brute_force_neighbours(world), f"cycle {cycle}"


@pytest.mark.parametrize("density", ["low", "high"])
@pytest.mark.parametrize("seed", [1, 2])
def test_the_skill_keeps_any_choice_safe(density, seed):
    """Whatever is chosen at the choice points, the skill's requirements prevent collisions."""
    world = FreewayWorld(FreewaySettings().with_density(density), seed)
    drive = Drive(drive_program(world), world, RandomChooser(seed))
    for _ in range(5000):
        drive.step()
    assert drive.metrics.collisions == 0
    assert drive.metrics.lane_changes > 0  # random choices do change lanes: the test exercises them


def test_a_car_exactly_level_with_the_agent_blocks_the_lane():
    w = FreewayWorld.from_scene([(1, 100, 60), (1, 600, 60), (2, 2000, 60)], (0, 100, 60))
    assert w.neighbourhood.behind[1][0] == 0 and w.neighbourhood.behind[1][1] < 0  # alongside: a negative gap
    assert sense(w, "lane-clear-right") is False
    with pytest.raises(IllegalAction, match="occupied"):
        act(w, "change-right")


@pytest.mark.parametrize("density", ["low", "high", 1.0])  # 1 car per mile per lane: empty lanes, lone cars
def test_mobil_sees_a_layout_built_afresh_and_its_kernel_matches_the_numpy_reference(density, monkeypatch):
    """Between lane changes the road re-sorts its layout for MOBIL instead of rebuilding it, and
    decides MOBIL's lane changes with a compiled kernel: both must change nothing."""
    from icarus_lang.freeway.traffic import RoadLayout, mobil_candidates, resolve_conflicts

    checked, changes, lone = [], [], []
    real = Road._lane_changes

    def checking(self, x, v, v0, accel, layout):
        s = self.settings
        fresh = RoadLayout(x, self.LANE[:len(x)], s.lanes, s.road_length, s.car_length)
        fresh.measure(x)
        for name in ("order", "key", "starts", "counts", "leader", "follower", "gap"):
            np.testing.assert_array_equal(getattr(layout, name), getattr(fresh, name), err_msg=name)
        made = real(self, x, v, v0, accel, layout)
        reference = mobil_candidates(x, v, v0, accel, fresh, self.n, self._moves, s.idm, s.mobil)
        assert made == resolve_conflicts(reference, x, s.road_length, self._mobil_gap)
        # The incentives themselves, for every move with room on both sides, not only those over the threshold.
        anything = replace(s.mobil, threshold=-np.inf, safe_decel=np.inf)
        assert self._mobil_candidates(x, v, v0, accel, layout, anything) == mobil_candidates(
            x, v, v0, accel, fresh, self.n, self._moves, s.idm, anything)
        checked.append(len(x))
        changes.extend(made)
        lone.append(len(fresh.alone) > 0 or 0 in fresh.counts)
        return made

    monkeypatch.setattr(Road, "_lane_changes", checking)
    world = FreewayWorld(FreewaySettings().with_density(density), seed=4)
    drive = Drive(drive_program(world), world, RandomChooser(4))
    for _ in range(2000):
        drive.step()
    assert len(checked) == (300 + 2000) // 5  # MOBIL's every fifth cycle of the warm-up's 300 and the run's
    assert changes and drive.metrics.lane_changes > 0  # some layouts were rebuilt, most re-sorted
    if density == 1.0:
        assert any(lone)  # the sparse ring exercises empty lanes and cars alone in one


@pytest.mark.parametrize("density", ["low", "high"])
def test_the_compiled_car_following_matches_the_numpy_reference(density, monkeypatch):
    """IDM and the time step, compiled, give the numpy reference's numbers to the last bit."""
    from icarus_lang.freeway import kernels
    from icarus_lang.freeway import road as road_module
    from icarus_lang.freeway.traffic import idm_accel

    calls = {"follow": 0, "integrate": 0}

    class Checking:
        idm_constants = staticmethod(kernels.idm_constants)

        @staticmethod
        def follow(x, v, v0, leader, alone, length, car, *rest):
            *_, ahead, gap, accel = rest
            kernels.follow(x, v, v0, leader, alone, length, car, *rest)
            expected = (x[leader] - x) % length
            expected[alone] = length
            np.testing.assert_array_equal(ahead, expected)
            np.testing.assert_array_equal(gap, expected - car)
            np.testing.assert_array_equal(accel, idm_accel(v, v0, expected - car, v[leader], settings.idm))
            calls["follow"] += 1

        @staticmethod
        def integrate(x, v, accel, dt, length, dx):
            v_new = np.maximum(v + accel[:len(v)] * dt, 0.0)
            expected_dx = (v + v_new) * (0.5 * dt)
            expected_x = np.remainder(x + expected_dx, length)
            kernels.integrate(x, v, accel, dt, length, dx)
            for got, want in ((v, v_new), (dx, expected_dx), (x, expected_x)):
                np.testing.assert_array_equal(got, want)
            calls["integrate"] += 1

        mobil = staticmethod(kernels.mobil)

    monkeypatch.setattr(road_module, "kernels", Checking)
    settings = FreewaySettings().with_density(density)
    world = FreewayWorld(settings, seed=5, warmup=10.0)
    drive = Drive(drive_program(world), world, RandomChooser(5))
    for _ in range(1000):
        drive.step()
    assert calls == {"follow": 1050, "integrate": 1050}  # 50 warm-up cycles, then the agent's


def test_the_traffic_loops_still_compile_where_nothing_can_be_cached():
    """A read-only install with no writable home: numba cannot cache, the world must still run."""
    import subprocess
    import sys

    script = """
import numba.core.caching as caching
def unwritable(self):
    raise OSError("read-only")
caching._CacheLocator.ensure_cache_path = unwritable
from icarus_lang.freeway.world import FreewayWorld
world = FreewayWorld(warmup=2.0)
world.advance()
print(world.cycle)
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "11"  # 10 cycles of warm-up, then one with the agent


def test_compiled_idm_at_another_exponent_agrees_with_numpy_to_rounding():
    """At the default exponent 4 the kernel is bit-identical; another goes through a different pow."""
    from icarus_lang.freeway import kernels
    from icarus_lang.freeway.params import IDM
    from icarus_lang.freeway.traffic import idm_accel

    rng = np.random.default_rng(1)
    m = 500
    x, v, v0 = rng.uniform(0, 5000, m), rng.uniform(0, 100, m), rng.uniform(60, 110, m)
    leader = rng.permutation(m)
    for p, compare in ((IDM(), np.testing.assert_array_equal),
                       (IDM(exponent=3.5), lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12))):
        ahead, gap, accel = np.empty(m), np.empty(m), np.empty(m)
        kernels.follow(x, v, v0, leader, np.array([3], dtype=np.int64), 5000.0, 15.0, *kernels.idm_constants(p),
                       ahead, gap, accel)
        expected = (x[leader] - x) % 5000.0
        expected[3] = 5000.0
        np.testing.assert_array_equal(gap, expected - 15.0)
        compare(accel, idm_accel(v, v0, expected - 15.0, v[leader], p))


class RecordingChooser:
    """Takes the first option, recording the option indices offered at each choice point."""

    def __init__(self):
        self.offered: dict[str, list[int]] = {}

    def choose(self, point, frame, candidates):
        self.offered[point.plan] = [c.site.index for c in candidates]
        return candidates[0]


@pytest.mark.parametrize("plan", ["drive.icarus", "drive-flexible.icarus"])
def test_a_lane_change_is_an_option_into_a_clear_lane_with_no_car_behind_there(plan):
    world = scene()
    assert sense(world, "lane-clear-right") is True and sense(world, "car-behind-right") is None
    chooser = RecordingChooser()
    program = icarus_lang.load(Path(__file__).resolve().parent.parent / "plans" / plan, world.vocabulary)
    icarus_lang.Interpreter(program, world, chooser).decide()
    assert chooser.offered["Avoid-trouble-ahead"] == [0, 1, 3]  # cruise, slow down, move right (left is blocked)
