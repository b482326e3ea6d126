"""The SUMO world: the freeway's names, actions and reward features over a SUMO simulation in process.

One SUMO vehicle, ``agent``, is the skill's car. SUMO drives it, in traffic, through a warm-up of
``warmup`` seconds (its own model at its target speed), then the skill does: SUMO's own speed and lane
decisions for it are switched off, each cycle's action sets its speed (the built-in world's
accelerations) or asks SUMO for a lane change (which takes ``lane_change_time``, as every car's does
here), and SUMO steps the traffic, which sees and brakes for it. Sensors are read once a cycle, after
the step, from SUMO's queries (leader, follower, the neighbours in the adjacent lanes), in the
freeway's units: mph, ft, s. Collisions are SUMO's own detection at contact.

libsumo runs one simulation per process: a new SumoWorld closes the one before it.
"""

from __future__ import annotations

import atexit
import math
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import IcarusError
from ..freeway import features
from ..freeway.params import FreewaySettings
from ..freeway.traffic import conflict_gap, idm_scalar
from ..freeway.vocabulary import ACTIONS, SENSORS, DrivingWorld
from ..freeway.world import IllegalAction
from . import require_sumo
from .network import EDGES, FT, ring_files, sumo_command

AGENT = "agent"
MPH = 5280 / 3600  # ft/s per mph
LEFT, RIGHT = 1, -1  # SUMO numbers lanes from the right: left is one index up
TRACKED = 300.0  # ft: how far from the agent a car's place is followed, to see it overtake
# Raised whenever this code changes what a seed gives (2: traffic kept from merging beside the agent's
# lane change), so that an experiment does not reuse runs saved before (experiments/worlds.py).
BEHAVIOUR = 2
_live: list[SumoWorld] = []  # the one simulation libsumo holds


