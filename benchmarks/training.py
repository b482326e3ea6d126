"""Training speed: SHARSHA learning while plans/drive.icarus drives (issue target: >= 8,000 cycles/s at high density).

A full training run as ``icarus train`` does it (32,000 cycles, learning
on, epsilon-greedy exploration), timed for several seeds and rewards.

Run:  python benchmarks/training.py [--cycles N] [--seeds S] [--config FILE]  (FILE: [learner] settings)
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from icarus_lang.freeway.features import FEATURES
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.train import Training
from icarus_lang.heap import settled
from icarus_lang.learning import SharshaSettings
from icarus_lang.rewards import load_reward
from icarus_lang.settings import load_settings

ROOT = Path(__file__).resolve().parent.parent


def rate(density: str, reward: str, seed: int, cycles: int, learner: SharshaSettings) -> float:
    table = load_reward(ROOT / "rewards" / f"{reward}.toml", FEATURES)
    training = Training(ROOT / "plans" / "drive.icarus", reward=table, freeway=FreewaySettings().with_density(density),
                        learner=learner, seed=seed, cycles=cycles)
    with settled():  # as icarus train's loop runs
        start = time.perf_counter()
        for _ in range(cycles):
            training.step()
        return cycles / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=32_000)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--config", default=None, help="TOML file with [learner] settings (default: the defaults)")
    args = parser.parse_args()
    learner = load_settings(args.config, ("learner",)).learner
    print(f"training cycles/s, {args.cycles:,} cycles per run, seeds 1..{args.seeds}")
    print(f"{'density':<9}{'reward':<14}{'min':>9}{'median':>9}{'max':>9}{'32,000 cycles in':>18}")
    for density in ("high", "low"):
        for reward in ("airport", "safe"):
            rates = [rate(density, reward, seed, args.cycles, learner) for seed in range(1, args.seeds + 1)]
            median = statistics.median(rates)
            print(f"{density:<9}{reward:<14}{min(rates):>9,.0f}{median:>9,.0f}{max(rates):>9,.0f}"
                  f"{32_000 / median:>16.1f} s")


if __name__ == "__main__":
    main()
