"""The agent's neighbourhood: the nearest traffic car ahead and behind it in each lane.

What the sensors and reward features share, found once per state. After
the road's order is sorted afresh the neighbours are looked up in it;
otherwise each is walked on from last cycle's, since a car moves past the
agent at most one place per cycle.
"""

from __future__ import annotations

import numpy as np

from .params import FreewaySettings
from .road import Road

Neighbour = tuple[int, float]  # (traffic car, gap to it in ft, bumper to bumper)


class Neighbourhood:
    """Per lane, the nearest car ahead and behind at any range; and, within sensor range, the
    closest in the lanes the agent occupies and how many of each lane's two are nearby."""

    def __init__(self, settings: FreewaySettings):
        self.settings = settings
        self.ahead: list[Neighbour | None] = [None] * settings.lanes
        self.behind: list[Neighbour | None] = [None] * settings.lanes
        self.closest_ahead: Neighbour | None = None
        self.closest_behind: Neighbour | None = None
        self.near: list[int] = [0] * settings.lanes  # per lane, of its car ahead and behind, how many are nearby
        self._slots: list[tuple[int | None, int | None]] = []  # per lane, the (ahead, behind) cars
        self._lane_ids = np.arange(settings.lanes)

    def update(self, road: Road, ax: float, occupied: tuple[int, ...]) -> None:
        """Find the neighbours of the agent's car at ``ax`` (ft), which occupies the lanes ``occupied``;
        the road holds the agent's entries at that position already."""
        s = self.settings
        if road.stale:
            layout = road.build()
            above, below = layout.neighbours(ax, self._lane_ids)
            order = layout.order.tolist()
            self._slots = [(self._traffic(road, order[a], 1) if a >= 0 else None,
                            self._traffic(road, order[b], -1) if b >= 0 else None)
                           for a, b in zip(above.tolist(), below.tolist())]
        else:
            self._slots = [self._walk(road, ax, slot) for slot in self._slots]
        L, length = s.road_length, s.car_length
        xs = road.x
        ahead, behind = [], []
        for car_ahead, car_behind in self._slots:
            if car_ahead is None or car_behind is None:
                ahead.append(None)
                behind.append(None)
                continue
            ahead.append((car_ahead, (float(xs[car_ahead]) - ax) % L - length))
            behind.append((car_behind, (ax - float(xs[car_behind])) % L - length))
        self.ahead, self.behind = ahead, behind
        self.closest_ahead = self._closest(ahead, occupied)
        self.closest_behind = self._closest(behind, occupied)
        r = s.sensing.nearby_range
        self.near = [int(a is not None and a[1] <= r) + int(b is not None and b[1] <= r) for a, b in zip(ahead, behind)]

    def _traffic(self, road: Road, entry: int, step: int) -> int | None:
        """The first traffic car from ``entry`` on, going to leaders (step 1) or followers (-1)."""
        links = road.layout.leaders if step > 0 else road.layout.followers
        n = road.n
        for _ in range(road.m):
            if entry < n:
                return entry
            entry = links[entry]
        return None

    def _walk(self, road: Road, ax: float, slot):
        """Move a lane's (ahead, behind) pair along its lane until it brackets the agent again.

        The agent is bracketed when, going forward round the ring, it lies
        between the car behind and the car ahead. Otherwise, whichever end
        it is nearer to outside the bracket is the one that was passed.
        """
        car_ahead, car_behind = slot
        if car_ahead is None or car_ahead == car_behind:
            return slot
        L, xs = self.settings.road_length, road.x
        for _ in range(road.n):
            x_ahead, x_behind = float(xs[car_ahead]), float(xs[car_behind])
            if (ax - x_behind) % L <= (x_ahead - x_behind) % L:
                break
            if (ax - x_ahead) % L < (x_behind - ax) % L:  # the agent went past the car ahead
                car_ahead, car_behind = self._traffic(road, road.layout.leaders[car_ahead], 1), car_ahead
            else:  # the car behind went past the agent
                car_ahead, car_behind = car_behind, self._traffic(road, road.layout.followers[car_behind], -1)
        return car_ahead, car_behind

    def seen(self, neighbour: Neighbour | None) -> Neighbour | None:
        """The neighbour if it is within sensor range."""
        if neighbour is None or neighbour[1] > self.settings.sensing.range:
            return None
        return neighbour

    def in_lane(self, table: list[Neighbour | None], lane: int) -> Neighbour | None:
        """``table``'s neighbour (``ahead`` or ``behind``) in ``lane`` if it is within sensor range;
        None also where there is no such lane."""
        if not 0 <= lane < self.settings.lanes:
            return None
        return self.seen(table[lane])

    def _closest(self, table: list[Neighbour | None], occupied: tuple[int, ...]) -> Neighbour | None:
        best = None
        for l in occupied:
            seen = self.seen(table[l])
            if seen is not None and (best is None or seen[1] < best[1]):
                best = seen
        return best

    def passed(self, road: Road, ax: float) -> int:
        """Cars that were the nearest behind the agent in some lane at the last update and are now ahead of it.

        Asked after the step, before the update; two cars cannot overtake
        in one lane within one cycle, so the nearest suffices.
        """
        L, count = self.settings.road_length, 0
        for neighbour in self.behind:
            if neighbour is not None and neighbour[1] <= self.settings.sensing.range:
                rel = (float(road.x[neighbour[0]]) - ax + L / 2) % L - L / 2
                count += rel > 0
        return count

    # -- checkpoints --------------------------------------------------------------

    def state(self) -> dict:
        """The neighbours as JSON values (part of the world's checkpoint)."""
        def neighbour(entry):
            return None if entry is None else [int(entry[0]), float(entry[1])]

        return {"slots": [list(slot) for slot in self._slots],
                "ahead": [neighbour(e) for e in self.ahead], "behind": [neighbour(e) for e in self.behind],
                "closest_ahead": neighbour(self.closest_ahead), "closest_behind": neighbour(self.closest_behind),
                "near": list(self.near)}

    def restore(self, state: dict) -> None:
        """Put the neighbours :meth:`state` described back."""
        def neighbour(entry):
            return None if entry is None else (int(entry[0]), float(entry[1]))

        def optional(value):
            return None if value is None else int(value)

        self._slots = [(optional(a), optional(b)) for a, b in state["slots"]]
        self.ahead = [neighbour(e) for e in state["ahead"]]
        self.behind = [neighbour(e) for e in state["behind"]]
        self.closest_ahead, self.closest_behind = neighbour(state["closest_ahead"]), neighbour(state["closest_behind"])
        self.near = [int(k) for k in state["near"]]
