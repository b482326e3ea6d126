"""Settings dataclasses from TOML, checked key by key.

A bad file is a :class:`ConfigError` naming the file, the key and what was
expected; unknown keys are errors (a typo must not be silently ignored).
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import typing
from pathlib import Path

from .errors import ConfigError

# Integer settings must fit the 64-bit integers the simulation computes with.
_INT_RANGE = 2**63


def read_toml(path: str | Path) -> dict:
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(str(path), "", f"not valid TOML: {error}") from None
    except UnicodeDecodeError:
        raise ConfigError(str(path), "", "not a text file (not UTF-8)") from None
    except ValueError as error:  # an integer of more than 4,300 digits: Python refuses to convert it
        raise ConfigError(str(path), "", f"not valid TOML: {error}".split(";")[0]) from None
    except RecursionError:  # tomllib recurses once per nested array or inline table
        raise ConfigError(str(path), "", "not valid TOML: arrays or tables nested too deeply") from None
    except OSError as error:
        raise ConfigError(str(path), "", f"cannot be read: {error.strerror or error}") from None


def build(cls, data: dict, file: str, prefix: str = ""):
    """An instance of dataclass ``cls`` with the defaults overridden by ``data``."""
    if not isinstance(data, dict):
        raise ConfigError(file, prefix.rstrip("."), "expected a table")
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in dataclasses.fields(cls) if f.init}
    values = {}
    for key, value in data.items():
        name = key.replace("-", "_")
        where = prefix + key
        if name not in known:
            raise ConfigError(file, where, f"unknown setting; expected one of {', '.join(sorted(known))}")
        kind = hints[name]
        if dataclasses.is_dataclass(kind):
            by_number = hasattr(kind, "from_number")  # a schedule: a number is one that stays put
            if by_number and isinstance(value, (int, float)) and not isinstance(value, bool):
                values[name] = kind.from_number(_coerce(float, value, file, where))
                continue
            if not isinstance(value, dict):
                raise ConfigError(file, where, f"expected {'a number or ' if by_number else ''}a table"
                                               f"{_like(cls, name)}, not {shown(value)}")
            values[name] = build(kind, value, file, where + ".")
        else:
            values[name] = _coerce(kind, value, file, where)
    try:
        return cls(**values)
    except TypeError as error:  # a required field of a nested table is missing
        missing = [f.name for f in dataclasses.fields(cls)
                   if f.init and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
                   and f.name not in values]
        raise ConfigError(file, prefix.rstrip(".") or cls.__name__,
                          f"missing {', '.join(missing)}" if missing else str(error)) from None


def _like(cls, name: str) -> str:
    """' such as { ... }': the default of ``cls``'s field ``name`` as an inline TOML table, for an error message."""
    try:
        default = getattr(cls(), name)
    except TypeError:  # cls has required fields: no default to show
        return ""
    fields = ", ".join(f"{key} = {_toml(value)}" for key, value in dataclasses.asdict(default).items()
                       if not isinstance(value, dict))
    return f" such as {{ {fields} }}" if fields else ""


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value) if isinstance(value, float) else str(value)  # repr: the default exactly, as TOML reads it


def build_checked(cls, data, file: str, prefix: str):
    """:func:`build`, then the settings' own ``check()`` of how their fields go together: a problem is a
    ConfigError at the key it names (see :func:`check_settings`)."""
    settings = build(cls, data, file, prefix)
    check_settings(settings, file, prefix.rstrip("."))
    return settings


def check_settings(settings, file: str, table: str, given: tuple[str, ...] | None = None) -> None:
    """A ConfigError for the problem ``settings.check()`` finds, if any, at the key it is about.

    A check's message starts with the setting it is about (``gamma must lie in [0, 1]``, ``idm.accel must
    be positive``): the error names that key in ``table`` and, for a single value, the value found.
    ``given``: the settings the file gave, if others came from elsewhere (a resumed model's); a problem
    about one it did not give is the combination's, named at the table.
    """
    problem = settings.check()
    if problem:
        key, message = located_problem(settings, problem)
        if key and given is not None and key.split(".")[0] not in given:
            key, message = "", problem
        raise ConfigError(file, f"{table}.{key}" if key and table else key or table, message)


def located_problem(settings, problem: str) -> tuple[str, str]:
    """(the setting a ``check()`` message starts with, "" if none; the message for that key)."""
    match = re.match(r"([a-z_]+(?:\.[a-z_]+)*)(:?)\s+(.*)", problem, re.S)
    if not match:
        return "", problem
    path, colon, rest = match.groups()
    value, parent = settings, None
    for part in path.split("."):
        if not dataclasses.is_dataclass(value) or part not in {f.name for f in dataclasses.fields(value)}:
            return "", problem
        parent, value = value, getattr(value, part)
    if hasattr(parent, "from_number") and "." in path and parent == parent.from_number(value):
        path = path.rpartition(".")[0]  # "epsilon = 2" in the file: the key it wrote, not epsilon.start
    if colon:  # "feature_bins: edges must ...": what follows is about the setting
        return path, rest
    if not rest.startswith("must "):  # the message speaks of the setting as a whole: keep it
        return path, problem
    found = "" if dataclasses.is_dataclass(value) else f", found {shown(value)}"
    return path, rest + found


def as_json(settings) -> dict:
    """A settings dataclass as a JSON file holds it, the inverse of :func:`build`: nested dataclasses as
    tables, tuples (``feature_bins``) as lists. Models, checkpoints and search studies store this form, so
    what they compare with what they read back is equal exactly when the settings are."""
    return _plain(dataclasses.asdict(settings))


def _plain(value):
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value


def is_finite_number(value) -> bool:
    """A TOML int or float that is a finite float (an int of 309 digits or more is not)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def shown(value) -> str:
    """A value for an error message: short, even for an integer of a million digits."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**30:
        try:
            digits = len(str(abs(value)))
        except ValueError:  # past Python's 4,300-digit limit for converting to text
            digits = int(value.bit_length() * math.log10(2)) + 1
        return f"an integer of about {digits:,} digits"
    text = ("true" if value else "false") if isinstance(value, bool) else repr(value)  # as TOML writes it
    return text if len(text) <= 60 else text[:57] + "..."


def _coerce(kind, value, file: str, where: str):
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(file, where, f"expected true or false, not {shown(value)}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(file, where, f"expected an integer, not {shown(value)}")
        if not -_INT_RANGE <= value < _INT_RANGE:
            raise ConfigError(file, where, f"expected an integer between -2**63 and 2**63 - 1, not {shown(value)}")
        return value
    if kind is float:
        if not is_finite_number(value):
            raise ConfigError(file, where, f"expected a finite number, not {shown(value)}")
        return float(value)
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(file, where, f"expected a string, not {shown(value)}")
        return value
    if typing.get_origin(kind) is tuple:  # tuple[X, ...]: an array of X
        if not isinstance(value, (list, tuple)):
            raise ConfigError(file, where, f"expected an array, not {shown(value)}")
        item = typing.get_args(kind)[0]
        return tuple(_coerce(item, v, file, f"{where}[{i}]") for i, v in enumerate(value))
    return value