class SumoWorld(DrivingWorld):
    """The freeway's vocabulary and reward features on a SUMO ring at ``density`` ("low", "high" or cars
    per mile per lane); ``seed`` fixes SUMO's own randomness (its --seed) and where the cars start."""

    def __init__(self, density: float | str = "low", seed: int = 0, warmup: float = 60.0,
                 settings: FreewaySettings | None = None):
        super().__init__()
        sumo, self.sumo = require_sumo()
        self.settings = s = (settings or FreewaySettings()).with_density(density)
        self.seed, self.closed = seed, True
        for world in _live:
            world.close()
        # SUMO reads the network and routes as it starts: their folder goes then, so that no run, however it
        # ends (a pool worker exits without atexit, a Ctrl-C terminates it), leaves files behind.
        with tempfile.TemporaryDirectory(prefix="icarus-sumo-") as folder:
            net, routes = ring_files(Path(folder), s, sumo.SUMO_HOME)
            self.sumo.start(sumo_command(sumo.SUMO_HOME, net, routes, s, seed))
        self.closed = False
        _live[:] = [self]
        # Where each edge starts on the ring, from SUMO's lane lengths (netconvert rounds them to the cm).
        lengths = [self.sumo.lane.getLength(f"{edge}_0") / FT for edge in EDGES]
        self.offsets = {edge: sum(lengths[:i]) for i, edge in enumerate(EDGES)}
        self.ring = sum(lengths)  # ft
        self.limit = self.sumo.lane.getMaxSpeed(f"{EDGES[0]}_0") / FT  # ft/s
        self._place_traffic(np.random.default_rng(seed))
        for _ in range(round(warmup / s.dt)):
            self.sumo.simulationStep()
        if self.sumo.vehicle.getIDCount() != s.traffic_cars + 1:
            raise IcarusError(f"SUMO inserted {self.sumo.vehicle.getIDCount()} of {s.traffic_cars + 1} vehicles: "
                              "the density is too high for the ring")
        self.sumo.vehicle.setSpeedMode(AGENT, 0)  # the skill's speed, unchecked: its own actions can collide
        self.sumo.vehicle.setLaneChangeMode(AGENT, 0b01_0000_0000)  # only the skill's changes, into a free gap
        self.command = 0.0
        self.change_cycles = 0  # cycles left of a lane change under way
        self.target_index = None
        self.held: dict[str, int] = {}  # traffic cars kept in their lanes while the agent changes: their own modes
        self.started_change = self.cutoff = self.collided = False
        self.passed_now, self.last_action = 0, None
        self.relative: dict[str, float] = {}  # cars near the agent: how far their front is ahead of its own (ft)
        self._register()
        self.observe()
        self.features = self._features()

    def _place_traffic(self, rng: np.random.Generator) -> None:
        """Every vehicle at rest in an evenly spaced slot in a random lane; the agent in a random one."""
        s, vehicle = self.settings, self.sumo.vehicle
        slots = s.traffic_cars + 1
        lanes, agent_slot = rng.integers(0, s.lanes, slots), int(rng.integers(slots))
        half = s.road_length / len(EDGES)
        for slot in range(slots):
            x = slot * s.road_length / slots
            edge = EDGES[int(x // half)]
            name, kind = (AGENT, "agent") if slot == agent_slot else (f"car{slot}", "traffic")
            vehicle.add(name, f"from-{edge}", typeID=kind, depart="0", departLane=str(int(lanes[slot])),
                        departPos=f"{(x % half + s.car_length) * FT:.3f}", departSpeed="0")

    def _register(self) -> None:
        sensors, actions = self._sensors(), self._actions()
        for spec in SENSORS:
            self.add_sensor(spec.name, sensors[spec.name], spec.arities, spec.returns, spec.doc)
        for spec in ACTIONS:
            self.add_action(spec.name, actions[spec.name], spec.arities, spec.doc)
        for name, doc in features.FEATURES.items():
            self.add_feature(name, lambda name=name: self.features[name], doc, name in features.CONDITIONS)

    def _sensors(self) -> dict[str, Callable]:
        a = self.settings.agent
        return {
            "velocity": self.sense_velocity, "target-speed": lambda: a.target_speed, "lane": self.sense_lane,
            "car-ahead-center": lambda: self._car(self.ahead[0]), "car-behind-center": lambda: self._car(self.behind[0]),
            "car-ahead-left": lambda: self._car(self.ahead.get(LEFT)),
            "car-behind-left": lambda: self._car(self.behind.get(LEFT)),
            "car-ahead-right": lambda: self._car(self.ahead.get(RIGHT)),
            "car-behind-right": lambda: self._car(self.behind.get(RIGHT)),
            "distance-ahead": lambda: self._gap(self.ahead[0]), "distance-behind": lambda: self._gap(self.behind[0]),
            "distance": self.sense_distance, "time-to-impact": self.sense_time_to_impact,
            "time-to-impact-behind": self.sense_time_to_impact_behind,
            "lane-clear-left": lambda: self._lane_clear(LEFT), "lane-clear-right": lambda: self._lane_clear(RIGHT),
            "cars-near-left": lambda: self._near(LEFT), "cars-near-right": lambda: self._near(RIGHT),
            "nearby-cars": self.sense_nearby_cars, "changing-lanes": lambda: self.change_cycles > 0,
        }

    def _actions(self) -> dict[str, Callable]:
        a = self.settings.agent
        return {"accelerate": lambda: self._command(a.accelerate), "decelerate": lambda: self._command(-a.decelerate),
                "hard-brake": lambda: self._command(-a.hard_brake), "cruise": lambda: self._command(0.0),
                "change-left": lambda: self._change(LEFT, "left"), "change-right": lambda: self._change(RIGHT, "right")}

    # -- the cycle ---------------------------------------------------------------------

    def execute(self, action) -> None:
        """Apply the cycle's action; None (the program returned no action) cruises."""
        self._check_open()
        super().execute(action)

    def advance(self) -> dict[str, float]:
        """Set the agent's speed by its command, step SUMO once, and read the new state; return its reward
        features (as the freeway's world does)."""
        self._check_open()
        s, vehicle = self.settings, self.sumo.vehicle
        speed = min(max(self.v + self.command * s.dt, 0.0), s.agent.max_speed * MPH)
        vehicle.setSpeed(AGENT, speed * FT)
        self.sumo.simulationStep()
        self.collided = any(AGENT in (c.collider, c.victim) for c in self.sumo.simulation.getCollisions())
        if self.change_cycles > 0:
            self.change_cycles -= 1
            if self.change_cycles == 0:
                self._release_held()
        self.observe()
        self.passed_now = self._overtaken()
        self.features = self._features()
        return self.features

    def feature_values(self) -> dict[str, float]:
        return self.features  # of the state the last step led to, measured once by advance()

    def observe(self) -> None:
        """The agent's speed, lane and nearest cars ahead and behind in its lane and the adjacent ones."""
        vehicle, reach = self.sumo.vehicle, self.settings.sensing.range
        self.v = vehicle.getSpeed(AGENT) / FT
        self.index = vehicle.getLaneIndex(AGENT)
        self.x = self.position(AGENT)
        self.ahead = {0: self._within(self._nearest([vehicle.getLeader(AGENT, reach * FT)], ahead=True))}
        self.behind = {0: self._within(self._nearest([vehicle.getFollower(AGENT, reach * FT)], ahead=False))}
        for side, bits in ((LEFT, 0b000), (RIGHT, 0b001)):
            if 0 <= self.index + side < self.settings.lanes:
                self.behind[side] = self._within(self._nearest(vehicle.getNeighbors(AGENT, bits), ahead=False))
                self.ahead[side] = self._within(self._nearest(vehicle.getNeighbors(AGENT, bits | 0b010), ahead=True))

    def _overtaken(self) -> int:
        """Traffic cars whose front went from behind the agent's to ahead of it this cycle.

        Followed from cycle to cycle while within ``TRACKED`` ft: SUMO names a car alongside neither a
        leader nor a follower, so the neighbours alone would miss the moment it passes."""
        before = self.relative
        cars = set(before) | {car for table in (self.ahead, self.behind) for car, _ in table.values() if car}
        now = {car: self._offset(car) for car in cars}
        self.relative = {car: rel for car, rel in now.items() if abs(rel) <= TRACKED}
        return sum(1 for car, rel in now.items() if car in before and before[car] < 0 <= rel)

    def position(self, car: str) -> float:
        """Where ``car``'s front bumper is on the ring (ft from the start of edge a)."""
        vehicle = self.sumo.vehicle
        return self.offsets[vehicle.getRoadID(car)] + vehicle.getLanePosition(car) / FT

    def _nearest(self, found, ahead: bool) -> tuple[str | None, float]:
        """Of the cars SUMO names, the nearest and its bumper-to-bumper gap (ft), measured on the ring."""
        s, best = self.settings, (None, math.inf)
        for entry in found:
            if not entry or not entry[0]:
                continue
            car = entry[0]
            rel = (self.position(car) - self.x) % self.ring if ahead else (self.x - self.position(car)) % self.ring
            gap = rel - s.car_length
            if gap < best[1]:
                best = (car, gap)
        return best

    def _within(self, nearest: tuple[str | None, float]) -> tuple[str | None, float]:
        return nearest if nearest[1] <= self.settings.sensing.range else (None, math.inf)

    # -- sensors (mph, ft, s) ---------------------------------------------------------------

    def sense_velocity(self, car: str | None = None):
        if car is None:
            return self.v / MPH
        return self.sumo.vehicle.getSpeed(car) / FT / MPH

    def sense_lane(self):
        index = self.target_index if self.change_cycles > 0 else self.index
        return self.settings.lanes - index

    @property
    def agent_lane(self) -> int:
        """The agent's lane counted from 0 at the left, as the freeway's metrics record it (``freeway/run.py``)."""
        return self.sense_lane() - 1

    def following_gap(self) -> float | None:
        """The gap to the car ahead in the agent's lane, if one is within sensor range (for metrics)."""
        return self._gap(self.ahead[0])

    def _car(self, neighbour):
        return None if neighbour is None else neighbour[0]

    def _gap(self, neighbour):
        return None if neighbour is None or neighbour[0] is None else neighbour[1]

    def _offset(self, car: str) -> float:
        """How far ``car``'s front is ahead of the agent's (ft; behind: negative), the shorter way round the ring."""
        half = self.ring / 2
        return (self.position(car) - self.x + half) % self.ring - half

    def sense_distance(self, car: str):
        rel = self._offset(car)
        return math.copysign(max(abs(rel) - self.settings.car_length, 0.0), rel)

    def _speed(self, car: str) -> float:
        return self.sumo.vehicle.getSpeed(car) / FT

    def sense_time_to_impact(self):
        car, gap = self.ahead[0]
        if car is None:
            return None
        closing = self.v - self._speed(car)
        return min(max(gap, 0.0) / closing, self.settings.sensing.tti_cap) if closing > 1e-9 else None

    def sense_time_to_impact_behind(self):
        car, gap = self.behind[0]
        if car is None:
            return None
        closing = self._speed(car) - self.v
        return min(max(gap, 0.0) / closing, self.settings.sensing.tti_cap) if closing > 1e-9 else None

    def _lane_clear(self, side: int) -> bool:
        s, a = self.settings, self.settings.agent
        if self.change_cycles > 0 or side not in self.ahead:
            return False
        car, gap = self.ahead[side]
        if car is not None:
            if gap < a.safe_gap_ahead:
                return False
            if idm_scalar(self.v, a.target_speed * MPH, gap, self._speed(car), s.idm) < -s.mobil.safe_decel:
                return False
        car, gap = self.behind[side]
        if car is not None:
            if gap < a.safe_gap_behind:
                return False
            desired = self.sumo.vehicle.getSpeedFactor(car) * self.limit
            if idm_scalar(self._speed(car), desired, gap, self.v, s.idm) < -s.mobil.safe_decel:
                return False
        return True

    def _near(self, side: int):
        if side not in self.ahead:
            return None
        near = self.settings.sensing.nearby_range
        return sum(1 for table in (self.ahead, self.behind) if table[side][0] is not None and table[side][1] <= near)

    def sense_nearby_cars(self):
        near = self.settings.sensing.nearby_range
        return sum(1 for table in (self.ahead, self.behind) for car, gap in table.values()
                   if car is not None and gap <= near)

    def _being_passed(self) -> int:
        s, count = self.settings, 0
        for side in (LEFT, RIGHT):
            car, gap = self.behind.get(side, (None, math.inf))
            if car is not None and gap <= s.sensing.cutoff_range and self._speed(car) > self.v:
                count += 1
        return count

    def _features(self) -> dict[str, float]:
        s = self.settings
        return features.measure(
            time_to_impact=self.sense_time_to_impact(), time_to_impact_behind=self.sense_time_to_impact_behind(),
            velocity=self.v / MPH, target_speed=s.agent.target_speed, command=self.command / MPH,
            started_change=self.started_change, nearby_cars=self.sense_nearby_cars(), passed=self.passed_now,
            being_passed=self._being_passed(), cutoff=self.cutoff, distance_ahead=self._gap(self.ahead[0]),
            collided=self.collided, sensing=s.sensing)

    # -- actions ---------------------------------------------------------------------------

    def _command(self, mph_per_s: float) -> None:
        """Speed up (+) or slow down (-) at this rate this cycle."""
        self.command = mph_per_s * MPH

    def _change(self, side: int, name: str) -> None:
        s, a = self.settings, self.settings.agent
        if side not in self.ahead:
            raise IllegalAction(f"change-{name}: there is no lane to the {name} of lane {self.sense_lane()}")
        if self.change_cycles > 0:
            raise IllegalAction(f"change-{name}: a lane change is already under way")
        for (car, gap), where in ((self.ahead[side], "ahead"), (self.behind[side], "behind")):
            if car is not None and gap < a.refuse_gap:
                raise IllegalAction(f"change-{name}: the lane is occupied: {car} is {gap:.1f} ft {where}")
        car, gap = self.behind[side]
        self.cutoff = bool(car is not None and gap <= s.sensing.cutoff_range and self._speed(car) > self.v)
        self.target_index = self.index + side
        self._hold_merging_traffic()
        self.sumo.vehicle.changeLane(AGENT, self.target_index, a.lane_change_time)
        self.change_cycles = round(a.lane_change_time / s.dt)
        self.started_change = True
        self.command = 0.0

    def _hold_merging_traffic(self) -> None:
        """Keep in their lanes, until the agent's change is done, the traffic cars that could merge into its
        target lane beside it: those in the lanes on either side of the target within the built-in world's
        conflict distance (``conflict_gap``, 90 ft).

        The built-in world never lets two cars merge into one lane that close in one round. SUMO's cars
        decide in the step the agent's change starts, before it shows in the target lane, so without this
        a car two lanes over could start the same merge in the same step: a side collision no sensor of
        the skill could have foreseen (the road-rage driver at SUMO seed 5104, docs/sumo.md)."""
        vehicle, conflict = self.sumo.vehicle, conflict_gap(self.settings)
        for car in vehicle.getIDList():
            if car == AGENT or abs(vehicle.getLaneIndex(car) - self.target_index) != 1:
                continue
            if abs(self._offset(car)) < conflict:
                self.held.setdefault(car, vehicle.getLaneChangeMode(car))
                vehicle.setLaneChangeMode(car, 0)  # no lane change of its own

    def _release_held(self) -> None:
        for car, mode in self.held.items():
            self.sumo.vehicle.setLaneChangeMode(car, mode)
        self.held.clear()

    def tally(self):
        """What ``icarus run`` and ``train`` report: every world's tally and the freeway's behaviour metrics."""
        from .metrics import SumoTally

        return SumoTally(self)

    # -- the simulation's lifetime ------------------------------------------------------------

    def _check_open(self) -> None:
        if self.closed:
            raise IcarusError("this SUMO world was closed: libsumo runs one simulation per process, and a newer "
                              "SumoWorld took its place")

    def close(self) -> None:
        """End the simulation (in a process forked from the one that made it, as a pool worker, this
        process's copy of it)."""
        if not self.closed:
            self.sumo.close()
            self.closed = True
        if self in _live:
            _live.remove(self)


@atexit.register
def _close_live() -> None:
    for world in list(_live):
        world.close()
