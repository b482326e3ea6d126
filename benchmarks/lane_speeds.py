"""Lane speeds: does the traffic keep changing, or does each lane freeze into one platoon?

Drives the skill with uniformly random choices (no learner) for 8,000 cycles per seed and reports,
per lane over cycles 4,000-8,000 (sampled every 50), the traffic's mean speed, its standard deviation
over time, and the lowest desired speed among the lane's cars at the end: a lane whose speed equals
its slowest car's desired speed and barely varies is one platoon behind that car. Also the run's
lane changes and speed deviation (mph).

Run:  python benchmarks/lane_speeds.py [--seed 1000] [--seeds 8] [--density low] [--config FILE]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from icarus_lang import load  # noqa: E402
from icarus_lang.experiments.policies import chooser  # noqa: E402
from icarus_lang.freeway.params import MPH  # noqa: E402
from icarus_lang.freeway.run import Drive, parse_density  # noqa: E402
from icarus_lang.freeway.world import FreewayWorld  # noqa: E402
from icarus_lang.settings import load_settings  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--density", default="low")
    parser.add_argument("--config", default=None, help="TOML file with [freeway] settings")
    args = parser.parse_args()
    settings = load_settings(args.config, ("freeway",)).freeway_at(parse_density(args.density))
    print("seed  mean speed by lane (left center right)  sd over time  slowest desired speed  lane changes  speed dev")
    for seed in range(args.seed, args.seed + args.seeds):
        world = FreewayWorld(settings, seed)
        drive = Drive(load(ROOT / "plans/drive.icarus", world.vocabulary), world, chooser=chooser("random", seed),
                      record_from=4000)
        samples = []
        for cycle in range(8000):
            drive.step()
            if cycle >= 4000 and cycle % 50 == 0:
                road = world.road
                samples.append([road.v[road.lane == lane].mean() / MPH for lane in range(3)])
        speeds, road, metrics = np.array(samples), world.road, drive.metrics.summary()
        slowest = [float((road.v0[road.lane == lane] / MPH).min()) if (road.lane == lane).any() else float("nan")
                   for lane in range(3)]
        print(f"{seed}  {' '.join(f'{v:5.1f}' for v in speeds.mean(axis=0))}"
              f"                    {' '.join(f'{v:4.1f}' for v in speeds.std(axis=0))}"
              f"     {' '.join(f'{v:5.1f}' for v in slowest)}      {metrics['lane_changes']:5d}"
              f"        {metrics['speed_deviation']:.2f}")


if __name__ == "__main__":
    main()
