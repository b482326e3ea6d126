"""The freeway's skill and reward tables on SUMO traffic: a three-lane ring driven by Eclipse SUMO.

Needs the optional extra: ``pip install 'icarus-lang[sumo]'`` (the eclipse-sumo and libsumo wheels; no
system install). :func:`low` and :func:`high` are the ``--world sumo:low`` and ``--world sumo:high``
factories (``--world sumo`` is ``sumo:low``), at the built-in world's densities; :func:`at_density` makes
``--world sumo:CARS``. docs/sumo.md.
"""

from __future__ import annotations

from ..errors import IcarusError


class SumoMissing(IcarusError):
    """The SUMO wheels are not installed."""


def require_sumo():
    """The libsumo module, or a SumoMissing naming the extra that installs it."""
    try:
        import libsumo
        import sumo
    except ImportError as error:
        raise SumoMissing(f"the SUMO world needs Eclipse SUMO ({error.name} is not installed): "
                          "pip install 'icarus-lang[sumo]' (or, in a checkout, pip install -e '.[sumo]')") from None
    return sumo, libsumo


def low(seed: int = 0):
    """SUMO traffic at the built-in world's low density (8 cars per mile per lane)."""
    from .world import SumoWorld

    return SumoWorld("low", seed)


def high(seed: int = 0):
    """SUMO traffic at the built-in world's high density (25 cars per mile per lane)."""
    from .world import SumoWorld

    return SumoWorld("high", seed)


def at_density(cars: float, seed: int = 0):
    """SUMO traffic at ``cars`` per mile per lane (``--world sumo:CARS``, ``--world sumo --density CARS``)."""
    from .world import SumoWorld

    return SumoWorld(cars, seed)
