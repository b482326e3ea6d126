"""The SUMO world (``icarus_lang/sumo``): the freeway's skill, names and reward tables on SUMO traffic.

Skipped without the ``[sumo]`` extra. Each world runs SUMO's 60 s warm-up (300 steps) before the
skill drives; the runs here are a few hundred cycles.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

from icarus_lang import Agent, loads
from icarus_lang.freeway.features import FEATURES
from icarus_lang.freeway.vocabulary import freeway_vocabulary
from icarus_lang.rewards import load_reward
from icarus_lang.world_loader import load_world

ROOT = Path(__file__).resolve().parent.parent
DRIVE = ROOT / "plans" / "drive.icarus"
FT, MPH_MS = 0.3048, 0.44704


@pytest.fixture(scope="module")
def libsumo():
    return pytest.importorskip("libsumo")


def test_without_the_extra_the_error_names_it(monkeypatch):
    from icarus_lang.sumo import SumoMissing

    monkeypatch.setitem(sys.modules, "libsumo", None)  # import libsumo now raises ImportError
    with pytest.raises(SumoMissing, match=r"pip install 'icarus-lang\[sumo\]'"):
        load_world("sumo", 0)


def test_the_names_and_reward_features_are_the_freeways(libsumo):
    world = load_world("sumo", 0)
    freeway = freeway_vocabulary()
    assert world.vocabulary.sensors == freeway.sensors and world.vocabulary.actions == freeway.actions
    assert world.reward_features == FEATURES
    loads(DRIVE.read_text(), world.vocabulary)  # plans/drive.icarus checks against it
    for table in sorted((ROOT / "rewards").glob("*.toml")):
        load_reward(table, world.reward_features)  # every shipped reward table loads
    world.close()


def test_the_skill_drives_high_density_traffic_without_collisions(libsumo):
    world = load_world("sumo:high", 1)
    assert libsumo.vehicle.getIDCount() == 76  # 25 cars per mile per lane on a three-lane mile, and the agent
    agent = Agent(DRIVE, world, reward=ROOT / "rewards" / "safe.toml", seed=1)
    tally = world.tally()  # the freeway's behaviour metrics
    collisions = lane_changes = 0
    lanes = [0, 0, 0]
    for _ in range(600):
        step = agent.step()
        tally.record(step)
        collisions += step.features["collision"]
        lane_changes += step.features["lane-change"]
        lanes[3 - libsumo.vehicle.getLaneIndex("agent") - 1] += 1
    assert collisions == 0 and libsumo.simulation.getCollidingVehiclesNumber() == 0
    assert lane_changes >= 2 and sum(1 for n in lanes if n) >= 2  # it does change lanes, through SUMO
    metrics = tally.summary()
    assert metrics["cycles"] == 600 and metrics["collisions"] == 0 and metrics["lane_changes"] == lane_changes
    # lane() names the lane moved into from the start of a change; SUMO moves the car midway through it
    shares = [metrics["lane_left"] * 600, metrics["lane_center"] * 600, metrics["lane_right"] * 600]
    assert sum(shares) == pytest.approx(600)
    assert all(abs(share - n) <= 6 * lane_changes for share, n in zip(shares, lanes))
    world.close()


def trajectory(seed: int, cycles: int = 150) -> list[tuple]:
    world = load_world("sumo:high", seed)
    agent = Agent(DRIVE, world, reward=ROOT / "rewards" / "safe.toml", seed=seed)
    rows = []
    for _ in range(cycles):
        step = agent.step()
        rows.append((step.decision.action.name, world.x, world.v, world.index, step.reward))
    cars = sorted((car, libsumo_position(world, car)) for car in world.sumo.vehicle.getIDList())
    world.close()
    return rows + cars


def libsumo_position(world, car):
    return world.sumo.vehicle.getRoadID(car), world.sumo.vehicle.getLanePosition(car), world.sumo.vehicle.getSpeed(car)


def test_one_seed_fixes_a_run(libsumo):
    first, again, other = trajectory(3), trajectory(3), trajectory(4)
    assert first == again  # bit for bit: SUMO's --seed, where the cars start, the learner's exploration
    assert first != other


def brute_force_neighbours(sumo, car_m: float) -> dict[int, tuple]:
    """From every vehicle's edge, lane, lateral place and position: the nearest car ahead and behind the agent
    in its lane (offset 0), the one to the left (+1) and right (-1), as (id, bumper gap in ft), within 500 ft;
    None while some car is changing lanes."""
    half = sumo.lane.getLength("a_0")
    length_m = half + sumo.lane.getLength("b_0")
    place = {car: (0.0 if sumo.vehicle.getRoadID(car) == "a" else half) + sumo.vehicle.getLanePosition(car)
             for car in sumo.vehicle.getIDList()}
    if any(abs(sumo.vehicle.getLateralLanePosition(car)) > 1e-9 for car in place):
        return None  # a car mid lane change is in two lanes, as SUMO's shadow lanes say: not compared here
    lanes = {car: {sumo.vehicle.getLaneIndex(car)} for car in place}
    mine = sumo.vehicle.getLaneIndex("agent")
    me, nearest = place["agent"], {}
    for offset in (-1, 0, 1):
        if not 0 <= mine + offset < 3:
            continue
        others = [car for car in place if car != "agent" and mine + offset in lanes[car]]
        ahead = min(((place[c] - me) % length_m - car_m, c) for c in others) if others else (math.inf, None)
        behind = min(((me - place[c]) % length_m - car_m, c) for c in others) if others else (math.inf, None)
        nearest[offset] = tuple((c, g / FT) if g / FT <= 500 else (None, math.inf) for g, c in (ahead, behind))
    return nearest


def test_the_sensors_agree_with_sumos_own_state(libsumo):
    world = load_world("sumo:high", 5)
    agent = Agent(DRIVE, world, reward=ROOT / "rewards" / "safe.toml", seed=5)
    compared = 0
    for _ in range(300):
        step = agent.step()
        assert world.sense_velocity() == pytest.approx(libsumo.vehicle.getSpeed("agent") / MPH_MS, abs=1e-9)
        if world.change_cycles > 0:
            continue  # mid lane change the agent is in two lanes: compared only when it is in one
        assert world.sense_lane() == 3 - libsumo.vehicle.getLaneIndex("agent")
        truth = brute_force_neighbours(libsumo, 15 * FT)
        if truth is None:
            continue
        compared += 1
        for side, offset in (("left", 1), ("center", 0), ("right", -1)):
            ahead, behind = truth.get(offset, ((None, math.inf), (None, math.inf)))
            assert world.sensor_functions[f"car-ahead-{side}"]() == ahead[0], (step.cycle, side)
            assert world.sensor_functions[f"car-behind-{side}"]() == behind[0], (step.cycle, side)
        ahead, behind = truth[0]
        if ahead[0] is not None:
            assert world.sensor_functions["distance-ahead"]() == pytest.approx(ahead[1], abs=1e-6)
            assert world.sense_distance(ahead[0]) == pytest.approx(ahead[1], abs=1e-6)
            closing = (libsumo.vehicle.getSpeed("agent") - libsumo.vehicle.getSpeed(ahead[0])) / FT
            expected = min(ahead[1] / closing, 100.0) if closing > 1e-9 else None
            assert world.sense_time_to_impact() == (pytest.approx(expected) if expected is not None else None)
        if behind[0] is not None:
            assert world.sense_distance(behind[0]) == pytest.approx(-behind[1], abs=1e-6)
    assert compared >= 50
    world.close()


def test_the_actions_have_the_freeways_accelerations(libsumo):
    world = load_world("sumo", 2)
    before = world.sense_velocity()
    for name, rate in (("accelerate", 3.0), ("cruise", 0.0), ("decelerate", -4.0), ("hard-brake", -20.0)):
        world.action_functions[name]()
        world.advance()
        after = world.sense_velocity()
        assert after - before == pytest.approx(rate * 0.2, abs=1e-6), name  # mph/s over a 0.2 s cycle
        assert after == pytest.approx(libsumo.vehicle.getSpeed("agent") / MPH_MS)
        before = after
    world.close()


def test_train_and_run_from_the_command_line(libsumo, tmp_path):
    from test_cli import icarus

    model = tmp_path / "safe.json"
    result = icarus("train", str(DRIVE), "--world", "sumo", "--reward", str(ROOT / "rewards" / "safe.toml"),
                    "--iterations", "500", "--window", "200", "--out", str(model), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert model.is_file() and "mean:collision" in result.stdout and "following_distance" in result.stdout
    result = icarus("run", str(DRIVE), "--world", "sumo:high", "--model", str(model), "--cycles", "300", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "action:cruise" in result.stdout and "sumo:high" in result.stdout


def test_density_with_world_sumo_is_the_rings_density_and_bad_densities_are_refused(libsumo, tmp_path):
    import json

    from test_cli import icarus

    model = tmp_path / "safe.json"
    result = icarus("train", str(DRIVE), "--world", "sumo", "--density", "high", "--reward",
                    str(ROOT / "rewards" / "safe.toml"), "--iterations", "200", "--window", "100", "--out", str(model),
                    cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(model.read_text())["world"]["factory"] == "sumo:high"
    for world, density, said, code in (
            ("sumo", "99", "--density: '99': expected low, high or a density above 0 and at most 60 cars per mile", 2),
            ("sumo:high", "low", "--world sumo:high sets the ring's density already; give --world sumo --density low",
             2),
            ("sumo:abc", None, "sumo has no abc; SUMO's ring is --world sumo, sumo:low, sumo:high or sumo:CARS", 1),
            ("sumo:0", None, "--world sumo:0: '0': expected low, high or a density above 0 and at most 60", 1)):
        refused = icarus("run", str(DRIVE), "--world", world, *(("--density", density) if density else ()), "--cycles",
                         "10", cwd=tmp_path)
        assert refused.returncode == code and said in refused.stderr and "Traceback" not in refused.stderr, \
            refused.stderr
    # A model's world without FILE: its ring, or the ring at --density as --world sumo takes it
    for args, ring in (((), "sumo:high"), (("--density", "low"), "sumo:low"), (("--density", "12"), "sumo:12")):
        driven = icarus("run", "--model", str(model), *args, "--cycles", "10", cwd=tmp_path)
        assert driven.returncode == 0, driven.stderr
        assert ring in driven.stdout


def test_a_ring_at_any_density(libsumo, tmp_path):
    import json

    from test_cli import icarus

    from icarus_lang.sumo.world import SumoWorld
    from icarus_lang.world_loader import load_world, shipped

    world = load_world("sumo:12", seed=3)
    assert isinstance(world, SumoWorld) and world.settings.density == 12.0 and world.seed == 3
    cars = world.settings.traffic_cars
    world.close()
    low = load_world("sumo:8.0")  # the low ring by another name
    assert cars > low.settings.traffic_cars and low.settings.density == 8.0  # 12 cars per mile per lane against 8
    low.close()
    assert shipped("sumo:12") and shipped("sumo:high") and not shipped("mine:world") and not shipped("sumo:factory")
    # One ring, one name: the model records the canonical one, whichever way the density was given
    ran = icarus("run", str(DRIVE), "--world", "sumo:12.0", "--cycles", "10", cwd=tmp_path)
    assert ran.returncode == 0 and "in sumo:12," in ran.stdout, ran.stderr
    ran = icarus("run", str(DRIVE), "--world", "sumo", "--density", "25", "--cycles", "10", cwd=tmp_path)
    assert ran.returncode == 0 and "in sumo:high," in ran.stdout, ran.stderr
    model = tmp_path / "m.json"
    trained = icarus("train", str(DRIVE), "--world", "sumo", "--density", "12", "--reward",
                     str(ROOT / "rewards" / "safe.toml"), "--iterations", "200", "--window", "100", "--out",
                     str(model), cwd=tmp_path)
    assert trained.returncode == 0, trained.stderr
    assert json.loads(model.read_text())["world"]["factory"] == "sumo:12"
    driven = icarus("run", "--model", str(model), "--cycles", "10", cwd=tmp_path)  # in the ring it was trained in
    assert driven.returncode == 0 and "sumo:12" in driven.stdout, driven.stderr


def test_no_traffic_car_merges_beside_the_agent_while_it_changes_lanes(libsumo):
    # SUMO's cars decide in the step the agent's change starts: one two lanes over could start the same merge.
    world = load_world("sumo:high", 7)
    agent = Agent(DRIVE, world, reward=ROOT / "rewards" / "crowd-hater.toml", seed=7)
    vehicle, default_mode = libsumo.vehicle, 0b011001010101  # SUMO's own lane-change mode for its cars
    changes = held = 0
    for _ in range(1500):
        agent.step()
        if world.started_change:
            changes += 1
            target, me, ring = world.target_index, world.position("agent"), world.ring
            # Within the conflict distance, 90 ft, when the change began; measured a step later, so 80 ft.
            beside = {car for car in vehicle.getIDList() if car != "agent"
                      and abs(vehicle.getLaneIndex(car) - target) == 1
                      and abs((world.position(car) - me + ring / 2) % ring - ring / 2) < 80}
            lanes = {car: vehicle.getLaneIndex(car) for car in beside}
            assert all(vehicle.getLaneChangeMode(car) == 0 for car in beside)
            held += len(beside)
            while world.change_cycles > 0:
                agent.step()
                assert {car: vehicle.getLaneIndex(car) for car in beside} == lanes  # none changed lanes
            assert all(vehicle.getLaneChangeMode(car) == default_mode for car in beside)  # released
    assert changes >= 3 and held >= 1, (changes, held)
    world.close()


def test_check_in_sumo_needs_no_sumo_and_checks_the_names_sumo_has(monkeypatch):
    from click.testing import CliRunner

    from icarus_lang import cli

    # test_the_names_and_reward_features_are_the_freeways checks that the ring's names are the freeway's
    for module in ("libsumo", "traci", "sumolib"):
        monkeypatch.setitem(sys.modules, module, None)  # as where the sumo extra is not installed
    for world in ("sumo", "sumo:high", "sumo:12"):
        result = CliRunner().invoke(cli.main, ["check", str(DRIVE), "--world", world])
        assert result.exit_code == 0 and result.output.startswith(f"ok {DRIVE}"), result.output
    result = CliRunner().invoke(cli.main, ["check", str(DRIVE), "--world", "sumo:99"])
    assert result.exit_code == 1 and "expected low, high or a density above 0 and at most 60" in result.output
