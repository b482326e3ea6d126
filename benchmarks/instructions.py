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
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PARTS = ("cycle", "decide", "learner", "world")
WARM = 500  # default cycles before counting: every calling path has met its value function
HASHED = {**os.environ, "PYTHONHASHSEED": "0"}  # so that the count repeats to the last digit


def training(cycles: int, warm: int, reward: str, density: str, config: str | None, state: dict | None = None):
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.freeway.params import FreewaySettings
    from icarus_lang.freeway.train import Training
    from icarus_lang.rewards import load_reward
    from icarus_lang.settings import load_settings

    table = load_reward(ROOT / "rewards" / f"{reward}.toml", FEATURES)
    return Training(ROOT / "plans" / "drive.icarus", reward=table, freeway=FreewaySettings().with_density(density),
                    learner=load_settings(config, ("learner",)).learner, seed=1, cycles=warm + cycles, state=state)


def warm_up(args, checkpoint: str) -> None:
    """Train the first ``warm`` cycles outside valgrind and save the run's checkpoint (it continues bit for bit)."""
    run = training(args.cycles, args.warm, args.reward, args.density, args.config)
    for _ in range(args.warm):
        run.step()
    Path(checkpoint).write_text(json.dumps(run.state()))


def child(part: str, args, checkpoint: str | None) -> None:
    """Continue from the warm-up's checkpoint, counting only ``part`` of each cycle (run under callgrind)."""
    import operator

    state = json.loads(Path(checkpoint).read_text()) if checkpoint else None
    run = training(args.cycles, args.warm, args.reward, args.density, args.config, state)
    drive = run.drive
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
    step = run.step if part != "cycle" else (lambda: counted(run.step))  # with its diagnostics
    for _ in range(args.cycles):
        step()


def _script(args, *extra: str) -> list[str]:
    return [sys.executable, __file__, "--cycles", str(args.cycles), "--warm", str(args.warm), "--reward", args.reward,
            "--density", args.density, *(["--config", args.config] if args.config else []), *extra]


def count(part: str, args, checkpoint: str | None) -> int:
    command = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", "--collect-atstart=no",
               "--toggle-collect=_operator_call",
               *_script(args, "--child", part, *(["--checkpoint", checkpoint] if checkpoint else []))]
    done = subprocess.run(command, capture_output=True, text=True, env=HASHED, check=False)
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
    parser.add_argument("--checkpoint", help=argparse.SUPPRESS)
    parser.add_argument("--warm-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.warm_only:
        warm_up(args, args.checkpoint)
        return
    if args.child:
        child(args.child, args, args.checkpoint)
        return
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed (apt-get install valgrind)")
    print(f"instructions per training cycle ({args.reward}, {args.density} density, {args.cycles:,} cycles "
          f"after {args.warm:,} trained)")
    with tempfile.TemporaryDirectory() as scratch:
        checkpoint = None
        if args.warm:  # trained at full speed, with the same hash seed as the counted cycles
            checkpoint = str(Path(scratch) / "warm.json")
            subprocess.run(_script(args, "--warm-only", "--checkpoint", checkpoint), env=HASHED, check=True)
        with ThreadPoolExecutor(2) as pool:  # each count is one valgrind process
            counts = dict(zip(PARTS, pool.map(lambda part: count(part, args, checkpoint), PARTS)))
    total = counts["cycle"]
    for part in PARTS:
        share = "" if part == "cycle" else f"{counts[part] / total:7.0%}"
        print(f"  {part:<10}{counts[part]:>10,}{share}")
    rest = total - sum(counts[p] for p in PARTS[1:])
    print(f"  {'rest':<10}{rest:>10,}{rest / total:7.0%}   (reward, metrics, the loop)")


if __name__ == "__main__":
    main()
