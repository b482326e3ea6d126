"""Loading without the cyclic garbage collector, which would otherwise walk the whole heap over and over.

Parsing, checking, compiling and drawing a plan file allocate one object or
more per token and free none, so the collector's full passes, each walking
every object the process holds (Lark's tables, numba's, the world's), run
again and again while the structures grow: with the freeway world loaded, a
file of 16,000 statements took 1.5-2.0 s of CPU to load, compile and draw
with the collector on and 1.0 s with it paused (benchmarks/fuzz_campaign.py's
largest cases). The structures these passes build hold no reference cycles
that outlive them, and the collector runs again as soon as the pass is over.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def paused() -> Iterator[None]:
    """Pause the cyclic collector for the block, if it was running; nested pauses leave it to the outermost."""
    running = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if running:
            gc.enable()
