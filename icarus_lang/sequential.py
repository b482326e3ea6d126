"""Sums of floats added left to right on every Python, so that a seed gives the same run on 3.11 and on 3.12+.

From Python 3.12 the builtin ``sum`` of floats compensates its rounding (Neumaier's algorithm) and so
differs in the last bits from the plain additions of 3.11: the learner's dot products, and through them
every weight and eventually a tie between two options, would depend on the Python that ran them.
"""

from __future__ import annotations

import sys

if sys.version_info < (3, 12):
    total = sum  # left to right already, and the fastest
else:
    def total(values, start=0):
        """``sum(values, start)`` as Python 3.11 computes it: one addition after another."""
        for value in values:
            start += value
        return start
