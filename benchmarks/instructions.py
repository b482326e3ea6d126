"""Instructions per training cycle, counted by valgrind: a measure that does not drift with the machine.

Wall-clock rates on this VM drift by 10-30% from run to run, more than most
optimisations gain. Callgrind counts the instructions the CPU executes, and
with the hash seed fixed the count repeats to the last digit, whatever else
the machine is doing. It does not weigh cache misses or numpy's vector code
as time does, so confirm a gain in wall-clock time (benchmarks/training.py).

Each part of a cycle is counted by calling it through ``operator.call``,
used nowhere else, and telling callgrind to count only inside that function.

Run:  python benchmarks/instructions.py [--cycles 3000] [--warm 500] [--reward airport] [--density high] [--config FILE]

``--warm 20000`` counts late in a run, where the learned policy decides what a cycle costs.
Needs valgrind (Debian's package).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PARTS = ("cycle", "decide", "learner", "world")
WARM = 500  # default cycles before counting: every calling path has met its value function


def child(part: str, cycles: int, warm: int, reward: str, density: str, config: str | None) -> None:
    """Train, counting only ``part`` of each cycle (run under callgrind)."""
    import operator

    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward
    from icarus_lang.settings import load_settings

    table = load_reward(ROOT / "rewards" / f"{reward}.toml", FEATURES)
    training = Training(ROOT / "plans" / "drive.icarus", reward=table, freeway=FreewaySettings().with_density(density),
                        learner=load_settings(config, ("learner",)).learner, seed=1, cycles=warm + cycles)
    for _ in range(warm):
        training.step()
    drive = training.drive
    counted = operator.call
    if part == "decide":
        interpreter = drive.interpreter
        decide = interpreter.decide
        interpreter.decide = lambda: counted(decide)
    elif part == "learner":
        observe = drive.learner.observe
        drive.learner.observe = lambda stack, reward: counted(observe, stack, reward)
    elif part == "world":
        world = drive.world
        execute, advance = world.execute, world.advance
        world.execute = lambda action: counted(execute, action)
        world.advance = lambda: counted(advance)
    step = training.step if part != "cycle" else (lambda: counted(training.step))  # with its diagnostics
    for _ in range(cycles):
        step()


def count(part: str, args) -> int:
    command = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", "--collect-atstart=no",
               "--toggle-collect=_operator_call", sys.executable, __file__, "--child", part,
               "--cycles", str(args.cycles), "--warm", str(args.warm), "--reward", args.reward, "--density", args.density,
               *(["--config", args.config] if args.config else [])]
    done = subprocess.run(command, capture_output=True, text=True, env={**os.environ, "PYTHONHASHSEED": "0"},
                          check=False)
    found = re.search(r"Collected : (\d+)", done.stderr)
    if done.returncode != 0 or not found:
        raise SystemExit(f"valgrind failed for {part}:\n{done.stderr[-2000:]}")
    return int(found.group(1)) // args.cycles


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3000)
    parser.add_argument("--warm", type=int, default=WARM, help="cycles trained before counting (default %(default)s)")
    parser.add_argument("--reward", default="airport")
    parser.add_argument("--density", default="high")
    parser.add_argument("--config", default=None, help="TOML file with [learner] settings (default: the defaults)")
    parser.add_argument("--child", choices=PARTS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.cycles, args.warm, args.reward, args.density, args.config)
        return
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed (apt-get install valgrind)")
    print(f"instructions per training cycle ({args.reward}, {args.density} density, {args.cycles:,} cycles "
          f"after {args.warm:,} trained)")
    with ThreadPoolExecutor(2) as pool:  # each count is one valgrind process
        counts = dict(zip(PARTS, pool.map(lambda part: count(part, args), PARTS)))
    total = counts["cycle"]
    for part in PARTS:
        share = "" if part == "cycle" else f"{counts[part] / total:7.0%}"
        print(f"  {part:<10}{counts[part]:>10,}{share}")
    rest = total - sum(counts[p] for p in PARTS[1:])
    print(f"  {'rest':<10}{rest:>10,}{rest / total:7.0%}   (reward, metrics, the loop)")


if __name__ == "__main__":
    main()
