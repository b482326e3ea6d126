"""Interpreter speed: plans/drive.icarus evaluated each cycle against a stub world.

The stub's sensors return fixed values, so this measures the interpreter
alone (issue target: at least 50,000 cycles/s on one core). Three scenes
exercise different paths through the skill:

    open-road      no car ahead or behind, at target speed: Drive -> Cruise
    trouble-ahead  a slower car ahead, both adjacent lanes clear: a 4-way choice
    trouble-behind a faster car behind at target speed: a 3-way choice

Run:  python benchmarks/interpreter.py [--cycles N] [--repeats R]
"""

from __future__ import annotations

import time
from pathlib import Path

from spread import cycles_and_repeats, spread  # benchmarks/spread.py: the script's folder is on the path

import icarus_lang
from icarus_lang.freeway.vocabulary import ACTIONS, SENSORS

ROOT = Path(__file__).resolve().parent.parent


class Car:
    def __init__(self, speed: float):
        self.speed = speed


def stub_world(scene: str) -> icarus_lang.World:
    ahead = Car(50.0) if scene == "trouble-ahead" else None
    behind = Car(70.0) if scene == "trouble-behind" else None
    speed = 60.0 if scene == "trouble-ahead" else 62.0
    values = {
        "target-speed": 62.0, "lane": 2, "car-ahead-center": ahead, "car-behind-center": behind,
        "car-ahead-left": None, "car-behind-left": None, "car-ahead-right": None, "car-behind-right": None,
        "distance-ahead": 150.0 if ahead else None, "distance-behind": 80.0 if behind else None,
        "time-to-impact": 10.2 if ahead else None, "time-to-impact-behind": 6.8 if behind else None,
        "lane-clear-left": True, "lane-clear-right": True, "cars-near-left": 1, "cars-near-right": 2,
        "nearby-cars": 3, "changing-lanes": False,
    }
    world = icarus_lang.World()
    for spec in SENSORS:
        if spec.name == "velocity":
            world.add_sensor("velocity", lambda car=None: speed if car is None else car.speed, arity=(0, 1))
        elif spec.name == "distance":
            world.add_sensor("distance", lambda car: 100.0, arity=1)
        else:
            value = values[spec.name]
            world.add_sensor(spec.name, lambda value=value: value, returns=spec.returns)
    for spec in ACTIONS:
        world.add_action(spec.name)
    return world


def cycles_per_second(scene: str, cycles: int, repeats: int) -> list[float]:
    world = stub_world(scene)
    program = icarus_lang.load(ROOT / "plans" / "drive.icarus", world.vocabulary)
    interpreter = icarus_lang.Interpreter(program, world)
    decide = interpreter.decide
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(cycles):
            decide()
        rates.append(cycles / (time.perf_counter() - start))
    return rates


def main() -> None:
    args = cycles_and_repeats(__doc__, cycles=50_000)
    print(f"cycles/s over {args.repeats} runs of {args.cycles:,} cycles each")
    print(f"{'scene':<16}{'min':>10}{'median':>10}{'max':>10}")
    for scene in ("open-road", "trouble-ahead", "trouble-behind"):
        rates = cycles_per_second(scene, args.cycles, args.repeats)
        print(f"{scene:<16}{spread(rates)}")


if __name__ == "__main__":
    main()
