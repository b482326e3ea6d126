"""The freeway world: the agent's car on the road, its contacts, sensors and actions.

The state has three owners: the road (``road.py``: the traffic and the order
of the cars), the agent's neighbourhood (``neighbourhood.py``: the nearest
car ahead and behind in each lane) and this world (the agent's car, what it
senses, what it does). A cycle is: the interpreter reads the sensors (the
state after the last step), :meth:`FreewayWorld.execute` applies the chosen
action, and :meth:`FreewayWorld.advance` steps the traffic, then the agent's
car, settles contacts between them, finds the neighbours again and measures
the reward features (``features.py``). Traffic reacts to what the agent did
with one cycle's delay (0.2 s), like a driver's reaction time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..errors import IcarusError
from . import features
from .neighbourhood import Neighbourhood
from .params import MPH, FreewaySettings
from .road import Road
from .traffic import idm_scalar
from .vocabulary import ACTIONS, SENSORS, DrivingWorld

LANE_NAMES = ("left", "center", "right")
# Raised whenever this code (or the road's, the traffic's) changes what a seed gives, so that an
# experiment does not reuse runs saved before (experiments/worlds.py). Settings are fingerprinted anyway.
BEHAVIOUR = 1


class IllegalAction(IcarusError):
    """An action the world refuses: changing lanes into a wall, an occupied gap, or mid-change."""


class Car:
    """A traffic car as a sensor returns it: a handle whose ``id`` indexes the road's arrays."""

    __slots__ = ("id",)

    def __init__(self, car_id: int):
        self.id = car_id

    def __repr__(self) -> str:
        return f"car{self.id}"


