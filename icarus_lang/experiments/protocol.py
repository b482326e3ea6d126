"""What an experiment runs: the paper's protocol by default, configurable by options or TOML.

Paper, section 3.2: for each driver, ten training runs of 32,000 cycles
with different seeds, metrics averaged over the final 20,000 cycles,
initial speed random in [0, 62 mph], value estimates starting at zero;
section 3.4: at low and high density; section 3.5: the road-rage driver
against the reckless teenager on the modified skill.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from ..config import build_checked
from ..errors import ConfigError

PAPER_DRIVERS = ("airport", "safe", "goldfish", "reckless", "crowd-lover", "crowd-hater")
LISTS = ("drivers", "densities", "policies")  # the protocol's fields that a TOML file gives as arrays


@dataclass(frozen=True)
class Job:
    """One run: a driver trained (or a fixed policy driving) on a skill, at a density, from a seed.

    The experiment's protocol and the reward search make them; it crosses
    process and machine boundaries, and is saved with its run's result as
    :meth:`to_json`, which a rerun compares to resume.
    """

    study: str  #: the part of the experiment: paper, road-rage (section 3.5), search
    plan: str  #: the skill's plan file
    reward: str  #: the driver's reward table ("" for a fixed policy)
    driver: str  #: the driver's name (a fixed policy's: policy-NAME)
    density: str  #: a named density or cars per mile per lane
    seed: int  #: fixes the world and the learner's exploration
    cycles: int  #: the run's length
    window: int  #: metrics over the last this many cycles
    config: str = ""  #: TOML file with [freeway] and [learner] settings ("" for the defaults)
    policy: str = ""  #: the fixed policy that drives instead of a learner (see policies.py); "" for a trained driver
    world: str = "freeway"  #: the world it drives in: the built-in freeway or SUMO traffic (worlds.py)

    @property
    def name(self) -> str:
        """The file stem of the run's result: study, density, driver (or fixed policy) and seed."""
        if self.policy:
            return f"policies/{self.study}/{self.density}/{self.policy}/seed{self.seed}"
        return f"{self.study}/{self.density}/{self.driver}/seed{self.seed}"

    def to_json(self) -> dict:
        """As saved with the run's result (a trained driver's job has no ``policy`` key, a freeway job no ``world``)."""
        data = dataclasses.asdict(self)
        if data["world"] == "freeway":  # as the freeway's results were saved before there was a choice
            del data["world"]
        policy = data.pop("policy")
        if not policy:
            return data
        keys = list(data)
        at = keys.index("density")  # where saved results have always had it
        return {**{k: data[k] for k in keys[:at]}, "policy": policy, **{k: data[k] for k in keys[at:]}}

    @classmethod
    def from_json(cls, data: dict) -> Job:
        return cls(**data)


