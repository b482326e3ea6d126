"""Reward features and behaviour metrics: the names reward tables and reports use.

One registry, ``FEATURES``: reward files are checked against its keys.
:func:`measure` computes every feature, each formula beside its name in the
same order, from the sensor values and events of the cycle the world passes
in, for the state the cycle's action led to. ``Metrics`` accumulates the
behaviour the paper reports over a window of cycles. Definitions are in
docs/freeway.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .params import Sensing

FEATURES: dict[str, str] = {
    "tti-ahead": "min(time to impact with the car ahead, 100 s) - 100: 0 when no closing car, down to -100 (s)",
    "tti-behind": "the same for the car behind closing on the agent (s)",
    "speed-deviation": "absolute difference between speed and target speed (mph)",
    "slowing": "deceleration commanded this cycle, 0 if none (mph/s)",
    "speeding-up": "acceleration commanded this cycle, 0 if none (mph/s)",
    "lane-change": "1 on a cycle that starts a lane change",
    "nearby-cars": "neighbour places (ahead and behind in own and adjacent lanes) taken within 150 ft: 0-6",
    "passed": "traffic cars that overtook the agent this cycle",
    "being-passed": "faster cars within 300 ft behind in the lanes beside the agent's: about to overtake it (0-2)",
    "cutoff": "1 on a cycle that starts a lane change in front of a faster car within 300 ft behind",
    "following-distance": "gap to the car ahead in the agent's lane, 500 ft when none is seen (ft)",
    "collision": "1 on a cycle in which the agent's car touched another",
}


def measure(*, time_to_impact: float | None, time_to_impact_behind: float | None, velocity: float,
            target_speed: float, command: float, started_change: bool, nearby_cars: int, passed: int,
            being_passed: int, cutoff: bool, distance_ahead: float | None, collided: bool,
            sensing: Sensing) -> dict[str, float]:
    """The reward features, by name: from the sensors of those names (s, mph, ft), the speed
    ``command`` of the cycle's action (mph/s, + faster) and its events."""
    cap = sensing.tti_cap
    return {
        "tti-ahead": (min(time_to_impact, cap) - cap) if time_to_impact is not None else 0.0,
        "tti-behind": (min(time_to_impact_behind, cap) - cap) if time_to_impact_behind is not None else 0.0,
        "speed-deviation": abs(velocity - target_speed),
        "slowing": max(0.0, -command),
        "speeding-up": max(0.0, command),
        "lane-change": 1.0 if started_change else 0.0,
        "nearby-cars": float(nearby_cars),
        "passed": float(passed),
        "being-passed": float(being_passed),
        "cutoff": 1.0 if cutoff else 0.0,
        "following-distance": distance_ahead if distance_ahead is not None else sensing.range,
        "collision": 1.0 if collided else 0.0,
    }


# The features that describe the state the agent is in, which lasts from cycle to cycle; the others
# are events of the cycle's action. Value functions see the reward's conditions (learning/settings.py,
# state_features): an event says what the last action was, not what the next cycles will pay.
CONDITIONS = ("tti-ahead", "tti-behind", "speed-deviation", "nearby-cars", "being-passed", "following-distance")

METRICS: dict[str, str] = {
    "speed_deviation": "mean |speed - target speed| (mph)",
    "following_distance": "mean gap to the car ahead over cycles with one within sensor range (ft)",
    "lane_changes": "lane changes started",
    "speed_changes": "speed changes started: cycles whose speed action (speed up, slow down, brake) differs from the last one's",
    "cutoffs": "lane changes started in front of a faster car within 300 ft behind",
    "collisions": "cycles in which the agent's car touched another",
    "passed": "times a traffic car overtook the agent",
    "lane_left": "fraction of cycles in the left lane",
    "lane_center": "fraction of cycles in the center lane",
    "lane_right": "fraction of cycles in the right lane",
    "cycles": "cycles in the window",
}

_SPEED_ACTIONS = {"accelerate": 1, "decelerate": -1, "hard-brake": -1}


@dataclass
class Metrics:
    """Behaviour over the cycles recorded (the paper's final 20,000 of 32,000)."""

    cycles: int = 0
    deviation_sum: float = 0.0
    following_sum: float = 0.0
    following_cycles: int = 0
    lane_changes: int = 0
    speed_changes: int = 0
    cutoffs: int = 0
    collisions: int = 0
    passed: int = 0
    lane_cycles: list[int] = field(default_factory=lambda: [0, 0, 0])
    _last_speed_action: int = 0

    def record(self, action: str | None, features: dict[str, float], lane: int, following: float | None) -> None:
        """Add one cycle: the action taken, the features it led to, the lane (0 left), the gap ahead or None."""
        self.cycles += 1
        self.deviation_sum += features["speed-deviation"]
        if following is not None:
            self.following_sum += following
            self.following_cycles += 1
        self.lane_changes += features["lane-change"] > 0
        self.cutoffs += features["cutoff"] > 0
        self.collisions += features["collision"] > 0
        self.passed += int(features["passed"])
        self.lane_cycles[lane] += 1
        kind = _SPEED_ACTIONS.get(action, 0)
        if kind and kind != self._last_speed_action:
            self.speed_changes += 1
        self._last_speed_action = kind

    def summary(self) -> dict[str, float | None]:
        """The METRICS, by name; None where there was nothing to measure (no car ever ahead)."""
        n = max(self.cycles, 1)
        return {
            "speed_deviation": self.deviation_sum / n,
            "following_distance": self.following_sum / self.following_cycles if self.following_cycles else None,
            "lane_changes": self.lane_changes,
            "speed_changes": self.speed_changes,
            "cutoffs": self.cutoffs,
            "collisions": self.collisions,
            "passed": self.passed,
            "lane_left": self.lane_cycles[0] / n,
            "lane_center": self.lane_cycles[1] / n,
            "lane_right": self.lane_cycles[2] / n,
            "cycles": self.cycles,
        }
