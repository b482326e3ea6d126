"""What the speed benchmarks share: their two options and a min/median/max column group."""

from __future__ import annotations

import argparse
import statistics


def cycles_and_repeats(doc: str, cycles: int, repeats: int = 5) -> argparse.Namespace:
    """Parse ``--cycles`` (per run) and ``--repeats`` (runs per figure); the description is the doc's first line."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=cycles)
    parser.add_argument("--repeats", type=int, default=repeats)
    return parser.parse_args()


def spread(rates: list[float], width: int = 10) -> str:
    """Min, median and max of rates, right-aligned in columns of ``width``."""
    return f"{min(rates):>{width},.0f}{statistics.median(rates):>{width},.0f}{max(rates):>{width},.0f}"
