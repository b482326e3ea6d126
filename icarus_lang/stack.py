"""Room on Python's stack for the recursive passes, whatever the caller's depth.

The checker, the compiler and the interpreter recurse once per level of
statement nesting and once per plan call. The parser bounds nesting at
:data:`NESTING_LIMIT`, so each pass knows how many frames it can need;
:func:`make_room` makes sure that many fit below the caller before the pass
starts, so that whether a program loads or runs never depends on how deep the
caller's own stack already is, nor on the recursion limit it set.
"""

from __future__ import annotations

import sys

# Statements and expressions nest at most this deep (docs/language.md); each
# operator of a chain such as ``1 + 2 + 3`` is one level, as the grammar nests it.
NESTING_LIMIT = 100

# Python frames one level costs a pass, measured with margin (tests/test_nesting.py checks them).
FRAMES_PER_LEVEL = 8  # one nested statement or expression, in the checker, compiler or interpreter (5 measured)
FRAMES_PER_PLAN = 16  # one plan call evaluated by the interpreter, or walked by the checker (6 measured)

# Beyond this many frames (deeper risks the C stack) the pass runs under the limit it finds; a RecursionError
# then still becomes the project's own error (each pass catches it).
_CEILING = 50_000
_MARGIN = 200
# The interpreter makes room every cycle, mostly from a shallow stack: there, one frame lookup in C bounds the
# depth, where counting the frames one by one in Python cost about 5,000 instructions a decide (2%).
_SHALLOW = 64


def depth() -> int:
    """The number of Python frames on the calling thread's stack."""
    frame, count = sys._getframe(1), 1
    while frame is not None:
        frame, count = frame.f_back, count + 1
    return count


def make_room(frames: int) -> int | None:
    """Raise the recursion limit so that ``frames`` more frames fit below the caller.

    Returns the limit it replaced (None if it was high enough already), for
    :func:`restore` once the pass is over: code outside the passes (tomllib,
    for one) relies on the usual limit to fail fast on deep input.
    """
    try:
        sys._getframe(_SHALLOW)  # exists only if the stack is deeper than _SHALLOW frames
        below = depth()
    except ValueError:
        below = _SHALLOW + 1  # at least depth() from here, which is the room that matters
    wanted = min(below + frames + _MARGIN, _CEILING)
    previous = sys.getrecursionlimit()
    if wanted <= previous:
        return None
    sys.setrecursionlimit(wanted)
    return previous


def restore(previous: int | None) -> None:
    """Put back the limit :func:`make_room` replaced."""
    if previous is not None:
        sys.setrecursionlimit(previous)
