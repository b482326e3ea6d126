"""Freeway simulation speed with plans/drive.icarus driving (issue target: >= 10,000 cycles/s at high density).

Reports, per density: cycles/s of the whole loop (decide, execute,
advance), and the split between the interpreter (decide) and the world
(execute + advance). Then the cost per cycle as the ring grows at the
high density's cars per mile, 20 to 320 cars, against n and n log n.

Run:  python benchmarks/freeway.py [--cycles N] [--repeats R]
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

from spread import cycles_and_repeats, spread  # benchmarks/spread.py: the script's folder is on the path

import icarus_lang
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.world import FreewayWorld

ROOT = Path(__file__).resolve().parent.parent


def measure(settings: FreewaySettings, cycles: int, seed: int) -> tuple[float, float, float]:
    """(seconds in decide, seconds in the world, total) for ``cycles`` cycles after a short settle."""
    world = FreewayWorld(settings, seed)
    interpreter = icarus_lang.Interpreter(icarus_lang.load(ROOT / "plans" / "drive.icarus", world.vocabulary), world)
    clock = time.perf_counter
    decide_time = world_time = 0.0
    for _ in range(200):
        world.execute(interpreter.decide().action)
        world.advance()
    for _ in range(cycles):
        t0 = clock()
        decision = interpreter.decide()
        t1 = clock()
        world.execute(decision.action)
        world.advance()
        t2 = clock()
        decide_time += t1 - t0
        world_time += t2 - t1
    return decide_time, world_time, decide_time + world_time


def whole_loop(settings: FreewaySettings, cycles: int, seed: int) -> float:
    """Cycles per second of the plain loop, without per-phase timers."""
    world = FreewayWorld(settings, seed)
    interpreter = icarus_lang.Interpreter(icarus_lang.load(ROOT / "plans" / "drive.icarus", world.vocabulary), world)
    decide, execute, advance = interpreter.decide, world.execute, world.advance
    start = time.perf_counter()
    for _ in range(cycles):
        execute(decide().action)
        advance()
    return cycles / (time.perf_counter() - start)


def main() -> None:
    args = cycles_and_repeats(__doc__, cycles=20_000)
    print(f"whole loop, cycles/s over {args.repeats} runs of {args.cycles:,} cycles (seeds 1..{args.repeats})")
    print(f"{'density':<10}{'cars':>6}{'min':>10}{'median':>10}{'max':>10}{'interpreter':>14}{'world':>8}")
    for density in ("low", "high"):
        settings = FreewaySettings().with_density(density)
        rates = [whole_loop(settings, args.cycles, seed) for seed in range(1, args.repeats + 1)]
        decide, world, total = measure(settings, args.cycles // 2, 1)
        print(f"{density:<10}{settings.traffic_cars:>6}{spread(rates)}"
              f"{decide / total:>13.0%}{world / total:>8.0%}")
    print("\ncost per cycle as the ring grows (high density, 25 cars/mile/lane)")
    print(f"{'cars':>6}{'road (ft)':>11}{'us/cycle':>10}{'world us':>10}{'x cost':>8}{'x n':>6}{'x n log n':>11}")
    base = None
    for cars in (20, 80, 320):
        length = cars * 5280 / (3 * 25)
        settings = replace(FreewaySettings().with_density("high"), road_length=length)
        _, world, total = measure(settings, args.cycles // 4, 1)
        per_cycle = total / (args.cycles // 4) * 1e6
        per_world = world / (args.cycles // 4) * 1e6
        if base is None:
            base = (per_world, cars)
        ratio_n = cars / base[1]
        ratio_nlogn = cars * math.log(cars) / (base[1] * math.log(base[1]))
        print(f"{cars:>6}{length:>11,.0f}{per_cycle:>10.1f}{per_world:>10.1f}{per_world / base[0]:>8.2f}"
              f"{ratio_n:>6.0f}{ratio_nlogn:>11.1f}")


if __name__ == "__main__":
    main()