class FreewayWorld(DrivingWorld):
    """A three-lane ring road of traffic and one agent car, fixed by ``settings`` and ``seed``."""

    def __init__(self, settings: FreewaySettings | None = None, seed: int = 0, warmup: float = 60.0):
        self._initialise(settings or FreewaySettings(), seed, warmup, None)

    def _initialise(self, settings: FreewaySettings, seed: int, warmup: float, scene) -> None:
        super().__init__()
        self.settings = s = settings
        self.rng = np.random.default_rng(seed)
        self.seed = seed
        self.cycle = 0
        self.time = 0.0
        self.road = Road(s, self.rng)
        self.n = self.road.n
        self.cars = [Car(i) for i in range(self.n)]
        self.neighbourhood = Neighbourhood(s)
        # The agent's car. Until it is placed, traffic drives alone to settle into lanes.
        self.agent_lane = 1
        self.agent_from: int | None = None  # the lane being left, during a lane change
        self.change_time = 0.0  # what is left of the lane change (s)
        self.ax, self.av = 0.0, 0.0  # position (ft) and speed (ft/s)
        self.command = 0.0  # commanded acceleration this cycle (ft/s^2)
        self.present = False
        self.warmup_cycles = 0 if scene is not None else int(warmup / s.dt)  # steps of traffic alone, first
        if scene is not None:
            self._set_scene(*scene)
        else:
            for _ in range(self.warmup_cycles):
                self._step()
            self._place_agent()
        self.started_change = False
        self.cutoff = False
        self.collided = False
        self.passed_now = 0
        self.last_action: str | None = None
        self.observe()
        self.features = self._features()
        self._register()
        self.reward_features, self.conditions = features.FEATURES, set(features.CONDITIONS)

    @classmethod
    def from_scene(cls, cars: list[tuple[int, float, float]], agent: tuple[int, float, float],
                   settings: FreewaySettings | None = None, desired: list[float] | None = None) -> FreewayWorld:
        """A world in a given state, for tests and for exploring a situation.

        ``cars`` are (lane, position ft, speed mph) with lanes 0 left to 2
        right; ``agent`` likewise; ``desired`` the cars' desired speeds (mph,
        default their speeds). The ring keeps ``settings.road_length``.
        """
        base = settings or FreewaySettings()
        if desired is not None and (len(desired) != len(cars) or min(desired, default=1.0) <= 0):
            raise ValueError("scene: give each car a positive desired speed")
        density = len(cars) * 5280.0 / (base.lanes * base.road_length)
        world = cls.__new__(cls)
        s = replace(base, density=density)
        if s.traffic_cars != len(cars):  # the rounding in traffic_cars must give back len(cars)
            raise ValueError("scene: cannot express this many cars as a density")
        world._initialise(s, seed=0, warmup=0.0, scene=(cars, agent, desired))
        return world

    # -- set-up ------------------------------------------------------------

    def _set_scene(self, cars, agent, desired) -> None:
        self.road.set_scene(cars, desired)
        self.agent_lane = int(agent[0])
        self.ax, self.av = float(agent[1]) % self.settings.road_length, float(agent[2]) * MPH
        self.present = True

    def _place_agent(self) -> None:
        """Into the largest gap of a random lane, near the front of it so the follower has room to brake."""
        s = self.settings
        self.agent_lane = int(self.rng.integers(s.lanes))
        self.av = float(self.rng.uniform(0.0, s.agent.target_speed)) * MPH
        gap = self.road.largest_gap(self.agent_lane)
        if gap is None:
            self.ax = float(self.rng.uniform(0, s.road_length))
        else:
            leader_x, length = gap
            room = length - 2 * s.car_length
            self.ax = float((leader_x - s.car_length - min(60.0, 0.25 * room)) % s.road_length)
        self.present = True

    def _register(self) -> None:
        """Each name of vocabulary.py with its function here."""
        sensors, actions = self._sensors(), self._actions()
        for spec in SENSORS:
            self.add_sensor(spec.name, sensors.pop(spec.name), spec.arities, spec.returns, spec.doc)
        for spec in ACTIONS:
            self.add_action(spec.name, actions.pop(spec.name), spec.arities, spec.doc)
        if sensors or actions:
            raise TypeError(f"vocabulary.py does not declare {', '.join((*sensors, *actions))}")

    def _sensors(self) -> dict[str, Callable]:
        """The function behind each sensor (mph, ft, s); the longer ones are the methods below."""
        nb, car = self.neighbourhood, self._car
        return {
            "velocity": self.sense_velocity,
            "target-speed": lambda: self.settings.agent.target_speed,
            "lane": lambda: self.agent_lane + 1,
            "car-ahead-center": lambda: car(nb.closest_ahead),
            "car-behind-center": lambda: car(nb.closest_behind),
            "car-ahead-left": lambda: car(nb.in_lane(nb.ahead, self.agent_lane - 1)),
            "car-behind-left": lambda: car(nb.in_lane(nb.behind, self.agent_lane - 1)),
            "car-ahead-right": lambda: car(nb.in_lane(nb.ahead, self.agent_lane + 1)),
            "car-behind-right": lambda: car(nb.in_lane(nb.behind, self.agent_lane + 1)),
            "distance-ahead": self.sense_distance_ahead,
            "distance-behind": lambda: None if nb.closest_behind is None else nb.closest_behind[1],
            "distance": self.sense_distance,
            "time-to-impact": self.sense_time_to_impact,
            "time-to-impact-behind": self.sense_time_to_impact_behind,
            "lane-clear-left": lambda: self._lane_clear(-1),
            "lane-clear-right": lambda: self._lane_clear(1),
            "cars-near-left": lambda: nb.near[self.agent_lane - 1] if self.agent_lane > 0 else None,
            "cars-near-right": lambda: nb.near[self.agent_lane + 1] if self.agent_lane + 1 < self.settings.lanes else None,
            "nearby-cars": self.sense_nearby_cars,
            "changing-lanes": lambda: self.agent_from is not None,
        }

    def _actions(self) -> dict[str, Callable]:
        """The function behind each primitive action."""
        agent = self.settings.agent
        return {
            "accelerate": lambda: self._command(agent.accelerate),
            "decelerate": lambda: self._command(-agent.decelerate),
            "hard-brake": lambda: self._command(-agent.hard_brake),
            "cruise": lambda: self._command(0.0),
            "change-left": lambda: self._change(-1, "left"),
            "change-right": lambda: self._change(1, "right"),
        }

    # -- the step -------------------------------------------------------------

    def _step(self) -> None:
        """One time step: the traffic, then the agent's car, then the contacts between them."""
        road = self.road
        if self.present:
            road.enter(self.ax, self.av, self.agent_lane, self.agent_from)
        dx = road.step(self.cycle % self.settings.mobil.interval == 0)
        if self.present:
            agent_dx = self._drive()
            self._resolve_contacts(dx, agent_dx)
            self.passed_now = self.neighbourhood.passed(road, self.ax)
        self.cycle += 1

    def _drive(self) -> float:
        """Move the agent's car by its command; return how far it went (ft)."""
        s, a = self.settings, self.settings.agent
        v_old = self.av
        self.av = min(max(self.av + self.command * s.dt, 0.0), a.max_speed * MPH)
        agent_dx = (v_old + self.av) * 0.5 * s.dt
        self.ax = (self.ax + agent_dx) % s.road_length
        if self.agent_from is not None:
            self.change_time -= s.dt
            if self.change_time <= 1e-9:
                self.agent_from = None
        return agent_dx

    def _resolve_contacts(self, dx: np.ndarray, agent_dx: float) -> None:
        """Detect the agent touching a car ahead or behind in a lane it occupies; separate them.

        Read from the order and gaps the traffic's step used, before it moved.
        """
        s, road, n = self.settings, self.road, self.n
        layout, x, v = road.layout, road.x, road.v
        self.collided = False
        leaders, followers = layout.leaders, layout.followers  # Python ints: a numpy scalar costs more
        for entry in range(n, road.m):
            ahead = leaders[entry]
            if ahead < n:  # the agent's car would run into traffic car `ahead`
                gap = float(layout.ahead[entry])
                if gap + float(dx[ahead]) - agent_dx < s.car_length and gap < s.road_length:
                    self.collided = True
                    self.ax = (float(x[ahead]) - s.car_length - 0.01) % s.road_length
                    self.av = min(self.av, float(v[ahead]))
            behind = followers[entry]
            if behind < n and leaders[behind] == entry:
                if float(layout.ahead[behind]) + agent_dx - float(dx[behind]) < s.car_length:
                    self.collided = True
                    x[behind] = (self.ax - s.car_length - 0.01) % s.road_length
                    v[behind] = min(float(v[behind]), self.av)

    def advance(self) -> dict[str, float]:
        """Move every car one time step; return the reward features of the new state."""
        self._step()
        self.time += self.settings.dt
        self.observe()
        self.features = self._features()
        return self.features

    def feature_values(self) -> dict[str, float]:
        return self.features  # of the state the last step led to, measured once by advance()

    def observe(self) -> None:
        """Find the agent's neighbours for the state after the step."""
        self.road.enter(self.ax, self.av, self.agent_lane, self.agent_from)
        self.neighbourhood.update(self.road, self.ax, self._occupied_lanes())

    def _occupied_lanes(self) -> tuple[int, ...]:
        return (self.agent_lane,) if self.agent_from is None else (self.agent_lane, self.agent_from)

    # -- sensors (mph, ft, s) ----------------------------------------------

    def sense_velocity(self, car: Car | None = None):
        if car is None:
            return self.av / MPH
        return float(self.road.v[car.id]) / MPH

    def _car(self, neighbour):
        return None if neighbour is None else self.cars[neighbour[0]]

    def sense_distance_ahead(self):
        near = self.neighbourhood.closest_ahead
        return None if near is None else near[1]

    def sense_distance(self, car: Car):
        L = self.settings.road_length
        rel = (float(self.road.x[car.id]) - self.ax + L / 2) % L - L / 2
        return math.copysign(max(abs(rel) - self.settings.car_length, 0.0), rel)

    def sense_time_to_impact(self):
        near = self.neighbourhood.closest_ahead
        if near is None:
            return None
        closing = self.av - float(self.road.v[near[0]])
        return min(max(near[1], 0.0) / closing, self.settings.sensing.tti_cap) if closing > 1e-9 else None

    def sense_time_to_impact_behind(self):
        near = self.neighbourhood.closest_behind
        if near is None:
            return None
        closing = float(self.road.v[near[0]]) - self.av
        return min(max(near[1], 0.0) / closing, self.settings.sensing.tti_cap) if closing > 1e-9 else None

    def _lane_clear(self, offset: int) -> bool:
        s, a, road = self.settings, self.settings.agent, self.road
        l = self.agent_lane + offset
        if self.agent_from is not None or not 0 <= l < s.lanes:
            return False
        ahead, behind = self.neighbourhood.ahead[l], self.neighbourhood.behind[l]
        if ahead is not None:
            car, gap = ahead
            if gap < a.safe_gap_ahead:
                return False
            # Nor may the agent have to brake hard for its new leader (IDM, at its target speed).
            brake = idm_scalar(self.av, a.target_speed * MPH, gap, float(road.v[car]), s.idm)
            if brake < -s.mobil.safe_decel:
                return False
        if behind is not None:
            car, gap = behind
            if gap < a.safe_gap_behind:
                return False
            brake = idm_scalar(float(road.v[car]), float(road.v0[car]), gap, self.av, s.idm)
            if brake < -s.mobil.safe_decel:
                return False
        return True

    def sense_nearby_cars(self):
        l = self.agent_lane
        return sum(self.neighbourhood.near[max(0, l - 1):l + 2])

    def _being_passed(self) -> int:
        """Faster cars close behind in the lanes beside the agent's, about to overtake it.

        A persistent condition, where ``passed`` is an event: the paper's road-rage driver
        learned far better from being penalised while it was being passed (section 3.5)."""
        s, nb, count, occupied = self.settings, self.neighbourhood, 0, self._occupied_lanes()
        for offset in (-1, 1):
            if self.agent_lane + offset in occupied:  # mid lane change, the lane being left is not beside it
                continue
            neighbour = nb.in_lane(nb.behind, self.agent_lane + offset)
            if neighbour is not None and neighbour[1] <= s.sensing.cutoff_range and float(self.road.v[neighbour[0]]) > self.av:
                count += 1
        return count

    def following_gap(self) -> float | None:
        """The gap to the car ahead in the agent's lane, if one is within sensor range (for metrics)."""
        return self.sense_distance_ahead()

    def _features(self) -> dict[str, float]:
        s = self.settings
        return features.measure(
            time_to_impact=self.sense_time_to_impact(), time_to_impact_behind=self.sense_time_to_impact_behind(),
            velocity=self.sense_velocity(), target_speed=s.agent.target_speed, command=self.command / MPH,
            started_change=self.started_change, nearby_cars=self.sense_nearby_cars(), passed=self.passed_now,
            being_passed=self._being_passed(), cutoff=self.cutoff, distance_ahead=self.sense_distance_ahead(),
            collided=self.collided, sensing=s.sensing)

    # -- actions ------------------------------------------------------------

    def _command(self, mph_per_s: float) -> None:
        """Speed up (+) or slow down (-) at this rate until the next action."""
        self.command = mph_per_s * MPH

    def _change(self, offset: int, side: str) -> None:
        s, a, nb = self.settings, self.settings.agent, self.neighbourhood
        target = self.agent_lane + offset
        if not 0 <= target < s.lanes:
            raise IllegalAction(f"change-{side}: there is no lane to the {side} of the {LANE_NAMES[self.agent_lane]} lane")
        if self.agent_from is not None:
            raise IllegalAction(f"change-{side}: a lane change is already under way")
        for neighbour, where in ((nb.ahead[target], "ahead"), (nb.behind[target], "behind")):
            if neighbour is not None and neighbour[1] < a.refuse_gap:
                raise IllegalAction(f"change-{side}: the {LANE_NAMES[target]} lane is occupied: "
                                    f"car {neighbour[0]} is {neighbour[1]:.1f} ft {where}")
        behind = nb.behind[target]
        self.cutoff = bool(behind is not None and behind[1] <= s.sensing.cutoff_range
                           and float(self.road.v[behind[0]]) > self.av)
        self.agent_from, self.agent_lane = self.agent_lane, target
        self.change_time = a.lane_change_time
        self.started_change = True
        self.command = 0.0

    # -- checkpoints --------------------------------------------------------------

    def state(self) -> dict:
        """Everything this world's future depends on, as JSON values (``icarus_lang/checkpoint.py``)."""
        return {
            "seed": self.seed, "rng": self.rng.bit_generator.state, "cycle": self.cycle, "time": self.time,
            **self.road.state(), "present": self.present,
            "agent": {"lane": self.agent_lane, "from": self.agent_from, "change_time": self.change_time,
                      "x": self.ax, "v": self.av, "command": self.command},
            **self.neighbourhood.state(), "started_change": self.started_change, "cutoff": self.cutoff,
            "collided": self.collided, "passed_now": self.passed_now, "last_action": self.last_action,
            "features": dict(self.features),
        }

    def restore(self, state: dict) -> None:
        """Put this world (built with the same settings) into the state :meth:`state` described."""
        agent = state["agent"]
        self.agent_lane = int(agent["lane"])
        self.agent_from = None if agent["from"] is None else int(agent["from"])
        self.change_time, self.ax, self.av = float(agent["change_time"]), float(agent["x"]), float(agent["v"])
        self.command = float(agent["command"])
        self.present = bool(state["present"])
        self.road.restore(state, (self.agent_lane, self.agent_from) if self.present else None)
        self.rng.bit_generator.state = state["rng"]
        self.seed, self.cycle, self.time = int(state["seed"]), int(state["cycle"]), float(state["time"])
        self.neighbourhood.restore(state)
        self.started_change, self.cutoff = bool(state["started_change"]), bool(state["cutoff"])
        self.collided, self.passed_now = bool(state["collided"]), int(state["passed_now"])
        self.last_action = state["last_action"]
        self.features = {str(k): float(v) for k, v in state["features"].items()}
