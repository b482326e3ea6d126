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

from ..config import build, read_toml
from ..errors import ConfigError
from .policies import check_policy

PAPER_DRIVERS = ("airport", "safe", "goldfish", "reckless", "crowd-lover", "crowd-hater")


@dataclass(frozen=True)
class Protocol:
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

    def jobs(self) -> list[dict]:
        """Every run, as a plain dict (it crosses process and machine boundaries)."""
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

    def policy_jobs(self) -> list[dict]:
        """One run per study skill, density, seed and fixed policy: it serves every driver (see policies.py)."""
        places = [("paper", self.plan, density) for density in self.densities]
        if self.road_rage:
            places.append(("road-rage", self.flexible_plan, self.road_rage_density))
        return [{"study": study, "plan": plan, "reward": "", "driver": f"policy-{policy}", "policy": policy,
                 "density": density, "seed": self.seed + k, "cycles": self.cycles, "window": self.window,
                 "config": self.config}
                for study, plan, density in places for policy in self.policies for k in range(self.runs)]

    def _job(self, study: str, plan: str, driver: str, density: str, seed: int) -> dict:
        return {"study": study, "plan": plan, "reward": str(Path(self.rewards) / f"{driver}.toml"),
                "driver": driver, "density": density, "seed": seed, "cycles": self.cycles,
                "window": self.window, "config": self.config}

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def job_name(job: dict) -> str:
    """The file stem of a run's result: study, density, driver (or fixed policy) and seed."""
    if job.get("policy"):
        return f"policies/{job['study']}/{job['density']}/{job['policy']}/seed{job['seed']}"
    return f"{job['study']}/{job['density']}/{job['driver']}/seed{job['seed']}"


def load_protocol(path: str | Path | None, **overrides) -> Protocol:
    """The default protocol, then an [experiment] table of a TOML file, then command-line overrides."""
    protocol = Protocol()
    if path is not None:
        data = read_toml(path).get("experiment", {})
        data = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        for key in ("drivers", "densities", "policies"):
            if key in data and not all(isinstance(x, (str, int, float)) for x in data[key]):
                raise ConfigError(str(path), f"experiment.{key}", "expected a list of names")
        protocol = build(Protocol, {k: _as_field(k, v) for k, v in data.items()}, str(path), "experiment.")
    changes = {k: v for k, v in overrides.items() if v is not None}
    protocol = dataclasses.replace(protocol, **changes)
    for policy in protocol.policies:
        check_policy(policy, str(path) if path is not None else "--policies")
    if protocol.window > protocol.cycles:
        protocol = dataclasses.replace(protocol, window=protocol.cycles)
    return protocol


def _as_field(key: str, value):
    if key in ("drivers", "densities", "policies") and isinstance(value, tuple):
        return tuple(str(v) for v in value)
    return value
