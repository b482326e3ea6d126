"""A user's world from the command line: ``--world module:factory`` or ``--world path/to/file.py:factory``.

The factory is any callable returning an :class:`~icarus_lang.world.World`;
whatever goes wrong on the way (no such module, no such factory, the
user's own code raising, something else returned) is a ConfigError naming
``--world``, which the CLI prints without a traceback.
"""

from __future__ import annotations

import difflib
import importlib
import importlib.util
import inspect
import re
import sys
import traceback
from pathlib import Path

from .errors import ConfigError, IcarusError
from .world import World

# The worlds shipped beside the freeway, by short name: the SUMO ring at the freeway's densities (docs/sumo.md),
# and at any other as sumo:CARS (cars per mile per lane). A sumo:NAME that is no number is a module's factory,
# as it always was (a sumo.py of the user's in the current folder).
SHIPPED = {"sumo": "icarus_lang.sumo:low", "sumo:low": "icarus_lang.sumo:low", "sumo:high": "icarus_lang.sumo:high"}
_SUMO_AT = re.compile(r"sumo:([-+]?(?:[0-9][0-9.eE+-]*|\.[0-9][0-9eE+-]*|nan|inf|infinity))", re.I)


def shipped(spec: str) -> bool:
    """Whether ``spec`` names a world shipped beside the freeway: ``sumo``, ``sumo:low``, ``sumo:high`` or
    ``sumo:CARS``."""
    return spec in SHIPPED or _SUMO_AT.fullmatch(spec) is not None


def sumo_density(text: str, option: str = "--world") -> str:
    """The density of a SUMO ring as its spec names it: ``low``, ``high`` or cars per mile per lane written
    as ``%g`` (8 and 25 are low and high), so that one ring has one name; a ConfigError naming ``option``."""
    from .freeway.run import density_name

    try:
        return density_name(text)
    except ConfigError:
        raise ConfigError(option, "", f"{text!r}: expected low, high or a density above 0 and at most 60 cars per mile "
                                      "per lane") from None


def world_key(spec: str) -> str:
    """One name for each world a --world can name: a file by its absolute path, a shipped world by its factory
    (``sumo`` and ``sumo:8`` are ``icarus_lang.sumo:low``), so that the same world given two ways is the same."""
    if _SUMO_AT.fullmatch(spec):
        try:
            spec = f"sumo:{ring_density(spec)}"
        except ConfigError:
            return spec
    spec = SHIPPED.get(spec, spec)
    where, _, factory = spec.rpartition(":")
    return f"{Path(where).resolve()}:{factory}" if where.endswith(".py") else spec


def ring_density(spec: str) -> str:
    """The density of the SUMO ring ``spec`` names (``sumo:high``, ``sumo:12.0``) by its one name (``high``,
    ``12``); a ConfigError naming ``--world spec``."""
    return sumo_density(spec.partition(":")[2], f"--world {spec}")


def load_world(spec: str, seed: int | None = None) -> World:
    """The world a factory makes: ``spec`` is ``module:factory`` (an importable module, the current folder
    first) or ``path/to/file.py:factory``. The factory is called with ``seed=`` if it takes a seed.

    Every way this can fail is a ConfigError naming ``--world``: no traceback for a typo. A name of
    ``SHIPPED`` (``sumo``) is the world shipped under it; ``sumo:CARS`` SUMO's ring at that density.
    """
    at = _SUMO_AT.fullmatch(spec) if spec not in SHIPPED else None
    if at:
        from .sumo import at_density

        density = ring_density(spec)
        spec = f"sumo:{density}"
        if spec not in SHIPPED:
            return at_density(float(density), seed or 0)
    spec = SHIPPED.get(spec, spec)
    where, _, name = spec.rpartition(":")
    if not where or not name.isidentifier():
        raise ConfigError("--world", "", f"expected freeway, sumo (sumo:high, sumo:CARS), module:factory or file.py:factory, not {spec!r}")
    path = Path(where)
    if where.endswith(".py") or path.parent != Path("."):
        if not path.is_file():
            raise ConfigError("--world", "", f"{where}: no such file")
        sys.path.insert(0, str(path.resolve().parent))  # as ``python file.py`` does: its neighbours import
        module_spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(module_spec)
        sys.modules[path.stem] = module  # before running it: dataclasses and pickling look it up there
    else:
        module_spec = None
        sys.path.insert(0, "")  # the current folder, as ``python -m`` has it
    try:
        if module_spec is not None:
            module_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(where)
    except ModuleNotFoundError as error:
        if error.name == where.split(".")[0] or error.name == where:
            raise ConfigError("--world", "", f"no module named {where} (from the current folder or the installed "
                                             "packages); give a file as path/to/file.py:factory") from None
        raise ConfigError("--world", "", f"importing {where} failed: {user_failure(error)}") from None
    except Exception as error:  # the user's code: its own error, where it happened, without our frames
        raise ConfigError("--world", "", f"importing {where} failed: {user_failure(error)}") from None
    factory = getattr(module, name, None)
    if factory is None:
        known = sorted(k for k, v in vars(module).items() if callable(v) and not k.startswith("_"))
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean {close[0]}?" if close else f"; its callables: {', '.join(known)}" if known else ""
        if where == "sumo":  # most likely SUMO's own package, not a world of the user's
            hint = "; SUMO's ring is --world sumo, sumo:low, sumo:high or sumo:CARS (cars per mile per lane)"
        raise ConfigError("--world", "", f"{where} has no {name}{hint}")
    if not callable(factory):
        raise ConfigError("--world", "", f"{where}:{name} is {article(type(factory).__name__)}, not a function returning a World")
    try:
        takes_seed = seed is not None and "seed" in inspect.signature(factory).parameters
    except (TypeError, ValueError):
        takes_seed = False
    try:
        world = factory(seed=seed) if takes_seed else factory()
    except IcarusError:
        raise
    except Exception as error:
        raise ConfigError("--world", "", f"{where}:{name}() failed: {user_failure(error)}") from None
    if not isinstance(world, World):
        raise ConfigError("--world", "", f"{where}:{name}() returned {type(world).__name__}, not an icarus_lang.World "
                                         "(make one with icarus_lang.World() or a subclass of it)")
    return world


def user_failure(error: BaseException) -> str:
    """An exception of the user's code as one line: its type, message and the line of theirs it came from."""
    text = f"{type(error).__name__}: {error}"
    if isinstance(error, SyntaxError):
        return f"{text} ({Path(error.filename or '?').name}:{error.lineno})" if error.lineno else text
    frames = traceback.extract_tb(error.__traceback__)
    ours = Path(__file__).resolve().parent  # the package: frames of importlib and ours are not theirs
    theirs = [f for f in frames if ours not in Path(f.filename).resolve().parents and "<frozen" not in f.filename]
    return f"{text} (at {Path(theirs[-1].filename).name}:{theirs[-1].lineno})" if theirs else text


def article(noun: str) -> str:
    """``an int``, ``a str``: the noun with its indefinite article, for messages."""
    return f"{'an' if noun[:1].lower() in 'aeiou' else 'a'} {noun}"
