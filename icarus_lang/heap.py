"""Keeping a long loop's lasting objects out of the cycle collector's full passes.

A training run builds its program, world and learner once and then steps them tens of thousands of
times. Python's cycle collector walks every tracked object at each full (oldest-generation) pass:
with the imports about 150,000 objects, three passes costing about 0.25 s of a 3.5 s run on the
freeway. Frozen for the loop (``gc.freeze``), the objects alive at its start are left out of those
passes; reference counting still frees what dies, and at the end they are collectable again (with
any frozen before: Python 3.12 starts with a few hundred objects of its own frozen).
"""

from __future__ import annotations

import gc
from contextlib import contextmanager


@contextmanager
def settled():
    """For a loop over objects made before it: the objects alive now are frozen until the loop ends."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
