"""Fixed policies on the trained runs' skill, traffic and seeds: is the learner's policy any good?

A trained driver should earn more of its own reward over the window than a
policy that never learned. The fixed policies choose without values:

- ``first``: the first applicable option (the interpreter's default chooser);
- ``random``: uniformly among the applicable options, from its own random stream;
- ``prefer-K``: option K (0-based) of a choice point whenever it applies, else the first.

The reward is linear in the world's reward features, so one run of a fixed
policy serves every driver: its window reward for a driver is that driver's
weights dotted with the run's mean features over the window.
"""

from __future__ import annotations

import random
import re
import statistics

from ..choice import FirstChooser
from ..errors import ConfigError
from ..sequential import total
from .evidence import improvement

POLICY_SEED = 104_729  # the random policy's stream is seeded apart from the world's and the learner's
_PREFER = re.compile(r"prefer-(\d+)")


class RandomChooser:
    """Uniform among applicable options. In commit mode a uniformly shuffled order makes each
    applicable option equally likely to be the first that applies."""

    def __init__(self, seed: int):
        self.random = random.Random(seed + POLICY_SEED)

    def choose(self, point, frame, candidates):
        return candidates[self.random.randrange(len(candidates))]

    def rank(self, point, frame, candidates):
        order = list(candidates)
        self.random.shuffle(order)
        return order


class PreferChooser:
    """Option ``index`` of every choice point whenever it applies, otherwise the first that does."""

    def __init__(self, index: int):
        self.index = index

    def choose(self, point, frame, candidates):
        return next((c for c in candidates if c.site.index == self.index), candidates[0])

    def rank(self, point, frame, candidates):
        return sorted(candidates, key=lambda c: c.site.index != self.index)  # stable: the rest keep source order


def check_policy(name: str, file: str = "--policies", key: str = "experiment.policies") -> str:
    """``name`` as one spelling of its policy (``prefer-01`` is ``prefer-1``); a ConfigError if it names none."""
    if name in ("first", "random"):
        return name
    found = _PREFER.fullmatch(name)
    if found:
        return f"prefer-{int(found.group(1))}"
    raise ConfigError(file, key, f"unknown fixed policy {name!r}; expected first, random or "
                      "prefer-K (K an option's 0-based index)")


def unreachable_preference(policies, programs) -> str | None:
    """What is wrong with a ``prefer-K`` policy whose K no choice point of ``programs`` has: it would be the
    first policy under another name. None if every K is some choice point's option."""
    widest = max((len(plan.means.options) for program in programs for plan in program.plans.values()
                  if plan.means and len(plan.means.options) > 1), default=0)
    for name in policies:
        found = _PREFER.fullmatch(name)
        if found and int(found.group(1)) >= widest:
            has = f"the skill's choice points have at most {widest} options (0-{widest - 1})" if widest else (
                "the skill has no choice points")
            return f"{name}: {has}, so it would take the first applicable option everywhere, as the first policy does"
    return None


def chooser(name: str, seed: int):
    """The chooser of a fixed policy, for the run with ``seed``."""
    check_policy(name)
    if name == "first":
        return FirstChooser()
    if name == "random":
        return RandomChooser(seed)
    return PreferChooser(int(_PREFER.fullmatch(name).group(1)))


def window_reward(weights: dict[str, float], feature_means: dict[str, float]) -> float:
    """Mean reward per cycle over the window, from the mean of each feature over it (the reward is linear)."""
    return total(w * feature_means[f] for f, w in weights.items())


def _spread(values: list[float]) -> dict:
    return {"mean": statistics.fmean(values), "min": min(values), "median": statistics.median(values),
            "max": max(values), "n": len(values)}


def _spread_text(found: dict) -> str:
    return f"{found['mean']:.3g} ({found['min']:.3g} / {found['median']:.3g} / {found['max']:.3g})"


def spread_text(values: list[float]) -> str:
    """``mean (min / median / max)`` to three figures: how the reports show a figure over seeds."""
    return _spread_text(_spread(values))


