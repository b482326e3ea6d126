"""The freeway world: traffic, the agent's car, its sensors and actions, reward features.

A cycle is: the interpreter reads the sensors (the state after the last
step), :meth:`FreewayWorld.execute` applies the chosen action, and
:meth:`FreewayWorld.advance` moves every car one time step and computes
the reward features. Traffic reacts to what the agent did with one cycle's
delay (0.2 s), like a driver's reaction time.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..errors import IcarusError
from ..world import World
from . import kernels
from .params import MOBIL, MPH, FreewaySettings
from .traffic import Layout, Moves, candidate_moves, idm_scalar, resolve_conflicts
from .vocabulary import ACTIONS, SENSORS

LANE_NAMES = ("left", "center", "right")


class IllegalAction(IcarusError):
    """An action the world refuses: changing lanes into a wall, an occupied gap, or mid-change."""


class Car:
    """A traffic car as a sensor returns it: a handle whose ``id`` indexes the traffic arrays."""

    __slots__ = ("id",)

    def __init__(self, car_id: int):
        self.id = car_id

    def __repr__(self) -> str:
        return f"car{self.id}"


class FreewayWorld(World):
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
        n = s.traffic_cars
        self.n = n
        self.cars = [Car(i) for i in range(n)]
        # Traffic: lanes in turn, evenly spaced with jitter, desired speeds truncated normal.
        lane = np.arange(n) % s.lanes
        per_lane = np.bincount(lane, minlength=s.lanes)
        x = np.empty(n)
        for l in range(s.lanes):
            ids = np.flatnonzero(lane == l)
            spacing = s.road_length / max(per_lane[l], 1)
            jitter = self.rng.uniform(-0.2, 0.2, len(ids)) * spacing
            x[ids] = (np.arange(len(ids)) * spacing + jitter + l * spacing / s.lanes) % s.road_length
        # Entries n and n+1 of these arrays are the agent's car in the lanes it occupies
        # (see traffic.py); x, v, v0 and lane are views of the traffic part.
        self.X, self.V = np.zeros(n + 2), np.zeros(n + 2)
        self.V0 = np.full(n + 2, s.agent.target_speed * MPH)
        self.LANE = np.zeros(n + 2, dtype=np.int64)
        self.x, self.v, self.v0, self.lane = self.X[:n], self.V[:n], self.V0[:n], self.LANE[:n]
        self.x[:], self.lane[:] = x, lane
        self.v0[:] = self._desired_speeds(n) * MPH
        self.v[:] = self.v0 * 0.8
        self.home = self._home_lanes()
        # The agent's car. Until it is placed, traffic drives alone to settle into lanes.
        self.agent_lane = 1
        self.agent_from: int | None = None
        self.change_time = 0.0
        self.ax, self.av = 0.0, 0.0
        self.command = 0.0  # commanded acceleration this cycle (ft/s^2)
        self.present = False
        self._mobil_gap = 2 * (s.car_length + s.agent.safe_gap_ahead)
        self._idm = kernels.idm_constants(s.idm)
        self._accel, self._dx = np.zeros(n + 2), np.zeros(n)
        self._lane_ids = np.arange(s.lanes)
        self._stale = True
        self._moves: Moves | None = None  # the traffic's possible lane changes, until a car changes lane
        self.behind = [None] * s.lanes
        if scene is not None:
            self._set_scene(*scene)
        else:
            for _ in range(int(warmup / s.dt)):
                self._step_traffic()
            self._place_agent()
        self.started_change = False
        self.cutoff = False
        self.collided = False
        self.passed_now = 0
        self.last_action: str | None = None
        self.observe()
        self.features = self._features()
        self._register()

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

    def _desired_speeds(self, n: int) -> np.ndarray:
        s = self.settings
        speeds = self.rng.normal(s.speed_mean, s.speed_sd, n)
        bad = (speeds < s.speed_min) | (speeds > s.speed_max)
        while bad.any():  # truncation by redrawing keeps the normal's shape inside the bounds
            speeds[bad] = self.rng.normal(s.speed_mean, s.speed_sd, bad.sum())
            bad = (speeds < s.speed_min) | (speeds > s.speed_max)
        return speeds

    def _set_scene(self, cars, agent, desired) -> None:
        for i, (lane, x, v) in enumerate(cars):
            self.lane[i], self.x[i], self.v[i] = lane, x % self.settings.road_length, v * MPH
            self.v0[i] = (desired[i] if desired else max(v, 1.0)) * MPH
        self.home = self.lane.copy()  # a scene's cars are where they want to be
        self.agent_lane = int(agent[0])
        self.ax, self.av = float(agent[1]) % self.settings.road_length, float(agent[2]) * MPH
        self.present = True
        self._stale = True

    def _home_lanes(self) -> np.ndarray:
        """Each car's home lane by desired speed: terciles of the desired-speed normal, fastest left."""
        s = self.settings
        edge = 0.4307 * s.speed_sd  # the normal's terciles lie 0.4307 sd either side of its mean
        mph = self.v0 / MPH
        home = np.where(mph > s.speed_mean + edge, 0, np.where(mph < s.speed_mean - edge, s.lanes - 1, 1))
        return home.astype(np.int64)

    def _place_agent(self) -> None:
        """Into the largest gap of a random lane, near the front of it so the follower has room to brake."""
        s = self.settings
        self.agent_lane = int(self.rng.integers(s.lanes))
        self.av = float(self.rng.uniform(0.0, s.agent.target_speed)) * MPH
        ids = np.flatnonzero(self.lane == self.agent_lane)
        if len(ids) == 0:
            self.ax = float(self.rng.uniform(0, s.road_length))
        else:
            order = ids[np.argsort(self.x[ids])]
            xs = self.x[order]
            gaps = (np.roll(xs, -1) - xs) % s.road_length
            if len(ids) == 1:
                gaps[:] = s.road_length
            k = int(np.argmax(gaps))
            leader_x = xs[k] + gaps[k]
            room = gaps[k] - 2 * s.car_length
            self.ax = float((leader_x - s.car_length - min(60.0, 0.25 * room)) % s.road_length)
        self.present = True
        self._stale = True  # the agent's entry joins the order

    def _register(self) -> None:
        for spec in SENSORS:
            method = getattr(self, "sense_" + spec.name.replace("-", "_"))
            self.add_sensor(spec.name, method, spec.arities, spec.returns, spec.doc)
        for spec in ACTIONS:
            self.add_action(spec.name, getattr(self, "act_" + spec.name.replace("-", "_")), spec.arities, spec.doc)

    # -- the structure of the road --------------------------------------------

    def _entries(self) -> int:
        """Write the agent's entries after the traffic's; return how many entries there are."""
        n = self.n
        if not self.present:
            return n
        self.X[n] = self.X[n + 1] = self.ax
        self.V[n] = self.V[n + 1] = self.av
        self.LANE[n] = self.agent_lane
        if self.agent_from is None:
            return n + 1
        self.LANE[n + 1] = self.agent_from
        return n + 2

    def _build_layout(self) -> Layout:
        s = self.settings
        m = self._entries()
        self.m = m
        self.layout = Layout(self.X[:m], self.LANE[:m], s.lanes, s.road_length, s.car_length)
        self._stale = False
        return self.layout

    def _step_traffic(self) -> None:
        s = self.settings
        mobil_now = self.cycle % s.mobil.interval == 0
        if self._stale or not self.present:
            layout = self._build_layout()
        else:
            layout = self.layout
            self._entries()
            if mobil_now:  # MOBIL searches each lane's cars by position
                layout.resort(self.X[:self.m], self.LANE[:self.m])
        m = self.m
        x, v, v0, accel = self.X[:m], self.V[:m], self.V0[:m], self._accel[:m]
        kernels.follow(x, v, v0, layout.leader, layout.alone, s.road_length, s.car_length, *self._idm,
                       layout.ahead, layout.gap, accel)
        if mobil_now:
            if self._moves is None:
                self._moves = candidate_moves(self.lane, self.home, s.lanes, s.mobil.lane_bias)
            for car, new_lane in self._lane_changes(x, v, v0, accel, layout):
                self.lane[car] = new_lane
                self._stale = True
                self._moves = None
        dx = self._dx
        kernels.integrate(self.x, self.v, accel, s.dt, s.road_length, dx)
        if self.present:
            self._step_agent(layout, dx)
        else:
            self.cycle += 1

    def _lane_changes(self, x, v, v0, accel, layout: Layout) -> list[tuple[int, int]]:
        """MOBIL's lane changes this cycle."""
        candidates = self._mobil_candidates(x, v, v0, accel, layout, self.settings.mobil)
        return resolve_conflicts(candidates, x, self.settings.road_length, self._mobil_gap) if candidates else []

    def _mobil_candidates(self, x, v, v0, accel, layout: Layout, mobil: MOBIL) -> list[tuple[float, int, int]]:
        """The moves ``mobil`` allows, as (incentive, car, new lane): traffic.mobil_candidates, compiled."""
        s, moves = self.settings, self._moves
        k = len(moves.car)
        gains, cars, lanes = np.empty(k), np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
        found = kernels.mobil(x, v, v0, accel, layout.key, layout.order, layout.starts, layout.counts,
                              layout.leader, layout.follower, moves.car, moves.lane, moves.bias, s.road_length,
                              s.car_length, *self._idm, mobil.politeness, mobil.threshold, mobil.safe_decel,
                              gains, cars, lanes)
        return list(zip(gains[:found].tolist(), cars[:found].tolist(), lanes[:found].tolist()))

    def _step_agent(self, layout: Layout, dx: np.ndarray) -> None:
        s, a = self.settings, self.settings.agent
        v_old = self.av
        self.av = min(max(self.av + self.command * s.dt, 0.0), a.max_speed * MPH)
        agent_dx = (v_old + self.av) * 0.5 * s.dt
        self.ax = (self.ax + agent_dx) % s.road_length
        if self.agent_from is not None:
            self.change_time -= s.dt
            if self.change_time <= 1e-9:
                self.agent_from = None
                self._stale = True
        self._resolve_contacts(layout, dx, agent_dx)
        self._count_passes()
        self.cycle += 1

    def _resolve_contacts(self, layout: Layout, dx: np.ndarray, agent_dx: float) -> None:
        """Detect the agent touching a car ahead or behind in a lane it occupies; separate them."""
        s, n = self.settings, self.n
        self.collided = False
        leaders, followers = layout.leaders, layout.followers  # Python ints: a numpy scalar costs more
        for entry in range(n, self.m):
            ahead = leaders[entry]
            if ahead < n:  # the agent's car would run into traffic car `ahead`
                gap = float(layout.ahead[entry])
                if gap + float(dx[ahead]) - agent_dx < s.car_length and gap < s.road_length:
                    self.collided = True
                    self.ax = (float(self.x[ahead]) - s.car_length - 0.01) % s.road_length
                    self.av = min(self.av, float(self.v[ahead]))
            behind = followers[entry]
            if behind < n and leaders[behind] == entry:
                if float(layout.ahead[behind]) + agent_dx - float(dx[behind]) < s.car_length:
                    self.collided = True
                    self.x[behind] = (self.ax - s.car_length - 0.01) % s.road_length
                    self.v[behind] = min(float(self.v[behind]), self.av)

    def _count_passes(self) -> None:
        """Cars that were the nearest behind the agent in some lane and are now ahead of it.

        Called after the step, before the neighbourhood is recomputed; two cars
        cannot overtake in one lane within one cycle, so the nearest suffices.
        """
        L, count = self.settings.road_length, 0
        for neighbour in self.behind:
            if neighbour is not None and neighbour[1] <= self.settings.sensing.range:
                rel = (float(self.x[neighbour[0]]) - self.ax + L / 2) % L - L / 2
                count += rel > 0
        self.passed_now = count

    # -- what the agent sees ---------------------------------------------------

    def observe(self) -> None:
        """The agent's neighbourhood: the nearest traffic car ahead and behind in each lane.

        After a re-sort they are looked up; otherwise each is walked on from
        last cycle's (a car moves past the agent at most one place per cycle).
        """
        s = self.settings
        if self._stale:
            layout = self._build_layout()
            above, below = layout.neighbours(self.ax, self._lane_ids)
            order = layout.order.tolist()
            self._slots = [(self._traffic(order[a], 1) if a >= 0 else None,
                            self._traffic(order[b], -1) if b >= 0 else None)
                           for a, b in zip(above.tolist(), below.tolist())]
        else:
            self._entries()  # the agent's entries hold its new position for the next step
            self._slots = [self._walk(slot) for slot in self._slots]
        L, length = s.road_length, s.car_length
        xs, ax = self.x, self.ax
        ahead, behind = [], []
        for car_ahead, car_behind in self._slots:
            if car_ahead is None or car_behind is None:
                ahead.append(None)
                behind.append(None)
                continue
            ahead.append((car_ahead, (float(xs[car_ahead]) - ax) % L - length))
            behind.append((car_behind, (ax - float(xs[car_behind])) % L - length))
        self.ahead, self.behind = ahead, behind  # per lane: (car id, gap ft) or None, unlimited range
        # What several sensors and features share, computed once per state.
        self.closest_ahead = self._closest(ahead)
        self.closest_behind = self._closest(behind)
        r = s.sensing.nearby_range
        self.near = [int(a is not None and a[1] <= r) + int(b is not None and b[1] <= r) for a, b in zip(ahead, behind)]

    def _traffic(self, entry: int, step: int) -> int | None:
        """The first traffic car from ``entry`` on, going to leaders (step 1) or followers (-1)."""
        links = self.layout.leaders if step > 0 else self.layout.followers
        for _ in range(self.m):
            if entry < self.n:
                return entry
            entry = links[entry]
        return None

    def _walk(self, slot):
        """Move a lane's (ahead, behind) pair along its lane until it brackets the agent again.

        The agent is bracketed when, going forward round the ring, it lies
        between the car behind and the car ahead. Otherwise, whichever end
        it is nearer to outside the bracket is the one that was passed.
        """
        car_ahead, car_behind = slot
        if car_ahead is None or car_ahead == car_behind:
            return slot
        L, xs, ax = self.settings.road_length, self.x, self.ax
        for _ in range(self.n):
            x_ahead, x_behind = float(xs[car_ahead]), float(xs[car_behind])
            if (ax - x_behind) % L <= (x_ahead - x_behind) % L:
                break
            if (ax - x_ahead) % L < (x_behind - ax) % L:  # the agent went past the car ahead
                car_ahead, car_behind = self._traffic(self.layout.leaders[car_ahead], 1), car_ahead
            else:  # the car behind went past the agent
                car_ahead, car_behind = car_behind, self._traffic(self.layout.followers[car_behind], -1)
        return car_ahead, car_behind

    def _seen(self, neighbour):
        if neighbour is None or neighbour[1] > self.settings.sensing.range:
            return None
        return neighbour

    def _occupied_lanes(self):
        return (self.agent_lane,) if self.agent_from is None else (self.agent_lane, self.agent_from)

    def _closest(self, table):
        best = None
        for l in self._occupied_lanes():
            seen = self._seen(table[l])
            if seen is not None and (best is None or seen[1] < best[1]):
                best = seen
        return best

    def _side(self, table, offset: int):
        l = self.agent_lane + offset
        if not 0 <= l < self.settings.lanes:
            return None
        return self._seen(table[l])

    # -- sensors (mph, ft, s) ----------------------------------------------

    def sense_velocity(self, car: Car | None = None):
        if car is None:
            return self.av / MPH
        return float(self.v[car.id]) / MPH

    def sense_target_speed(self):
        return self.settings.agent.target_speed

    def sense_lane(self):
        return self.agent_lane + 1

    def _car(self, neighbour):
        return None if neighbour is None else self.cars[neighbour[0]]

    def sense_car_ahead_center(self):
        return self._car(self.closest_ahead)

    def sense_car_behind_center(self):
        return self._car(self.closest_behind)

    def sense_car_ahead_left(self):
        return self._car(self._side(self.ahead, -1))

    def sense_car_behind_left(self):
        return self._car(self._side(self.behind, -1))

    def sense_car_ahead_right(self):
        return self._car(self._side(self.ahead, 1))

    def sense_car_behind_right(self):
        return self._car(self._side(self.behind, 1))

    def sense_distance_ahead(self):
        near = self.closest_ahead
        return None if near is None else near[1]

    def sense_distance_behind(self):
        near = self.closest_behind
        return None if near is None else near[1]

    def sense_distance(self, car: Car):
        L = self.settings.road_length
        rel = (float(self.x[car.id]) - self.ax + L / 2) % L - L / 2
        return math.copysign(max(abs(rel) - self.settings.car_length, 0.0), rel)

    def sense_time_to_impact(self):
        near = self.closest_ahead
        if near is None:
            return None
        closing = self.av - float(self.v[near[0]])
        return min(max(near[1], 0.0) / closing, self.settings.sensing.tti_cap) if closing > 1e-9 else None

    def sense_time_to_impact_behind(self):
        near = self.closest_behind
        if near is None:
            return None
        closing = float(self.v[near[0]]) - self.av
        return min(max(near[1], 0.0) / closing, self.settings.sensing.tti_cap) if closing > 1e-9 else None

    def _lane_clear(self, offset: int) -> bool:
        s, a = self.settings, self.settings.agent
        l = self.agent_lane + offset
        if self.agent_from is not None or not 0 <= l < s.lanes:
            return False
        ahead, behind = self.ahead[l], self.behind[l]
        if ahead is not None:
            car, gap = ahead
            if gap < a.safe_gap_ahead:
                return False
            # Nor may the agent have to brake hard for its new leader (IDM, at its target speed).
            brake = idm_scalar(self.av, a.target_speed * MPH, gap, float(self.v[car]), s.idm)
            if brake < -s.mobil.safe_decel:
                return False
        if behind is not None:
            car, gap = behind
            if gap < a.safe_gap_behind:
                return False
            brake = idm_scalar(float(self.v[car]), float(self.v0[car]), gap, self.av, s.idm)
            if brake < -s.mobil.safe_decel:
                return False
        return True

    def sense_lane_clear_left(self):
        return self._lane_clear(-1)

    def sense_lane_clear_right(self):
        return self._lane_clear(1)

    def sense_cars_near_left(self):
        l = self.agent_lane - 1
        return self.near[l] if l >= 0 else None

    def sense_cars_near_right(self):
        l = self.agent_lane + 1
        return self.near[l] if l < self.settings.lanes else None

    def sense_nearby_cars(self):
        l = self.agent_lane
        return sum(self.near[max(0, l - 1):l + 2])

    def sense_changing_lanes(self):
        return self.agent_from is not None

    # -- actions ------------------------------------------------------------

    def _speed_action(self, mph_per_s: float) -> None:
        self.command = mph_per_s * MPH

    def act_accelerate(self):
        self._speed_action(self.settings.agent.accelerate)

    def act_decelerate(self):
        self._speed_action(-self.settings.agent.decelerate)

    def act_hard_brake(self):
        self._speed_action(-self.settings.agent.hard_brake)

    def act_cruise(self):
        self._speed_action(0.0)

    def _change(self, offset: int, side: str) -> None:
        s, a = self.settings, self.settings.agent
        target = self.agent_lane + offset
        if not 0 <= target < s.lanes:
            raise IllegalAction(f"change-{side}: there is no lane to the {side} of the {LANE_NAMES[self.agent_lane]} lane")
        if self.agent_from is not None:
            raise IllegalAction(f"change-{side}: a lane change is already under way")
        for neighbour, where in ((self.ahead[target], "ahead"), (self.behind[target], "behind")):
            if neighbour is not None and neighbour[1] < a.refuse_gap:
                raise IllegalAction(f"change-{side}: the {LANE_NAMES[target]} lane is occupied: "
                                    f"car {neighbour[0]} is {neighbour[1]:.1f} ft {where}")
        behind = self.behind[target]
        self.cutoff = bool(behind is not None and behind[1] <= s.sensing.cutoff_range
                           and float(self.v[behind[0]]) > self.av)
        self.agent_from, self.agent_lane = self.agent_lane, target
        self.change_time = a.lane_change_time
        self.started_change = True
        self._stale = True
        self.command = 0.0

    def act_change_left(self):
        self._change(-1, "left")

    def act_change_right(self):
        self._change(1, "right")

    def execute(self, action) -> None:
        """Apply the cycle's action; None (the program returned no action) cruises."""
        self.started_change = self.cutoff = False
        self.last_action = None if action is None else action.name
        if action is None:
            self.act_cruise()
        else:
            super().execute(action)

    # -- the step ---------------------------------------------------------------

    def advance(self) -> dict[str, float]:
        """Move every car one time step; return the reward features of the new state."""
        self._step_traffic()
        self.time += self.settings.dt
        self.observe()
        self.features = self._features()
        return self.features

    def _features(self) -> dict[str, float]:
        s = self.settings
        cap = s.sensing.tti_cap
        tti = self.sense_time_to_impact()
        tti_b = self.sense_time_to_impact_behind()
        gap = self.sense_distance_ahead()
        command = self.command / MPH
        return {
            "tti-ahead": (min(tti, cap) - cap) if tti is not None else 0.0,
            "tti-behind": (min(tti_b, cap) - cap) if tti_b is not None else 0.0,
            "speed-deviation": abs(self.av / MPH - s.agent.target_speed),
            "slowing": max(0.0, -command),
            "speeding-up": max(0.0, command),
            "lane-change": 1.0 if self.started_change else 0.0,
            "nearby-cars": float(self.sense_nearby_cars()),
            "passed": float(self.passed_now),
            "being-passed": float(self._being_passed()),
            "cutoff": 1.0 if self.cutoff else 0.0,
            "following-distance": gap if gap is not None else s.sensing.range,
            "collision": 1.0 if self.collided else 0.0,
        }

    def _being_passed(self) -> int:
        """A persistent condition, where ``passed`` is an event: the paper's road-rage driver
        learned far better from being penalised while it was being passed (section 3.5)."""
        s, count, occupied = self.settings, 0, self._occupied_lanes()
        for offset in (-1, 1):
            if self.agent_lane + offset in occupied:  # mid lane change, the lane being left is not beside it
                continue
            neighbour = self._side(self.behind, offset)
            if neighbour is not None and neighbour[1] <= s.sensing.cutoff_range and float(self.v[neighbour[0]]) > self.av:
                count += 1
        return count

    def following_gap(self) -> float | None:
        """The gap to the car ahead in the agent's lane, if one is within sensor range (for metrics)."""
        return self.sense_distance_ahead()

    # -- checkpoints --------------------------------------------------------------

    def state(self) -> dict:
        """Everything this world's future depends on, as JSON values (``icarus_lang/checkpoint.py``).

        Left out: what each step recomputes before reading it (accelerations,
        displacements, the layout's gaps) and MOBIL's candidate moves, which
        are a function of the lanes and home lanes and are rebuilt on demand.
        """
        def neighbour(entry):
            return None if entry is None else [int(entry[0]), float(entry[1])]

        return {
            "seed": self.seed, "rng": self.rng.bit_generator.state, "cycle": self.cycle, "time": self.time,
            "x": self.X.tolist(), "v": self.V.tolist(), "v0": self.V0.tolist(), "lane": self.LANE.tolist(),
            "home": self.home.tolist(), "present": self.present, "stale": self._stale, "entries": self.m,
            "layout": self.layout.state(),
            "agent": {"lane": self.agent_lane, "from": self.agent_from, "change_time": self.change_time,
                      "x": self.ax, "v": self.av, "command": self.command},
            "slots": [list(slot) for slot in self._slots],
            "ahead": [neighbour(e) for e in self.ahead], "behind": [neighbour(e) for e in self.behind],
            "closest_ahead": neighbour(self.closest_ahead), "closest_behind": neighbour(self.closest_behind),
            "near": list(self.near), "started_change": self.started_change, "cutoff": self.cutoff,
            "collided": self.collided, "passed_now": self.passed_now, "last_action": self.last_action,
            "features": dict(self.features),
        }

    def restore(self, state: dict) -> None:
        """Put this world (built with the same settings) into the state :meth:`state` described."""
        def neighbour(entry):
            return None if entry is None else (int(entry[0]), float(entry[1]))

        def optional(value):
            return None if value is None else int(value)

        n = self.n
        if len(state["x"]) != n + 2:
            raise ValueError(f"world: {len(state['x']) - 2} traffic cars, expected {n}")
        self.rng.bit_generator.state = state["rng"]
        self.seed, self.cycle, self.time = int(state["seed"]), int(state["cycle"]), float(state["time"])
        # In place: x, v, v0 and lane are views of these arrays.
        self.X[:], self.V[:], self.V0[:] = state["x"], state["v"], state["v0"]
        self.LANE[:] = state["lane"]
        self.home = np.array(state["home"], dtype=np.int64)
        self.present, self._stale, self.m = bool(state["present"]), bool(state["stale"]), int(state["entries"])
        self.layout = Layout.from_state(state["layout"])
        self._moves = None  # a function of lane and home: rebuilt identically at the next MOBIL decision
        agent = state["agent"]
        self.agent_lane, self.agent_from = int(agent["lane"]), optional(agent["from"])
        self.change_time, self.ax, self.av = float(agent["change_time"]), float(agent["x"]), float(agent["v"])
        self.command = float(agent["command"])
        self._slots = [(optional(a), optional(b)) for a, b in state["slots"]]
        self.ahead = [neighbour(e) for e in state["ahead"]]
        self.behind = [neighbour(e) for e in state["behind"]]
        self.closest_ahead, self.closest_behind = neighbour(state["closest_ahead"]), neighbour(state["closest_behind"])
        self.near = [int(k) for k in state["near"]]
        self.started_change, self.cutoff = bool(state["started_change"]), bool(state["cutoff"])
        self.collided, self.passed_now = bool(state["collided"]), int(state["passed_now"])
        self.last_action = state["last_action"]
        self.features = {str(k): float(v) for k, v in state["features"].items()}
