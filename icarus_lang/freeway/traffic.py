"""The traffic model: IDM car-following and MOBIL lane changes on a ring road, vectorised with numpy.

The road runs IDM and MOBIL through the compiled loops of ``kernels.py``;
``idm_accel`` and ``mobil_candidates`` here are their reference, which the
tests hold the kernels to bit for bit.

Every vehicle is an *entry* in one array sorted by (lane, position): the
traffic cars, and the agent's car once for each lane it occupies (two while
it changes lanes). Sorting is the only step worse than linear, so a cycle
costs O(n log n) in the number of cars. The agent's acceleration comes from
its actions, not from IDM, but to the traffic it is just another vehicle:
cars behind it brake for it and MOBIL never moves a car into it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .params import IDM, MOBIL


class RoadLayout:
    """The order of the entries: leaders and followers per lane, and the gaps between them.

    Built by sorting (lane, position); valid until some vehicle changes lane,
    because IDM never lets a car pass the one ahead in its lane and the ring
    keeps every lane's cyclic order as cars wrap round. :meth:`resort` sorts
    again for MOBIL's searches without rebuilding who follows whom. The gaps
    (``ahead``, ``gap``) are filled each cycle by ``kernels.follow``;
    :meth:`measure` is its numpy reference.
    """

    def __init__(self, x: np.ndarray, lane: np.ndarray, lanes: int, length: float, car: float):
        self.length, self.car = length, car
        key = lane * length + x
        order = np.argsort(key, kind="stable")
        self.order, self.key = order, key[order]
        counts = np.bincount(lane, minlength=lanes).tolist()
        starts = [sum(counts[:l]) for l in range(lanes)]  # a handful of lanes: Python beats numpy calls
        self.starts, self.counts = np.array(starts), np.array(counts)
        m = len(x)
        # Position (in sorted order) of each entry's leader: the next entry in its
        # lane, the lane's first entry for its last (the ring wraps round).
        lead = np.arange(1, m + 1)
        follow = np.arange(-1, m - 1)
        for start, count in zip(starts, counts):
            if count:
                lead[start + count - 1], follow[start] = start, start + count - 1
        self.leader = np.empty(m, dtype=np.int64)
        self.leader[order] = order[lead]
        self.follower = np.empty(m, dtype=np.int64)
        self.follower[order] = order[follow]
        # Entries alone in their lane: the ring ahead of them is clear.
        self.alone = np.array([order[start] for start, count in zip(starts, counts) if count == 1], dtype=np.int64)
        self.leaders = self.leader.tolist()  # the same, as Python ints for scalar walks
        self.followers = self.follower.tolist()
        self.ahead = np.empty(m)  # leader's position minus own, in [0, length] (ft)
        self.gap = np.empty(m)  # bumper to bumper (ft)

    def resort(self, x: np.ndarray, lane: np.ndarray) -> None:
        """Sort again for new positions in the same lanes, for MOBIL's searches by position.

        Leaders and followers stay as they are: only a car wrapping round the
        ring moves in the sorted order, and that leaves each lane's cyclic order.
        The gaps are the caller's to measure.
        """
        key = lane * self.length + x
        order = np.argsort(key, kind="stable")
        self.order, self.key = order, key[order]

    def measure(self, x: np.ndarray) -> None:
        """Gaps for the current positions (same order as when built), as ``kernels.follow`` fills them."""
        self.ahead[:] = (x[self.leader] - x) % self.length
        self.ahead[self.alone] = self.length
        np.subtract(self.ahead, self.car, out=self.gap)

    def neighbours(self, x: float, lanes: np.ndarray):
        """For a position and some lanes, the entries just ahead (key above) and just behind (at or below).

        Returns sorted-order indices; -1 where the lane is empty.
        """
        keys = lanes * self.length + x
        above = np.searchsorted(self.key, keys, side="right")
        below = above - 1  # a car exactly level with the position counts as behind it (gap -car)
        start, count = self.starts[lanes], self.counts[lanes]
        end = start + count
        above = np.where(above >= end, start, above)  # past the lane's last car: wrap to its first
        below = np.where(below < start, end - 1, below)
        empty = count == 0
        above[empty] = -1
        below[empty] = -1
        return above, below

    def state(self) -> dict:
        """The order as JSON values, for a training checkpoint (``icarus_lang/checkpoint.py``).

        The gaps are left out: ``kernels.follow`` refills them before any use,
        and until then they hold uninitialised memory (possibly NaN).
        """
        return {"length": self.length, "car": self.car, "order": self.order.tolist(), "key": self.key.tolist(),
                "starts": self.starts.tolist(), "counts": self.counts.tolist(), "leader": self.leader.tolist(),
                "follower": self.follower.tolist(), "alone": self.alone.tolist()}

    @classmethod
    def from_state(cls, state: dict) -> RoadLayout:
        """The layout :meth:`state` described, exactly: a lane's order is kept, not sorted afresh."""
        layout = cls.__new__(cls)
        layout.length, layout.car = float(state["length"]), float(state["car"])
        layout.order = np.array(state["order"], dtype=np.int64)
        layout.key = np.array(state["key"], dtype=np.float64)
        layout.starts = np.array(state["starts"], dtype=np.int64)
        layout.counts = np.array(state["counts"], dtype=np.int64)
        layout.leader = np.array(state["leader"], dtype=np.int64)
        layout.follower = np.array(state["follower"], dtype=np.int64)
        layout.alone = np.array(state["alone"], dtype=np.int64)
        m = len(layout.order)
        if not len(layout.key) == len(layout.leader) == len(layout.follower) == m:
            raise ValueError("layout: order, keys, leaders and followers differ in length")
        layout.leaders, layout.followers = layout.leader.tolist(), layout.follower.tolist()
        layout.ahead, layout.gap = np.empty(m), np.empty(m)
        return layout