def quality(trained: list[dict], fixed: list[dict], measure=None) -> list[dict]:
    """Per study, density and driver: the trained window reward against each fixed policy's, paired by seed.

    ``trained`` and ``fixed`` are run results; a trained result without feature means (saved by an
    older version) is left out. The best ``prefer-K`` policy per driver (by mean) is reported as
    ``best prefer``, its name in ``best_prefer``. Where the trained runs have feature means too, each
    fixed policy's ``by_feature`` splits the gap by reward feature: the mean over the common seeds of
    weight x (trained mean - fixed mean), which sums to the gap in window reward.

    ``measure(weights, result)``, if given, compares another figure of each run under the driver's
    weights instead (a run for which it is None is left out), with no ``by_feature``: an episodic
    world's mean return per episode, which a constant cost per step leaves apart where the reward per
    cycle cannot tell policies apart.
    """
    by_seed: dict[tuple, dict[str, dict]] = {}
    for r in fixed:
        job = r["job"]
        by_seed.setdefault((job["study"], str(job["density"])), {}).setdefault(job["policy"], {})[job["seed"]] = r
    of = measure or (lambda weights, r: window_reward(weights, r["feature_means"]))  # a fixed policy's figure
    groups: dict[tuple, list[tuple[dict, float]]] = {}
    for r in trained:
        if r.get("window_reward") is None or "weights" not in r:
            continue
        value = r["window_reward"] if measure is None else measure(r["weights"], r)
        if value is not None:
            job = r["job"]
            groups.setdefault((job["study"], str(job["density"]), job["driver"]), []).append((r, value))
    rows = []
    for (study, density, driver), measured in groups.items():
        runs = [r for r, _ in measured]
        weights = runs[0]["weights"]
        policies = by_seed.get((study, density), {})
        seeds = [r["job"]["seed"] for r in runs]
        mine = {r["job"]["seed"]: value for r, value in measured}
        against = {}
        for policy, saved in policies.items():
            found = {s: of(weights, saved[s]) for s in seeds if s in saved}
            found = {s: v for s, v in found.items() if v is not None}
            if found:
                against[policy] = found
        prefer = {p: v for p, v in against.items() if p.startswith("prefer-")}
        shown = {p: v for p, v in against.items() if not p.startswith("prefer-")}
        best = max(prefer, key=lambda p: statistics.fmean(prefer[p].values())) if prefer else None
        if best:
            shown["best prefer"] = prefer[best]
        common = [s for s in seeds if all(s in v for v in shown.values())]
        row = {"study": study, "density": density, "driver": driver, "trained": _spread(list(mine.values())),
               "fixed": {}, "seeds": len(common), "best_prefer": best,
               "beats_all": sum(all(mine[s] > v[s] for v in shown.values()) for s in common) if shown else None,
               # Issue 10's strict reading counts a tie as not beating; this is the reading that counts it as not losing.
               "matches_all": sum(all(mine[s] >= v[s] for v in shown.values()) for s in common) if shown else None}
        features = {r["job"]["seed"]: r["feature_means"] for r in runs if "feature_means" in r and measure is None}
        for policy, values in shown.items():
            wins = sum(mine[s] > values[s] for s in values)
            row["fixed"][policy] = {**_spread(list(values.values())), "trained_wins": wins,
                                    "ties": sum(mine[s] == values[s] for s in values),
                                    "improvement": improvement([mine[s] for s in values], list(values.values()))}
            name = best if policy == "best prefer" else policy
            paired = [s for s in values if s in features]
            if paired:
                row["fixed"][policy]["by_feature"] = {
                    f: statistics.fmean(w * (features[s][f] - policies[name][s]["feature_means"][f]) for s in paired)
                    for f, w in weights.items() if w}
        rows.append(row)
    return rows


def cell(row: dict, policy: str) -> str:
    """A fixed policy's mean and the trained policy's wins against it, unclosed: ``-1.2 (wins 3/5``."""
    found = row["fixed"][policy]
    name = f"{row['best_prefer']}: " if policy == "best prefer" else ""
    ties = f", ties {found['ties']}" if found["ties"] else ""
    return f"{name}{found['mean']:.3g} (wins {found['trained_wins']}/{found['n']}{ties}"


def quality_markdown(rows: list[dict]) -> list[str]:
    """The policy-quality section of claims.md."""
    lines = ["## Policy quality: the trained policy against fixed policies on its own reward", "",
             "Mean reward per cycle over the window; each fixed policy runs on the same skill, traffic and "
             "seeds. Trained: mean (min / median / max) over seeds; wins: seeds (paired) in which the trained "
             "policy earns more (ties: seeds with the same reward; \"with ties\": the seeds in which it earns at "
             "least as much as every fixed policy); P(better): the probability that a trained run earns more than a run of the "
             "fixed policy, ties counting half (rliable's probability of improvement).", ""]
    if not rows:
        return [*lines, "Not measured: no fixed-policy runs (or the runs predate the feature means).", ""]
    names = sorted({p for r in rows for p in r["fixed"]})
    lines += ["| study | density | driver | trained | " + " | ".join(names) + " | beats every fixed policy |",
              "|---|---|---|---|" + "---|" * len(names) + "---|"]
    for r in rows:
        cells = [cell(r, p) + f", P(better) {r['fixed'][p]['improvement']:.2f})" if p in r["fixed"] else "-"
                 for p in names]
        beats = "-" if r["beats_all"] is None else f"{r['beats_all']} of {r['seeds']} seeds{tied(r)}"
        lines.append(f"| {r['study']} | {r['density']} | {r['driver']} | {_spread_text(r['trained'])} | " + " | ".join(cells)
                     + f" | {beats} |")
    return [*lines, "", *shortfall_markdown(rows)]


def tied(row: dict) -> str:
    """``, N with ties``: the seeds in which the trained policy earns at least as much as every fixed one, where
    ties make them more than those in which it earns more (nothing in a report of an older icarus)."""
    matched = row.get("matches_all")
    return f", {matched} with ties" if matched is not None and matched != row["beats_all"] else ""


def shortfall_markdown(rows: list[dict], shown: int = 2) -> list[str]:
    """Where a trained policy earns less than a fixed one on average: the reward features behind the gap."""
    lines = []
    for r in rows:
        for policy, found in r["fixed"].items():
            gap = r["trained"]["mean"] - found["mean"]
            if gap >= 0 or "by_feature" not in found:
                continue
            ranked = sorted(found["by_feature"].items(), key=lambda item: item[1])
            worst = [(f, v) for f, v in ranked[:shown] if v < 0]
            rest = total(v for f, v in ranked) - total(v for f, v in worst)
            parts = [f"{f} {v:+.3g}" for f, v in worst] + ([f"the other features {rest:+.3g}"] if len(ranked) > len(worst) else [])
            lines.append(f"- {r['study']}, {r['density']}, {r['driver']}, against {policy}: " + ", ".join(parts)
                         + f" (gap {gap:+.3g} a cycle)")
    if not lines:
        return []
    return ["Where the trained policy earns less than a fixed one (means over the seeds): the reward features "
            "that cost it most, weight x (trained mean - fixed mean) per cycle, and what the others add.", "",
            *lines, ""]
