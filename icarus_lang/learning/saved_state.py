"""The JSON values a checkpoint holds, read back checked: a wrong kind is a ValueError before anything takes it.

A ``random.Random``'s state is saved as ``[version, [internal...], gauss]``;
the learner and the training diagnostics each keep one stream.
"""

from __future__ import annotations

import math
import random

# What values of the wrong shape in a checkpoint raise as they are taken: the callers make them a ConfigError.
MALFORMED = (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError)


def whole(value, least: int = 0) -> int:
    """A whole number of at least ``least`` (JSON: an int, not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ValueError(f"expected a whole number of at least {least}, not {value!r}"[:120])
    return value


def number(value) -> float:
    """A finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"expected a finite number, not {value!r}"[:120])
    return float(value)


def maybe_number(value) -> float | None:
    return None if value is None else number(value)


def listed(value) -> list:
    if not isinstance(value, list):
        raise ValueError(f"expected a list, not {type(value).__name__}")
    return value


def truth(value) -> bool:
    """True or false (JSON's, not a number or a string)."""
    if type(value) is not bool:
        raise ValueError(f"expected true or false, found {value!r}"[:200])
    return value


def text(value) -> str:
    if not isinstance(value, str):
        raise ValueError(f"expected a string, not {type(value).__name__}")
    return value


def random_state(stream: random.Random) -> list:
    """``stream``'s state as JSON values."""
    version, internal, gauss = stream.getstate()
    return [version, list(internal), gauss]


def checked_random_state(saved) -> tuple:
    """What :func:`random_state` saved, as ``Random.setstate`` takes it, tried on a stream of its own first."""
    version, internal, gauss = listed(saved)
    state = (whole(version), tuple(whole(i) for i in listed(internal)), maybe_number(gauss))
    random.Random().setstate(state)
    return state
