"""The settings a command runs with, loaded once from one ``--config`` TOML file.

The file's tables are ``[freeway]`` (the world, ``freeway/params.py``),
``[learner]`` (SHARSHA, ``learning/settings.py``) and ``[experiment]`` (the
protocol, ``experiments/protocol.py``); each overrides the code's defaults
key by key, checked by ``config.py``. A command names the tables it reads:
any other table in the file is an error, as a misspelt key is, so that
nothing in it is silently ignored.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from .config import build, build_checked, check_settings, read_toml
from .errors import ConfigError
from .experiments.protocol import ProtocolSettings, protocol_from_table
from .freeway.params import DENSITIES, FreewaySettings
from .learning.settings import SharshaSettings

TABLES = ("freeway", "learner", "experiment")


@dataclass(frozen=True)
class Settings:
    """What a ``--config`` file sets, each part over the code's defaults."""

    freeway: FreewaySettings = field(default_factory=FreewaySettings)  #: the world: road, traffic, the agent's car
    learner: SharshaSettings = field(default_factory=SharshaSettings)  #: SHARSHA (a new run's; see learner_over)
    experiment: ProtocolSettings = field(default_factory=ProtocolSettings)  #: what ``icarus experiment`` runs
    file: str | None = None  #: the file read (None: the defaults alone); errors name it
    learner_keys: tuple[str, ...] = ()  #: the learner settings the file gives, which override a resumed model's

    def freeway_at(self, density: float | str | None = None) -> FreewaySettings:
        """The freeway at ``density`` (a scenario name or cars per mile per lane; None: the file's), checked."""
        settings = self.freeway if density is None else self.freeway.with_density(density)
        check_settings(settings, self.file or "--density", "freeway")
        return settings

    def learner_over(self, base: SharshaSettings) -> SharshaSettings:
        """The learner settings the file gives over ``base`` (a resumed model's), checked."""
        if self.file is None:
            return base
        settings = dataclasses.replace(base, **{key: getattr(self.learner, key) for key in self.learner_keys})
        check_settings(settings, self.file, "learner", self.learner_keys)
        return settings


def load_settings(path: str | Path | None, tables: tuple[str, ...] = TABLES) -> Settings:
    """The settings of TOML file ``path`` (None: the defaults), which may hold only ``tables``."""
    if path is None:
        return Settings()
    file = str(path)
    data = read_toml(path)
    unknown = set(data) - set(tables)
    if unknown:
        expected = " and ".join(f"[{t}]" for t in tables)
        raise ConfigError(file, sorted(unknown)[0], f"unknown table; expected {expected}")
    freeway = freeway_table(data.get("freeway", {}), file, "freeway.")
    table = data.get("learner", {})
    learner = build_checked(SharshaSettings, table, file, "learner.")
    experiment = protocol_from_table(data.get("experiment", {}), file)
    return Settings(freeway, learner, experiment, file, tuple(key.replace("-", "_") for key in table))


def freeway_table(table, file: str, prefix: str) -> FreewaySettings:
    """The freeway settings a table at ``prefix`` of ``file`` gives over the defaults (the world has 3 lanes).
    Its density may be named, as ``--density`` names it: low or high."""
    if isinstance(table, dict) and isinstance(named := table.get("density"), str):
        if named not in DENSITIES:
            raise ConfigError(file, prefix + "density", f"expected {' or '.join(DENSITIES)} or cars per mile per "
                                                        f"lane, not {named!r}")
        table = {**table, "density": DENSITIES[named]}
    freeway = build(FreewaySettings, table, file, prefix)
    if freeway.lanes != 3:
        raise ConfigError(file, prefix + "lanes", "the freeway world has 3 lanes")
    return freeway


def recorded_freeway(table, file: str, prefix: str) -> FreewaySettings | None:
    """The freeway settings a model or checkpoint records as the table at ``prefix`` of ``file``, checked as a
    ``--config`` file's are; None if it records none."""
    if table is None:
        return None
    freeway = freeway_table(table, file, prefix)
    check_settings(freeway, file, prefix.rstrip("."))
    return freeway
