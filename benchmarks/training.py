"""Training speed: SHARSHA learning while plans/drive.icarus drives (issue target: >= 8,000 cycles/s at high density).

A full training run as ``icarus train`` does it (32,000 cycles, learning
on, epsilon-greedy exploration), timed for several seeds and rewards. Beside
the rates, the median number of choices between options met per cycle: each
is investigated and valued, so a policy that meets more costs more a cycle
(docs/performance.md).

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


def rate(density: str, reward: str, seed: int, cycles: int, learner: SharshaSettings) -> tuple[float, float]:
    """Cycles per second, and the choices met per cycle (what the learned policy makes a cycle cost)."""
    table = load_reward(ROOT / "rewards" / f"{reward}.toml", FEATURES)
    training = Training(ROOT / "plans" / "drive.icarus", reward=table, freeway=FreewaySettings().with_density(density),
                        learner=learner, seed=seed, cycles=cycles)
    with settled():  # as icarus train's loop runs
        start = time.perf_counter()
        for _ in range(cycles):
            training.step()
        speed = cycles / (time.perf_counter() - start)
    return speed, choices_per_cycle(training)


def choices_per_cycle(training: Training) -> float:
    """Choices between two or more options met per cycle so far, from the run's diagnostics."""
    met = {r.choice_point: r.met for r in training.report().choices if r.period == "training"}
    return sum(met.values()) / training.cycle


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=32_000)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--config", default=None, help="TOML file with [learner] settings (default: the defaults)")
    args = parser.parse_args()
    learner = load_settings(args.config, ("learner",)).learner
    print(f"training cycles/s, {args.cycles:,} cycles per run, seeds 1..{args.seeds}")
    print(f"{'density':<9}{'reward':<14}{'min':>9}{'median':>9}{'max':>9}{'32,000 cycles in':>18}{'choices/cycle':>15}")
    for density in ("high", "low"):
        for reward in ("airport", "safe"):
            runs = [rate(density, reward, seed, args.cycles, learner) for seed in range(1, args.seeds + 1)]
            rates = [speed for speed, _ in runs]
            median = statistics.median(rates)
            print(f"{density:<9}{reward:<14}{min(rates):>9,.0f}{median:>9,.0f}{max(rates):>9,.0f}"
                  f"{32_000 / median:>16.1f} s{statistics.median(c for _, c in runs):>15.2f}")


if __name__ == "__main__":
    main()