def idm_scalar(v: float, v0: float, gap: float, v_lead: float, p: IDM) -> float:
    """IDM acceleration for one car (plain floats: a one-element numpy call costs far more)."""
    s_star = p.min_gap + max(0.0, v * p.time_headway + v * (v - v_lead) * (0.5 / math.sqrt(p.accel * p.comfortable_decel)))
    interaction = s_star / max(gap, 0.1)
    accel = p.accel * (1.0 - (v / v0) ** p.exponent - interaction * interaction)
    return max(accel, -p.max_decel)


def idm_accel(v, v0, gap, v_lead, p: IDM):
    """IDM acceleration (ft/s^2) for arrays of speeds (ft/s), desired speeds, gaps (ft), leader speeds."""
    k = 0.5 / math.sqrt(p.accel * p.comfortable_decel)
    s_star = (v - v_lead) * k
    s_star += p.time_headway
    s_star *= v
    np.maximum(s_star, 0.0, out=s_star)
    s_star += p.min_gap
    s_star /= np.maximum(gap, 0.1)
    s_star *= s_star  # (s*/s)^2
    ratio = v / v0
    if p.exponent == 4.0:
        ratio *= ratio
        ratio *= ratio
    else:
        ratio **= p.exponent
    ratio += s_star
    accel = p.accel - p.accel * ratio
    return np.maximum(accel, -p.max_decel, out=accel)


class Moves(NamedTuple):
    """Every lane change the traffic cars could make, one entry per (car, direction).

    They depend only on the cars' lanes, which change a few times a minute,
    so the road keeps them until a car changes lane.
    """

    car: np.ndarray  # the car that would move
    lane: np.ndarray  # the lane it would move to
    bias: np.ndarray  # MOBIL's lane bias: + for a move toward the car's home lane, - away


def candidate_moves(lane: np.ndarray, home: np.ndarray, lanes: int, lane_bias: float) -> Moves:
    """One move left and one right for every car that has a lane on that side."""
    left, right = np.flatnonzero(lane > 0), np.flatnonzero(lane < lanes - 1)
    car = np.concatenate((left, right))
    target = np.concatenate((lane[left] - 1, lane[right] + 1))
    toward = np.abs(target - home[car]) < np.abs(lane[car] - home[car])
    return Moves(car, target, np.where(toward, lane_bias, -lane_bias))


