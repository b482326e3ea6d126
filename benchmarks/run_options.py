"""The options that say which runs a benchmark makes, one definition for the scripts that drive the protocol's runs."""

from __future__ import annotations

import argparse
from pathlib import Path

from icarus_lang.experiments.protocol import PAPER_DRIVERS

ROOT = Path(__file__).resolve().parent.parent


def add_run_options(parser: argparse.ArgumentParser, *, densities: str = "low", workers: int | None = 2,
                    plan: bool = True, drivers: bool = True) -> argparse.ArgumentParser:
    """--plan, --drivers, --densities, --seed, --runs, --cycles, --window and --workers (the paper's protocol by default)."""
    if plan:
        parser.add_argument("--plan", default="plans/drive.icarus")
    if drivers:
        parser.add_argument("--drivers", default=",".join(PAPER_DRIVERS), help="reward tables (file stems in rewards/)")
    parser.add_argument("--densities", default=densities)
    parser.add_argument("--seed", type=int, default=0, help="the first seed; runs use seed .. seed + runs - 1")
    parser.add_argument("--runs", type=int, default=5, help="seeds per driver and density")
    parser.add_argument("--cycles", type=int, default=32_000)
    parser.add_argument("--window", type=int, default=20_000, help="measured over the last this many cycles")
    parser.add_argument("--workers", type=int, default=workers,
                        help="local processes" + ("" if workers else " (default: every core)"))
    return parser


def listed(text: str) -> list[str]:
    """A comma-separated option's names (``--drivers``, ``--densities``, ...), blanks left out."""
    return [name.strip() for name in text.split(",") if name.strip()]


def checked_densities(parser: argparse.ArgumentParser, text: str) -> list[str]:
    """--densities' names, each low, high or cars per mile per lane; a usage error for none or a bad one."""
    from icarus_lang.errors import ConfigError
    from icarus_lang.freeway.run import parse_density

    names = listed(text)
    if not names:
        parser.error("--densities: expected low, high or cars per mile per lane, e.g. low,high")
    for name in names:
        try:
            parse_density(name)
        except ConfigError as error:
            parser.error(f"--densities: {error.expected}")
    return names


def check_tables(parser: argparse.ArgumentParser, drivers) -> None:
    """A usage error for the first of ``drivers`` with no reward table in rewards/."""
    missing = [d for d in drivers if not (ROOT / "rewards" / f"{d}.toml").is_file()]
    if missing:
        parser.error(f"--drivers: no reward table rewards/{missing[0]}.toml")
