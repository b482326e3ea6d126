"""The freeway world's names, what plans/drive.icarus may call, and the execute every driving world shares.

Units: speeds in mph, distances in feet (bumper to bumper), times in
seconds. A sensor about a car that is not there returns None, so that
``bind`` of it is False. Lanes are numbered 1 (left), 2 (center), 3 (right).
"""

from __future__ import annotations

from ..world import ActionSpec, SensorSpec, Vocabulary, World

SENSORS = (
    SensorSpec("velocity", (0, 1), "number", "the agent's speed (mph), or the speed of the car given"),
    SensorSpec("target-speed", (0,), "number", "the agent's target speed (mph)"),
    SensorSpec("lane", (0,), "number", "the agent's lane: 1 left, 2 center, 3 right"),
    SensorSpec("car-ahead-center", (0,), "object", "the nearest car ahead in the agent's lane"),
    SensorSpec("car-behind-center", (0,), "object", "the nearest car behind in the agent's lane"),
    SensorSpec("car-ahead-left", (0,), "object", "the nearest car ahead in the lane to the left"),
    SensorSpec("car-behind-left", (0,), "object", "the nearest car behind in the lane to the left"),
    SensorSpec("car-ahead-right", (0,), "object", "the nearest car ahead in the lane to the right"),
    SensorSpec("car-behind-right", (0,), "object", "the nearest car behind in the lane to the right"),
    SensorSpec("distance-ahead", (0,), "number", "gap to the car ahead in the agent's lane (ft)"),
    SensorSpec("distance-behind", (0,), "number", "gap to the car behind in the agent's lane (ft)"),
    SensorSpec("distance", (1,), "number", "signed gap to the car given (ft): positive ahead"),
    SensorSpec("time-to-impact", (0,), "number", "seconds until the agent reaches the car ahead, at most 100; None if not closing"),
    SensorSpec("time-to-impact-behind", (0,), "number", "seconds until the car behind reaches the agent, at most 100; None if not closing"),
    SensorSpec("lane-clear-left", (0,), "boolean", "a lane to the left exists and has a safe gap ahead and behind"),
    SensorSpec("lane-clear-right", (0,), "boolean", "a lane to the right exists and has a safe gap"),
    SensorSpec("cars-near-left", (0,), "number", "cars within the nearby range in the lane to the left"),
    SensorSpec("cars-near-right", (0,), "number", "cars within the nearby range in the lane to the right"),
    SensorSpec("nearby-cars", (0,), "number", "cars within the nearby range in all lanes"),
    SensorSpec("changing-lanes", (0,), "boolean", "a lane change is under way"),
)

ACTIONS = (
    ActionSpec("accelerate", (0,), "speed up at the comfortable rate"),
    ActionSpec("decelerate", (0,), "slow down at the comfortable rate"),
    ActionSpec("hard-brake", (0,), "brake at the maximum rate"),
    ActionSpec("cruise", (0,), "keep speed and lane"),
    ActionSpec("change-left", (0,), "start a lane change to the left"),
    ActionSpec("change-right", (0,), "start a lane change to the right"),
)


def freeway_vocabulary() -> Vocabulary:
    vocabulary = Vocabulary()
    for spec in (*SENSORS, *ACTIONS):
        vocabulary.add(spec)
    return vocabulary


class DrivingWorld(World):
    """A world the driving skill drives (the built-in freeway, SUMO's): each cycle's action recorded by name and
    the cycle's lane-change flags cleared before it acts; no action (the program returned none) cruises."""

    def execute(self, action) -> None:
        self.started_change = self.cutoff = False
        self.last_action = None if action is None else action.name
        if action is None:
            self._command(0.0)
        else:
            super().execute(action)