def mobil_candidates(x, v, v0, accel, layout: RoadLayout, traffic: int, moves: Moves, idm: IDM,
                     mobil: MOBIL) -> list[tuple[float, int, int]]:
    """The moves MOBIL allows this cycle among the traffic cars' ``moves``, as (incentive, car, new lane).

    Incentive: own gain plus politeness times the new and old followers'
    gains, plus the lane bias, must exceed the threshold; safety: the new
    follower brakes less than ``safe_decel`` and neither gap is negative.
    Both directions are evaluated in one vectorised pass. This is the
    reference the road's compiled ``kernels.mobil`` is tested against.
    """
    length, car_len, m = layout.length, layout.car, len(x)
    i, t = moves.car, moves.lane
    if not len(i):
        return []
    xi = x[i]
    pos_above = np.searchsorted(layout.key, t * length + xi, side="right")
    start, count = layout.starts[t], layout.counts[t]
    end = start + count
    has = count > 0
    new_lead = layout.order[np.where(pos_above >= end, start, pos_above) % m]
    new_follow = layout.order[np.where(pos_above - 1 < start, end - 1, pos_above - 1) % m]
    gap_ahead = np.where(has, (x[new_lead] - xi) % length - car_len, length)
    gap_behind = np.where(has, (xi - x[new_follow]) % length - car_len, length)
    # The old follower would follow our leader instead: the same whichever way we go, so once per car.
    cars = np.arange(traffic)
    of, lead = layout.follower[:traffic], layout.leader[:traffic]
    gap_of = np.where(lead == of, length, (x[lead] - x[of]) % length - car_len)
    # Three IDM evaluations in one call (the cost is per numpy call, not per car):
    # the car in its new lane, its new follower behind it, its old follower behind its old leader.
    k = len(i)
    follows = np.concatenate((i, new_follow, of))
    leads = np.concatenate((np.where(has, new_lead, i), i, lead))  # into an empty lane: as fast as itself
    joint = idm_accel(v[follows], v0[follows], np.concatenate((gap_ahead, gap_behind, gap_of)), v[leads], idm)
    a_self, a_nf_new = joint[:k], joint[k:2 * k]
    nf_gain = np.where(has, a_nf_new - accel[new_follow], 0.0)
    of_gain = np.where(of == cars, 0.0, joint[2 * k:] - accel[of])[i]
    incentive = a_self - accel[i] + mobil.politeness * (nf_gain + of_gain) + moves.bias
    go = incentive > mobil.threshold
    go &= (gap_ahead > 0) & (gap_behind > 0) & (~has | (a_nf_new > -mobil.safe_decel))
    return list(zip(incentive[go].tolist(), i[go].tolist(), t[go].tolist()))


def conflict_gap(settings) -> float:
    """How close two merges into one lane may not come in one round (ft): two cars' lengths and safe gaps."""
    return 2 * (settings.car_length + settings.agent.safe_gap_ahead)


def resolve_conflicts(candidates: list[tuple[float, int, int]], x, length: float,
                      conflict: float) -> list[tuple[int, int]]:
    """The lane changes made, as (car, new lane), from MOBIL's (incentive, car, new lane) candidates.

    Changes into the same lane closer than ``conflict`` feet are resolved in
    favour of the larger incentive, so two cars never merge into one gap.
    """
    accepted: list[tuple[int, int]] = []
    taken: list[tuple[int, float]] = []
    moved = set()
    half = length / 2
    for _gain, car_id, new_lane in sorted(candidates, reverse=True):
        if car_id in moved:
            continue
        position = float(x[car_id])
        if any(l == new_lane and abs((p - position + half) % length - half) < conflict for l, p in taken):
            continue
        accepted.append((car_id, new_lane))
        taken.append((new_lane, position))
        moved.add(car_id)
    return accepted
