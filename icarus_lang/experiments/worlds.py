"""The worlds the paper's protocol runs in: the built-in freeway, or SUMO traffic (docs/sumo.md).

Both have the freeway's vocabulary, reward features and metrics, so a job names its world and
everything else (the skill, the drivers, the claims) is the same.
"""

from __future__ import annotations

from ..errors import ConfigError

WORLDS = ("freeway", "sumo")


def check_world(name: str, file: str = "--world") -> str:
    if name not in WORLDS:
        raise ConfigError(file, "experiment.world", f"unknown world {name!r}; expected {' or '.join(WORLDS)}")
    return name


def build_world(name: str, settings, seed: int):
    """The world ``name`` with the freeway ``settings`` (its density among them), fixed by ``seed``."""
    if name == "sumo":
        from ..sumo.world import SumoWorld

        return SumoWorld(settings.density, seed, settings=settings)
    from ..freeway.world import FreewayWorld

    return FreewayWorld(settings, seed)


def world_inputs(name: str, settings) -> dict[str, str]:
    """What a run depends on besides the package and settings: the version of its world's own rules, and
    on SUMO, SUMO's version and what it is given."""
    if name != "sumo":
        from ..freeway.world import BEHAVIOUR as FREEWAY

        return {"freeway_world": str(FREEWAY)}
    from ..sumo import require_sumo
    from ..sumo.network import setup_digest
    from ..sumo.world import BEHAVIOUR

    return {"sumo": require_sumo()[1].__version__, "sumo_setup": setup_digest(settings), "sumo_world": str(BEHAVIOUR)}
