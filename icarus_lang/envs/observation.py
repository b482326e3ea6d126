"""The freeway's sensors as one fixed vector: the observation of ``icarus/Freeway-v0``.

Every sensor of ``freeway/vocabulary.py`` that a plan can call without an
argument is a component, in the order of :func:`layout`. A sensor that can
return None (no car there, not closing) is two components: its value, 0
when missing, and a ``.present`` flag, 1 or 0, so that a missing value is
never mistaken for a real 0. A car sensor (``car-ahead-left``, ...) is the
car's ``.present`` flag, the signed gap to it (``distance(car)``, ft,
positive ahead) and its speed (``velocity(car)``, mph), all 0 when there
is no car. Booleans are 1 or 0. Values are clipped to the documented
bounds, which hold for every state the freeway reaches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..freeway.params import FreewaySettings
from ..freeway.world import FreewayWorld

# The sensors always present, those that may be missing, and the car sensors: the layout's three parts.
PLAIN = ("velocity", "target-speed", "lane", "changing-lanes", "lane-clear-left", "lane-clear-right", "nearby-cars")
OPTIONAL = ("cars-near-left", "cars-near-right", "distance-ahead", "distance-behind",
            "time-to-impact", "time-to-impact-behind")
CARS = ("car-ahead-center", "car-behind-center", "car-ahead-left", "car-behind-left",
        "car-ahead-right", "car-behind-right")


@dataclass(frozen=True)
class Component:
    """One entry of the observation vector."""

    name: str  #: the sensor, with ``.present``, ``.distance`` or ``.velocity`` for the parts of one
    low: float  #: least value
    high: float  #: greatest value
    doc: str  #: what it measures, with its unit


def layout(settings: FreewaySettings) -> tuple[Component, ...]:
    """The observation's components in order, with bounds from ``settings``."""
    s = settings
    fastest = max(s.agent.max_speed, s.speed_max)  # traffic never drives above its desired speed
    seen, half = s.sensing.range, s.road_length / 2
    cap = s.sensing.tti_cap
    parts = [
        Component("velocity", 0.0, s.agent.max_speed, "the agent's speed (mph)"),
        Component("target-speed", 0.0, s.agent.max_speed, "the agent's target speed (mph)"),
        Component("lane", 1.0, float(s.lanes), "the agent's lane: 1 left, 2 center, 3 right"),
        Component("changing-lanes", 0.0, 1.0, "1 while a lane change is under way"),
        Component("lane-clear-left", 0.0, 1.0, "1 if a lane to the left exists with a safe gap"),
        Component("lane-clear-right", 0.0, 1.0, "1 if a lane to the right exists with a safe gap"),
        # The car ahead and behind in the agent's lane and each lane beside it.
        Component("nearby-cars", 0.0, 6.0, "cars within the nearby range, own and adjacent lanes"),
    ]
    bounds = {"cars-near-left": (2.0, "cars nearby in the lane to the left; none: no such lane"),
              "cars-near-right": (2.0, "cars nearby in the lane to the right; none: no such lane"),
              "distance-ahead": (seen, "gap to the car ahead in the agent's lane (ft); none within range"),
              "distance-behind": (seen, "gap to the car behind in the agent's lane (ft); none within range"),
              "time-to-impact": (cap, "seconds until the agent reaches the car ahead; none: not closing"),
              "time-to-impact-behind": (cap, "seconds until the car behind reaches the agent; none: not closing")}
    for name in OPTIONAL:
        high, doc = bounds[name]
        parts += [Component(name, 0.0, high, doc + " (0 when missing)"),
                  Component(f"{name}.present", 0.0, 1.0, f"1 if {name} has a value, 0 if missing")]
    for name in CARS:
        direction, lane = name.split("-")[1:]
        where = {"center": "in the agent's lane", "left": "in the lane to the left", "right": "in the lane to the right"}
        parts += [Component(f"{name}.present", 0.0, 1.0, f"1 if a car is {direction} {where[lane]} within sensor range"),
                  Component(f"{name}.distance", -half, half, "signed gap to it (ft), positive ahead; 0 if none"),
                  Component(f"{name}.velocity", 0.0, fastest, "its speed (mph); 0 if none")]
    return tuple(parts)


def observe(world: FreewayWorld, components: tuple[Component, ...], low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The world's current sensor values in the order of ``components`` (float32, clipped to [low, high])."""
    sense = world.sensor_functions
    values: list[float] = [float(sense[name]()) for name in PLAIN]
    for name in OPTIONAL:
        value = sense[name]()
        values += [0.0, 0.0] if value is None else [float(value), 1.0]
    for name in CARS:
        car = sense[name]()
        values += [0.0, 0.0, 0.0] if car is None else [1.0, world.sense_distance(car), world.sense_velocity(car)]
    assert len(values) == len(components)
    return np.clip(np.asarray(values, dtype=np.float32), low, high)
