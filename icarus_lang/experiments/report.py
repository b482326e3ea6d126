"""An experiment's outputs: per-run files, summary tables, the claims report, the figures.

Fixed-policy runs go to policies.csv/json, never to runs.csv: the outside checkers read runs.csv and
take every study not holding road rage for the paper's.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from . import figures
from .claims import Claim, evaluate
from .policies import quality, quality_markdown
from .protocol import ProtocolSettings
from .reliability import reliability, reliability_markdown
from .runner import Outcome, write_json, write_text
from .summary import policies_csv, runs_csv, summarise, summary_csv


@dataclass
class Report:
    """What the report holds, for the CLI to render."""

    summary: dict
    claims: list[Claim]
    figures: list[Path]
    quality: list[dict] = field(default_factory=list)
    reliability: dict = field(default_factory=dict)


def split(results: list[dict]) -> tuple[list[dict], list[dict]]:
    """(trained runs, fixed-policy runs)."""
    return [r for r in results if not r["job"].get("policy")], [r for r in results if r["job"].get("policy")]


def write_report(outcome: Outcome, protocol: ProtocolSettings, out: Path) -> Report:
    """Write runs.csv/json, policies.csv/json, summary.csv/json, claims.md/json and the figures."""
    out.mkdir(parents=True, exist_ok=True)
    trained, fixed = split(outcome.results)
    write_text(out / "runs.csv", runs_csv(trained))
    write_json(out / "runs.json", trained)
    if fixed:
        write_text(out / "policies.csv", policies_csv(fixed))
        write_json(out / "policies.json", fixed)
    else:
        for name in ("policies.csv", "policies.json"):
            (out / name).unlink(missing_ok=True)
    summary = summarise(trained)
    write_json(out / "summary.json", summary)
    write_text(out / "summary.csv", summary_csv(summary))
    collisions = sum(int(r["metrics"]["collisions"]) for r in trained) if trained else None
    claims = evaluate(summary, collisions, trained)
    report = Report(summary, claims, [], quality(trained, fixed) if fixed else [], reliability(trained))
    write_json(out / "claims.json", {"claims": [claim.__dict__ for claim in claims], "policy_quality": report.quality,
                                     "reliability": report.reliability})
    write_text(out / "claims.md", claims_markdown(report, protocol, outcome))
    write_json(out / "protocol.json", protocol.to_json())
    if outcome.failures:
        write_json(out / "failures.json", [{"job": f.job.to_json(), "error": f.error, "detail": f.detail}
                                           for f in outcome.failures])
    else:
        (out / "failures.json").unlink(missing_ok=True)
    report.figures = figures.all_figures(summary, out)
    return report


def paired_text(claim: Claim) -> str:
    """The sign test of a claim, in words."""
    p = claim.paired
    if not p:
        return "-"
    return (f"as claimed against {p['against']} in {p['wins']} of {p['wins'] + p['losses'] + p['ties']} seeds "
            f"(the other way {p['losses']}, tied {p['ties']}; sign test p = {p['p']:.3g})")


def claims_markdown(report: Report, protocol: ProtocolSettings, outcome: Outcome) -> str:
    claims = report.claims
    held = sum(c.holds is True for c in claims)
    measured = sum(c.holds is not None for c in claims)
    trained = len(split(outcome.results)[0])
    where = "" if protocol.world == "freeway" else f" on {protocol.world.upper()} traffic"
    lines = [f"# Claims of Shapiro & Langley (2002), checked{where}", "",
             f"{trained} runs of {protocol.cycles:,} cycles, metrics over the last "
             f"{protocol.window:,}; {protocol.runs} runs per driver and density. "
             f"{held} of {measured} claims measured hold.", "",
             "Intervals apart: the 95% intervals of the claimed driver (or lane, or density) and its runner-up "
             "do not overlap. Paired: a sign test by seed (every driver's run k has seed k).", "",
             "| § | claim | result | evidence | intervals apart | paired by seed |", "|---|---|---|---|---|---|"]
    for c in claims:
        verdict = "not measured" if c.holds is None else "holds" if c.holds else "**does not hold**"
        apart = "-" if c.separated is None else "yes" if c.separated else "no"
        lines.append(f"| {c.section} | {c.statement} | {verdict} | {c.evidence} | {apart} | {paired_text(c)} |")
    lines += ["", *quality_markdown(report.quality), *reliability_markdown(report.reliability)]
    return "\n".join(lines).rstrip() + "\n"


def load_results(out: Path) -> list[dict]:
    return json.loads((out / "runs.json").read_text(encoding="utf-8"))
