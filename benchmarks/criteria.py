"""Issue 10's criteria for experiment folders, read from their claims.json as the README's table of
every fresh set reads them: the paper's cells in which the trained policy beats every fixed policy,
the drivers (per density) that do so in at least 9 seeds of 10, single-run identification, the
claims that hold (with separate intervals), road rage against the reckless teenager, collisions; and
the cells and drivers again with a tie counted as not losing (the issue counts it as not beating: the safe
driver earns its table's best, 0, where the first applicable option does too).

Run:  python benchmarks/criteria.py results/A [results/B ...] [--markdown]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

NUMBER = r"(inf|\d+(?:\.\d+)?(?:e[+-]\d+)?)"  # as the claim writes a ratio (``:.3g``): 1.05, 1.2e+03, inf
RATIO = re.compile(rf"ratio {NUMBER}(?: \(bootstrap 95% {NUMBER}-{NUMBER}\))?")
COLLISIONS = re.compile(r"(\d+) collisions")


def criteria(report: dict) -> dict:
    """The criteria of one experiment's report (the parsed claims.json)."""
    paper = [c for c in report["policy_quality"] if c["study"] == "paper"]
    claims = report["claims"]
    held = [c for c in claims if c["holds"] is True]
    identified = {density: found["accuracy"] for density, found in report["reliability"]["identification"].items()}
    rage = next((c for c in claims if c["section"] == "3.5"), None)
    figures = rage.get("figures") if rage else None
    if figures and figures.get("ratio") is not None:
        road_rage = (float(figures["ratio"]), *(map(float, figures["interval"]) if figures["interval"] else (None, None)))
    else:  # a claims.json from before the claims carried their figures: read the evidence as written
        ratio = RATIO.search(rage["evidence"]) if rage else None
        road_rage = tuple(None if g is None else float(g) for g in ratio.groups()) if ratio else None
    collide = next((c for c in claims if "collision" in c["statement"]), None)
    counted = COLLISIONS.search(collide["evidence"]) if collide else None
    tied = all("matches_all" in c for c in paper)  # a report from before the count: None, not 0
    return {
        "cells": sum(c["beats_all"] for c in paper), "cells_of": sum(c["seeds"] for c in paper),
        "drivers_nine": sum(c["beats_all"] >= 0.9 * c["seeds"] for c in paper), "drivers": len(paper),
        # A tie counted as not losing (the safe driver's 0, its table's best).
        "cells_tied": sum(c["matches_all"] for c in paper) if tied else None,
        "drivers_nine_tied": sum(c["matches_all"] >= 0.9 * c["seeds"] for c in paper) if tied else None,
        "identified": identified, "claims": len(held), "claims_of": len(claims),
        "separated": sum(bool(c.get("separated")) for c in held),
        "road_rage": road_rage,
        "collisions": int(counted.group(1)) if counted else None,
    }


def line(name: str, found: dict, markdown: bool = False) -> str:
    ident = " / ".join(f"{found['identified'][d]:.0%}" for d in ("low", "high") if d in found["identified"])
    rage = "-" if found["road_rage"] is None else f"{found['road_rage'][0]:.3g}×"
    if found["road_rage"] is not None and found["road_rage"][1] is not None:
        rage += " ({:.3g}-{:.3g})".format(*found["road_rage"][1:])
    cells = [name, f"{found['cells']} of {found['cells_of']}", f"{found['drivers_nine']} of {found['drivers']}", ident,
             f"{found['claims']} of {found['claims_of']} ({found['separated']})", rage,
             "-" if found["collisions"] is None else str(found["collisions"]),
             "-" if found["cells_tied"] is None else f"{found['cells_tied']} of {found['cells_of']}",
             "-" if found["drivers_nine_tied"] is None else f"{found['drivers_nine_tied']} of {found['drivers']}"]
    return "| " + " | ".join(cells) + " |" if markdown else "  ".join(cells)


HEADER = ("folder", "paper cells beating both", "drivers at >= 9 of 10", "identified, low / high",
          "claims (separate intervals)", "road rage / reckless cutoffs (bootstrap 95%)", "collisions",
          "cells, a tie counting", "drivers at >= 9 of 10, a tie counting")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path, help="icarus experiment --out folders")
    parser.add_argument("--markdown", action="store_true", help="a markdown table")
    args = parser.parse_args()
    if args.markdown:
        print("| " + " | ".join(HEADER) + " |")
        print("|" + "---|" * len(HEADER))
    for folder in args.folders:
        try:
            report = json.loads((folder / "claims.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            sys.exit(f"{folder}: no readable claims.json ({error})")
        print(line(str(folder), criteria(report), args.markdown))


if __name__ == "__main__":
    main()
