"""The road: the ring of lanes, its traffic cars as arrays, their order, and the traffic's time step.

Entries 0..n-1 of the arrays are the traffic cars; entries n and n+1 are the
agent's car in the lanes it occupies (see traffic.py). The world says where
its car is with :meth:`Road.enter` and moves it itself: :meth:`Road.step`
moves only the traffic, which sees the agent as a vehicle to brake for and
never changes lanes into it.
"""

from __future__ import annotations

import numpy as np

from . import kernels
from .params import MOBIL, MPH, FreewaySettings
from .traffic import Moves, RoadLayout, candidate_moves, conflict_gap, resolve_conflicts


class Road:
    """A three-lane ring of ``settings.traffic_cars`` cars, set up from ``rng``: lanes in turn,
    evenly spaced with jitter, desired speeds a truncated normal."""

    def __init__(self, settings: FreewaySettings, rng: np.random.Generator):
        self.settings = s = settings
        self.n = n = s.traffic_cars
        lane = np.arange(n) % s.lanes
        per_lane = np.bincount(lane, minlength=s.lanes)
        x = np.empty(n)
        for l in range(s.lanes):
            ids = np.flatnonzero(lane == l)
            spacing = s.road_length / max(per_lane[l], 1)
            jitter = rng.uniform(-0.2, 0.2, len(ids)) * spacing
            x[ids] = (np.arange(len(ids)) * spacing + jitter + l * spacing / s.lanes) % s.road_length
        # The arrays of every entry, the agent's two included; x, v, v0 and lane are views of the traffic's part.
        self.X, self.V = np.zeros(n + 2), np.zeros(n + 2)
        self.V0 = np.full(n + 2, s.agent.target_speed * MPH)
        self.LANE = np.zeros(n + 2, dtype=np.int64)
        self.x, self.v, self.v0, self.lane = self.X[:n], self.V[:n], self.V0[:n], self.LANE[:n]
        self.x[:], self.lane[:] = x, lane
        self.v0[:] = _desired_speeds(s, rng, n) * MPH
        self.rng = rng  # the world's: turnover draws from it, so a checkpoint's stream state covers it
        self.v[:] = self.v0 * 0.8
        self.home = self._home_lanes()
        self.m = n  # entries in use: the traffic's, then the agent's one or two
        self.stale = True  # the order must be sorted afresh before it is used
        self.layout: RoadLayout | None = None
        self._agent_lanes: tuple[int, int | None] | None = None  # (lane, lane being left) when last entered
        self._moves: Moves | None = None  # the traffic's possible lane changes, until a car changes lane
        self._idm = kernels.idm_constants(s.idm)
        self._accel, self._dx = np.zeros(n + 2), np.zeros(n)
        self._mobil_gap = conflict_gap(s)

    def set_scene(self, cars: list[tuple[int, float, float]], desired: list[float] | None) -> None:
        """Put the traffic where a scene says: (lane, position ft, speed mph), desired speeds in mph."""
        for i, (lane, x, v) in enumerate(cars):
            self.lane[i], self.x[i], self.v[i] = lane, x % self.settings.road_length, v * MPH
            self.v0[i] = (desired[i] if desired else max(v, 1.0)) * MPH
        self.home = self.lane.copy()  # a scene's cars are where they want to be
        self.stale = True

    def _home_lanes(self) -> np.ndarray:
        """Each car's home lane by desired speed: terciles of the desired-speed normal, fastest left."""
        s = self.settings
        edge = 0.4307 * s.speed_sd  # the normal's terciles lie 0.4307 sd either side of its mean
        mph = self.v0 / MPH
        home = np.where(mph > s.speed_mean + edge, 0, np.where(mph < s.speed_mean - edge, s.lanes - 1, 1))
        return home.astype(np.int64)

    def largest_gap(self, lane: int) -> tuple[float, float] | None:
        """The largest gap between the cars of ``lane``, as (its leader's position, its length) in ft;
        None if the lane is empty. A car alone in its lane has the whole ring."""
        s = self.settings
        ids = np.flatnonzero(self.lane == lane)
        if len(ids) == 0:
            return None
        order = ids[np.argsort(self.x[ids])]
        xs = self.x[order]
        gaps = (np.roll(xs, -1) - xs) % s.road_length
        if len(ids) == 1:
            gaps[:] = s.road_length
        k = int(np.argmax(gaps))
        return xs[k] + gaps[k], gaps[k]

    # -- the agent's car, as the traffic sees it ------------------------------------

    def enter(self, x: float, v: float, lane: int, from_lane: int | None) -> None:
        """The agent's car is at ``x`` (ft), ``v`` (ft/s), in ``lane`` and, mid lane change, in
        ``from_lane`` too. A change of the lanes it occupies changes the order of the road."""
        n = self.n
        self.X[n] = self.X[n + 1] = x
        self.V[n] = self.V[n + 1] = v
        self.LANE[n] = lane
        if from_lane is None:
            self.m = n + 1
        else:
            self.LANE[n + 1] = from_lane
            self.m = n + 2
        lanes = (lane, from_lane)
        if lanes != self._agent_lanes:
            self._agent_lanes = lanes
            self.stale = True

    # -- the order of the road ----------------------------------------------------

    def build(self) -> RoadLayout:
        """Sort the entries in use afresh."""
        s, m = self.settings, self.m
        self.layout = RoadLayout(self.X[:m], self.LANE[:m], s.lanes, s.road_length, s.car_length)
        self.stale = False
        return self.layout

    # -- the traffic's step -------------------------------------------------------

    def step(self, mobil_now: bool) -> np.ndarray:
        """Move the traffic one time step: IDM for every car, and MOBIL's lane changes when ``mobil_now``.

        Returns each traffic car's displacement this step (ft). Until the
        agent's car has entered, the order is sorted afresh every step.
        """
        s = self.settings
        if s.turnover > 0:
            self._turn_over()
        if self.stale or self._agent_lanes is None:
            layout = self.build()
        else:
            layout = self.layout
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
                self.stale = True
                self._moves = None
        dx = self._dx
        kernels.integrate(self.x, self.v, accel, s.dt, s.road_length, dx)
        return dx

    def _turn_over(self) -> None:
        """Each car leaves with probability dt / turnover this step; a new one with a fresh desired speed
        (and the home lane that goes with it) takes its place, position and speed: an open freeway's
        turnover on a ring, at constant density."""
        s = self.settings
        leaving = np.flatnonzero(self.rng.random(self.n) < s.dt / s.turnover)
        if len(leaving):
            self.v0[leaving] = _desired_speeds(s, self.rng, len(leaving)) * MPH
            self.home = self._home_lanes()
            self._moves = None  # MOBIL's candidate moves depend on the home lanes

    def _lane_changes(self, x, v, v0, accel, layout: RoadLayout) -> list[tuple[int, int]]:
        """MOBIL's lane changes this cycle."""
        candidates = self._mobil_candidates(x, v, v0, accel, layout, self.settings.mobil)
        return resolve_conflicts(candidates, x, self.settings.road_length, self._mobil_gap) if candidates else []

    def _mobil_candidates(self, x, v, v0, accel, layout: RoadLayout, mobil: MOBIL) -> list[tuple[float, int, int]]:
        """The moves ``mobil`` allows, as (incentive, car, new lane): traffic.mobil_candidates, compiled."""
        s, moves = self.settings, self._moves
        k = len(moves.car)
        gains, cars, lanes = np.empty(k), np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
        found = kernels.mobil(x, v, v0, accel, layout.key, layout.order, layout.starts, layout.counts,
                              layout.leader, layout.follower, moves.car, moves.lane, moves.bias, s.road_length,
                              s.car_length, *self._idm, mobil.politeness, mobil.threshold, mobil.safe_decel,
                              gains, cars, lanes)
        return list(zip(gains[:found].tolist(), cars[:found].tolist(), lanes[:found].tolist()))

    # -- checkpoints --------------------------------------------------------------

    def state(self) -> dict:
        """The arrays, home lanes and order, as JSON values (part of the world's checkpoint).

        Left out: what each step recomputes before reading it (accelerations,
        displacements, the layout's gaps) and MOBIL's candidate moves, which
        are a function of the lanes and home lanes and are rebuilt on demand.
        """
        return {"x": self.X.tolist(), "v": self.V.tolist(), "v0": self.V0.tolist(), "lane": self.LANE.tolist(),
                "home": self.home.tolist(), "stale": self.stale, "entries": self.m, "layout": self.layout.state()}

    def restore(self, state: dict, agent_lanes: tuple[int, int | None] | None) -> None:
        """Put the road into the state :meth:`state` described; ``agent_lanes`` as last entered, None before."""
        if len(state["x"]) != self.n + 2:
            raise ValueError(f"world: {len(state['x']) - 2} traffic cars, expected {self.n}")
        # In place: x, v, v0 and lane are views of these arrays.
        self.X[:], self.V[:], self.V0[:] = state["x"], state["v"], state["v0"]
        self.LANE[:] = state["lane"]
        self.home = np.array(state["home"], dtype=np.int64)
        self.stale, self.m = bool(state["stale"]), int(state["entries"])
        self.layout = RoadLayout.from_state(state["layout"])
        self._agent_lanes = agent_lanes
        self._moves = None  # a function of lane and home: rebuilt identically at the next MOBIL decision


def _desired_speeds(s: FreewaySettings, rng: np.random.Generator, n: int) -> np.ndarray:
    """Traffic's desired speeds (mph): normal, truncated by redrawing, which keeps the normal's shape inside the bounds."""
    speeds = rng.normal(s.speed_mean, s.speed_sd, n)
    bad = (speeds < s.speed_min) | (speeds > s.speed_max)
    while bad.any():
        speeds[bad] = rng.normal(s.speed_mean, s.speed_sd, bad.sum())
        bad = (speeds < s.speed_min) | (speeds > s.speed_max)
    return speeds
