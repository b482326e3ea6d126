"""Training cycles per second of plans/drive.icarus on SUMO traffic (issue 14's target: 1,500 at high density).

    python benchmarks/sumo_speed.py [--density high] [--cycles 5000] [--seed 0]

One process, one core: SUMO steps in process through libsumo, the learner trains on rewards/safe.toml.
Also reports SUMO's own stepping rate with the agent's queries and nothing else, the floor of a cycle.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from icarus_lang import Agent
from icarus_lang.sumo.world import SumoWorld

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--density", default="high")
    parser.add_argument("--cycles", type=int, default=5_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    world = SumoWorld(args.density, args.seed)
    agent = Agent(ROOT / "plans" / "drive.icarus", world, reward=ROOT / "rewards" / "safe.toml", seed=args.seed)
    agent.train(200)  # compiled plans and caches warmed
    start = time.perf_counter()
    summary = agent.train(args.cycles)
    training = args.cycles / (time.perf_counter() - start)
    start = time.perf_counter()
    for _ in range(args.cycles):
        world.execute(None)
        world.advance()
    stepping = args.cycles / (time.perf_counter() - start)
    print(f"SUMO ring, {args.density} density ({world.settings.traffic_cars} cars), seed {args.seed}")
    print(f"training: {training:,.0f} cycles/s over {args.cycles:,} cycles (mean reward {summary.mean_reward:.3f})")
    print(f"SUMO stepping with the agent's queries, no skill: {stepping:,.0f} cycles/s")
    world.close()


if __name__ == "__main__":
    main()
