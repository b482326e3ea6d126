"""Every number of the freeway model in one place, with its unit and source.

Units: feet, seconds, mph for speeds that users see; the simulator works in
feet and feet per second internally (``MPH`` converts).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

MPH = 5280 / 3600  # ft/s per mph
MS = 3.28084  # ft per metre, for the IDM/MOBIL literature values given in SI


@dataclass(frozen=True)
class IDM:
    """Intelligent Driver Model (Treiber, Hennecke & Helbing 2000), the traffic's car-following law.

    Values: Treiber & Kesting, *Traffic Flow Dynamics* (2013), table 11.2, highway.
    """

    accel: float = 1.0 * MS  #: maximum acceleration a (ft/s^2); 1.0 m/s^2
    comfortable_decel: float = 1.5 * MS  #: comfortable deceleration b (ft/s^2); 1.5 m/s^2
    max_decel: float = 9.0 * MS  #: physical braking limit (ft/s^2); 9 m/s^2, dry road
    time_headway: float = 1.5  #: desired time gap T (s)
    min_gap: float = 2.0 * MS  #: standstill gap s0 (ft); 2 m
    exponent: float = 4.0  #: acceleration exponent delta


@dataclass(frozen=True)
class MOBIL:
    """MOBIL lane changes (Kesting, Treiber & Helbing 2007) with a lane bias that sorts traffic by speed.

    Values: the model's typical ones (Treiber's MOBIL page: p 0..0.5,
    b_safe 4 m/s^2, a_thr 0.2 m/s^2). MOBIL's keep-right bias (typically
    0.2 m/s^2) is generalised: each car has a home lane by its desired speed
    (the slowest third of the distribution the right lane, the fastest third
    the left) and the bias is credited to moves toward it and demanded of
    moves away. At 0.5 m/s^2 traffic sorts by speed at both densities with
    about a third of the cars in each lane; a plain keep-right bias either
    empties the left lane at low density or fails to sort at high density.
    """

    politeness: float = 0.2  #: weight p of the other drivers' gains
    safe_decel: float = 4.0 * MS  #: the most a new follower may have to brake (ft/s^2); 4 m/s^2
    threshold: float = 0.2 * MS  #: acceleration gain needed to change (ft/s^2); 0.2 m/s^2
    lane_bias: float = 0.5 * MS  #: gain credited to a move toward the home lane, demanded of a move away (ft/s^2)
    interval: int = 5  #: cycles between a car's lane-change decisions (every 1 s at 0.2 s cycles)


@dataclass(frozen=True)
class Agent:
    """The learning agent's car: the skill's primitive actions and their physical limits."""

    target_speed: float = 62.0  #: target speed (mph), as in the paper
    accelerate: float = 3.0  #: accelerate action (mph/s)
    decelerate: float = 4.0  #: decelerate action (mph/s)
    hard_brake: float = 20.0  #: hard-brake action (mph/s); about 0.9 g
    max_speed: float = 90.0  #: speed limit of the car (mph)
    lane_change_time: float = 2.0  #: a lane change takes this long (s); the car occupies both lanes meanwhile
    safe_gap_ahead: float = 30.0  #: lane-clear sensors: least gap to the new leader (ft)
    safe_gap_behind: float = 30.0  #: lane-clear sensors: least gap to the new follower (ft)
    refuse_gap: float = 5.0  #: the world refuses a lane change with a gap below this (ft): the cars would touch


@dataclass(frozen=True)
class Sensing:
    """Ranges of the agent's sensors and of the reward features."""

    range: float = 500.0  #: cars farther than this ahead or behind are not seen (ft)
    nearby_range: float = 150.0  #: a neighbour within this many feet counts as a nearby car (ft)
    cutoff_range: float = 300.0  #: a faster car this close behind in the new lane makes a lane change a cutoff (ft)
    tti_cap: float = 100.0  #: time-to-impact sensors report at most this; above it reward features are 0 (s)


# Named densities (cars per mile per lane). IDM's free-flow capacity at these
# settings is about 34 cars/mile/lane; low is about a quarter of it, high
# three quarters: traffic still flows near its desired speeds, but gaps for
# lane changes are scarce.
DENSITIES = {"low": 8.0, "high": 25.0}


@dataclass(frozen=True)
class FreewaySettings:
    """A whole freeway scenario: road, traffic and agent settings."""

    density: float = DENSITIES["low"]  #: traffic cars per mile per lane
    road_length: float = 5280.0  #: length of the ring road (ft); one mile
    lanes: int = 3  #: lanes, numbered from the left
    dt: float = 0.2  #: seconds per cycle; the paper's 32,000 cycles are 6,400 s of driving
    car_length: float = 15.0  #: every car's length (ft)
    speed_mean: float = 55.0  #: mean desired speed of traffic (mph); below the agent's 62, so it meets slower cars
    speed_sd: float = 7.0  #: standard deviation of desired speeds (mph)
    speed_min: float = 40.0  #: desired speeds are truncated below this (mph)
    speed_max: float = 70.0  #: and above this (mph)
    # Without it the ring's cars keep their desired speeds for the whole run: each lane settles into
    # one platoon at its slowest car's speed and stays there (docs/learning.md, "Runs of one reward").
    turnover: float = 0.0  #: mean time a traffic car stays before a new car with a fresh desired speed takes its place (s); 0: never
    idm: IDM = field(default_factory=IDM)
    mobil: MOBIL = field(default_factory=MOBIL)
    agent: Agent = field(default_factory=Agent)
    sensing: Sensing = field(default_factory=Sensing)

    @property
    def traffic_cars(self) -> int:
        """How many traffic cars the ring holds at this density."""
        return max(1, round(self.density * self.lanes * self.road_length / 5280.0))

    def check(self) -> str | None:
        """What is wrong with these settings, or None."""
        for name in ("road_length", "dt", "car_length", "speed_mean"):
            if getattr(self, name) <= 0:
                return f"{name} must be positive"
        if self.turnover < 0:
            return "turnover must not be negative (0: never)"
        if not 0 < self.density <= 60:
            return "density must lie in (0, 60] cars per mile per lane"
        if self.speed_sd < 0:
            return "speed_sd must not be negative"
        if not self.speed_min < self.speed_max:
            return f"speed_min must be below speed_max ({self.speed_max:g})"
        for group in (self.idm, self.agent):
            for f in fields(group):
                if isinstance(getattr(group, f.name), (int, float)) and getattr(group, f.name) <= 0:
                    return f"{type(group).__name__.lower()}.{f.name} must be positive"
        if self.mobil.interval < 1:
            return "mobil.interval must be at least 1"
        return None

    def with_density(self, density: float | str) -> FreewaySettings:
        return replace(self, density=DENSITIES[density] if isinstance(density, str) else float(density))


def describe(settings) -> list[tuple[str, object, str]]:
    """(name, value, doc) of every field, for docs and the CLI."""
    import inspect

    source = inspect.getsource(type(settings))
    rows = []
    for f in fields(settings):
        doc = ""
        for line in source.splitlines():
            if line.strip().startswith(f"{f.name}:") and "#:" in line:
                doc = line.split("#:", 1)[1].strip()
        rows.append((f.name, getattr(settings, f.name), doc))
    return rows