@dataclass(frozen=True)
class ProtocolSettings:
    """One experiment's settings; every run is a (plan, driver, density, seed) job."""

    drivers: tuple[str, ...] = PAPER_DRIVERS  #: reward tables, by file stem in ``rewards``
    runs: int = 10  #: training runs per driver and density, seeds ``seed`` .. ``seed + runs - 1``
    cycles: int = 32_000  #: cycles per run
    window: int = 20_000  #: metrics over the last this many cycles of each run
    densities: tuple[str, ...] = ("low", "high")  #: named densities or numbers (cars per mile per lane)
    seed: int = 0  #: the first run's seed; run k of every driver uses the same seed (common random numbers)
    plan: str = "plans/drive.icarus"  #: the shared skill
    rewards: str = "rewards"  #: folder of reward tables
    road_rage: bool = True  #: also run section 3.5: road rage and reckless teenager on ``flexible_plan``
    flexible_plan: str = "plans/drive-flexible.icarus"  #: the modified skill of section 3.5
    road_rage_density: str = "low"  #: density of the section 3.5 runs
    config: str = ""  #: TOML file with [freeway] and [learner] settings for every run ("" for defaults)
    fixed_policies: bool = True  #: also run ``policies`` on every study's skill, density and seeds
    policies: tuple[str, ...] = ("first", "random")  #: fixed policies: first, random, prefer-K (see policies.py)
    world: str = "freeway"  #: where every run drives: the built-in freeway, or sumo (SUMO traffic, docs/sumo.md)

    def check(self) -> str | None:
        """What is wrong with these settings, or None (the command line's options are checked by click)."""
        for name in ("runs", "cycles", "window"):
            if getattr(self, name) < 1:
                return f"{name} must be at least 1"
        if self.seed < 0:
            return "seed must not be negative"
        return None

    def jobs(self) -> list[Job]:
        """Every run: the paper's, section 3.5's, then the fixed policies'."""
        out = []
        for density in self.densities:
            for driver in self.drivers:
                for k in range(self.runs):
                    out.append(self._job("paper", self.plan, driver, density, self.seed + k))
        if self.road_rage:
            for driver in ("road-rage", "reckless"):
                for k in range(self.runs):
                    out.append(self._job("road-rage", self.flexible_plan, driver, self.road_rage_density,
                                         self.seed + k))
        if self.fixed_policies:
            out += self.policy_jobs()
        return out

    def policy_jobs(self) -> list[Job]:
        """One run per study skill, density, seed and fixed policy: it serves every driver (see policies.py)."""
        places = [("paper", self.plan, density) for density in self.densities]
        if self.road_rage:
            places.append(("road-rage", self.flexible_plan, self.road_rage_density))
        return [Job(study, plan, "", f"policy-{policy}", density, self.seed + k, self.cycles, self.window,
                    self.config, policy, self.world)
                for study, plan, density in places for policy in self.policies for k in range(self.runs)]

    def _job(self, study: str, plan: str, driver: str, density: str, seed: int) -> Job:
        return Job(study, plan, str(Path(self.rewards) / f"{driver}.toml"), driver, density, seed, self.cycles,
                   self.window, self.config, world=self.world)

    def with_options(self, **options) -> ProtocolSettings:
        """This protocol with the command line's options over it (None: not given); the window at most the run."""
        from .policies import check_policy
        from .worlds import check_world

        changes = {k: v for k, v in options.items() if v is not None}
        protocol = dataclasses.replace(self, **changes)
        if "policies" in changes:
            for policy in protocol.policies:
                check_policy(policy, "--policies")
        check_world(protocol.world)
        if "densities" in changes:
            protocol = dataclasses.replace(protocol, densities=named(protocol.densities, "--densities", ""))
        if protocol.window > protocol.cycles:
            protocol = dataclasses.replace(protocol, window=protocol.cycles)
        return protocol

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def protocol_from_table(data, file: str) -> ProtocolSettings:
    """The paper's protocol overridden by the [experiment] table of TOML file ``file``; its runs read that file's
    [freeway] and [learner] tables."""
    from .policies import check_policy
    from .worlds import check_world

    if not isinstance(data, dict):
        raise ConfigError(file, "experiment", "expected a table")
    if "config" in data:
        raise ConfigError(file, "experiment.config", "the runs read this file's own [freeway] and [learner] "
                                                     "tables: put them here instead")
    data = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    for key in LISTS:
        if key in data and not all(isinstance(x, (str, int, float)) for x in data[key]):
            raise ConfigError(file, f"experiment.{key}", "expected a list of names")
    protocol = build_checked(ProtocolSettings, {k: _as_field(k, v) for k, v in data.items()}, file, "experiment.")
    for policy in protocol.policies:
        check_policy(policy, file)
    check_world(protocol.world, file)
    return dataclasses.replace(protocol, config=file, densities=named(protocol.densities, file, "experiment.densities"),
                               road_rage_density=named((protocol.road_rage_density,), file,
                                                       "experiment.road_rage_density")[0])


def named(densities, file: str, key: str) -> tuple[str, ...]:
    """The densities by one name each (``freeway.run.density_name``: 8 is low), each once, in order; a
    ConfigError naming ``file`` and ``key`` for the first a run could not drive at, before any runs."""
    from ..freeway.run import density_name

    names = []
    for density in densities:
        try:
            names.append(density_name(density))
        except ConfigError as error:
            raise ConfigError(file, key, error.expected) from None
    return tuple(dict.fromkeys(names))


def _as_field(key: str, value):
    if key in LISTS and isinstance(value, tuple):
        return tuple(str(v) for v in value)
    return value
