"""A small world of one's own for Icarus: a cold room heated through an evening (docs/worlds.md).

    icarus train examples/room/thermostat.icarus --world examples/room/room.py:Room \
        --reward examples/room/thrifty.toml --iterations 6000 --config examples/room/learner.toml
"""

import random

import icarus_lang


class Room(icarus_lang.World):
    """A cold room heated through an evening of 60 minutes, a cycle a minute; 10 degrees outside."""

    def __init__(self, seed=0):
        super().__init__()
        self.random = random.Random(seed)
        self.add_sensor("temperature", lambda: self.temperature)
        self.add_action("burner", lambda: self.heat(1.0, 1.0))  # gas: +1 degree a minute for 1 kWh
        self.add_action("pump", lambda: self.heat(0.5, 0.2))  # heat pump: +0.5 degree for 0.2 kWh
        self.add_action("idle", lambda: self.heat(0.0, 0.0))
        self.add_feature("comfort", lambda: -abs(self.temperature - 20), "minus the degrees away from 20")
        self.add_feature("energy", lambda: self.used, "kWh used this minute")
        self.reset()

    def heat(self, degrees, kwh):
        self.temperature += degrees
        self.used = kwh

    def advance(self):  # after the action: 5% of the difference to the outside leaks out
        self.temperature -= 0.05 * (self.temperature - 10)
        self.minute += 1

    def episode_over(self):
        return self.minute == 60

    def reset(self):
        self.temperature, self.used, self.minute = self.random.uniform(10, 16), 0.0, 0

    # With these two, `icarus train --world` checkpoints the run and `--resume` continues it exactly.
    def state(self):  # everything the room's future depends on, as JSON values
        version, internal, gauss = self.random.getstate()
        return {"random": [version, list(internal), gauss], "temperature": self.temperature, "used": self.used,
                "minute": self.minute}

    def restore(self, state):
        version, internal, gauss = state["random"]
        self.random.setstate((version, tuple(internal), gauss))
        self.temperature, self.used, self.minute = state["temperature"], state["used"], state["minute"]
