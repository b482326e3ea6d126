"""Does a driver's behaviour depend on something its reward table does not say? A constant added to every reward.

In a continuing discounted task, adding a constant c to every reward adds c / (1 - gamma) to every
value and changes no policy's ranking: an agent that learned its values exactly would behave the same.
SHARSHA's values start at 0, so the shift changes how far each value starts from its return, and an
option updated rarely keeps more of that start. This benchmark trains one driver with its rewards
shifted by each constant (the paper's protocol: 32,000 cycles, metrics over the last 20,000), on the
same seeds, and reports the behaviour and the window reward without the shift. Where the behaviour
moves with the shift, it is set by the learner's starting point, not the driver's preference
(docs/learning.md, "What the values' starting point decides").

Run:  python benchmarks/reward_shift.py --driver airport --shifts -2,0,2 --seeds 4000-4004 [--density low]
          [--config FILE] [--workers 2]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from icarus_lang.rewards import RewardTable  # noqa: E402

METRICS = ("lane_changes", "cutoffs", "speed_deviation", "window_reward")


@dataclass(frozen=True)
class ShiftedReward(RewardTable):
    """A reward table plus a constant on every cycle."""

    shift: float = 0.0

    def reward(self, features: dict[str, float]) -> float:
        return super().reward(features) + self.shift


def run(driver: str, density: str, seed: int, shift: float, config: str | None) -> dict:
    from icarus_lang.experiments.policies import window_reward
    from icarus_lang.experiments.runner import feature_means
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.run import parse_density
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward
    from icarus_lang.settings import load_settings

    settings = load_settings(ROOT / config if config else None)
    table = load_reward(ROOT / "rewards" / f"{driver}.toml", FEATURES)
    reward = ShiftedReward(table.name, table.description, table.weights, table.file, shift)
    training = Training(ROOT / "plans/drive.icarus", reward=reward, seed=seed, cycles=32_000, window=20_000,
                        freeway=settings.freeway_at(parse_density(density)), learner=settings.learner)
    means = feature_means(training.step, 32_000, 20_000)
    metrics = training.drive.metrics.summary()
    return {"seed": seed, "shift": shift, "lane_changes": metrics["lane_changes"], "cutoffs": metrics["cutoffs"],
            "speed_deviation": metrics["speed_deviation"], "window_reward": window_reward(table.weights, means)}


def seeds(text: str) -> list[int]:
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--driver", default="airport")
    parser.add_argument("--density", default="low")
    parser.add_argument("--shifts", default="-2,0,2", help="comma-separated constants added to every reward")
    parser.add_argument("--seeds", default="4000-4004", help="FIRST-LAST")
    parser.add_argument("--config", default=None, help="TOML file with [learner] and [freeway] settings")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    shifts = [float(s) for s in args.shifts.split(",")]
    jobs = [(args.driver, args.density, seed, shift, args.config) for shift in shifts for seed in seeds(args.seeds)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run, *zip(*jobs)))
    print(f"{args.driver}, {args.density} density, seeds {args.seeds}, config {args.config or 'default'}")
    print("shift    " + "  ".join(f"{m:>28}" for m in METRICS) + "   (min / median / max)")
    for shift in shifts:
        rows = [r for r in results if r["shift"] == shift]
        cells = []
        for metric in METRICS:
            values = [r[metric] for r in rows]
            cells.append(f"{min(values):8.3g} / {statistics.median(values):8.3g} / {max(values):8.3g}")
        print(f"{shift:+6.2f}   " + "  ".join(f"{c:>28}" for c in cells))
    print("per seed, lane changes: " + "; ".join(
        f"{seed}: " + " ".join(str(r["lane_changes"]) for shift in shifts for r in results
                                if r["seed"] == seed and r["shift"] == shift) for seed in seeds(args.seeds)))


if __name__ == "__main__":
    main()
