"""Built-in functions, one table: name -> (function, arities).

Every built-in is numeric; a missing argument (None) makes the result None,
so that ``bind`` of it is False, as for a missing sensor value. The one
exception, ``or-else(x, d)``, is how a plan gives a missing value a default.
"""

from __future__ import annotations

import math

BUILTINS: dict[str, tuple[object, tuple[int, ...]]] = {
    "abs": (abs, (1,)),
    "min": (min, (2, 3, 4)),
    "max": (max, (2, 3, 4)),
    "sqrt": (math.sqrt, (1,)),
    "floor": (math.floor, (1,)),
    "ceil": (math.ceil, (1,)),
    "sign": (lambda x: (x > 0) - (x < 0), (1,)),
    "or-else": (lambda x, default: default if x is None else x, (2,)),
}

# Built-ins that see a missing argument rather than returning None for it.
TAKES_MISSING = frozenset({"or-else"})
# Built-ins that return one of their arguments: the checker gives the call their kind where they agree,
# not "number".
RETURNS_ARGUMENT = frozenset({"or-else"})
