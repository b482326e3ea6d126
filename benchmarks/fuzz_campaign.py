"""A long fuzz campaign: N malformed plan files, reward tables and settings files, loaded as the CLI loads them.

Prints how many cases ended in each outcome (a documented error type, ``ok``,
or ``escape:<type>``), the slowest case (CPU seconds, the bound; and wall
seconds, which on a shared machine include waiting for a core), and the
largest per-case peak of Python memory (tracemalloc: every input of 64 KB or
more and one smaller case in 20, run a second time: tracemalloc slows a
case several times), and saves every escaping input under ``--out``.
Case ``i`` depends only on ``--seed`` and ``i``, so a campaign can run in chunks
(``--start``) and any case can be replayed alone (``--replay``); SIGTERM stops
a run after the case in progress and prints the summary so far::

    nice python benchmarks/fuzz_campaign.py --cases 25000 --start 0
    nice python benchmarks/fuzz_campaign.py --cases 25000 --start 25000   # ... and so on
"""

from __future__ import annotations

import argparse
import collections
import random
import resource
import signal
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import fuzz_inputs  # noqa: E402

TIME_LIMIT = 2.0  # seconds a case may take (the bound)
MEMORY_LIMIT = 200 * 2**20  # bytes of peak memory a case under 1 MB may take
TRACED_SIZE = 64 * 1024  # inputs this large (bytes) always have their memory traced
TRACED_EVERY = 20  # and one smaller case in this many


_stopping = False


def _stop(signum, frame) -> None:
    global _stopping
    _stopping = True


def case(seed: int, index: int, plans, tables):
    return fuzz_inputs.make_case(random.Random(seed * 1_000_003 + index), plans, tables)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=100_000, help="cases to run")
    parser.add_argument("--start", type=int, default=0, help="index of the first case")
    parser.add_argument("--seed", type=int, default=0, help="campaign seed")
    parser.add_argument("--out", type=Path, default=Path("fuzz-escapes"), help="where escaping inputs are saved")
    parser.add_argument("--replay", type=int, help="run only this case index and print its outcome")
    parser.add_argument("--no-memory", action="store_true", help="skip tracemalloc (faster; no memory figures)")
    args = parser.parse_args()

    plans, tables = fuzz_inputs.plan_seeds(), fuzz_inputs.table_seeds()
    indices = [args.replay] if args.replay is not None else range(args.start, args.start + args.cases)
    outcomes: collections.Counter = collections.Counter()
    by_mutation: dict = collections.defaultdict(collections.Counter)
    slowest, slowest_wall = (0.0, None), (0.0, None)
    heaviest, traced = (0, None), 0
    over_time, over_memory, escapes = [], [], []
    largest_input = 0
    fuzz_inputs._freeway_world()  # built once, outside the timed cases
    started = time.perf_counter()
    signal.signal(signal.SIGTERM, _stop)
    stopped = False
    with fuzz_inputs.scratch() as scratch:
        directory = Path(scratch)
        for done, index in enumerate(indices, 1):
            if _stopping:  # SIGTERM: report what was done (a background job ignores Ctrl-C)
                stopped = True
                break
            target, mutation, data = case(args.seed, index, plans, tables)
            size = len(data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data)
            largest_input = max(largest_input, size)
            t0, c0 = time.perf_counter(), time.process_time()
            outcome = fuzz_inputs.run_case(target, data, directory)
            seconds, wall = time.process_time() - c0, time.perf_counter() - t0
            peak = 0
            if not args.no_memory and (size >= TRACED_SIZE or index % TRACED_EVERY == 0):
                # Run again under tracemalloc, which would slow the timed run several times.
                tracemalloc.start()
                again = fuzz_inputs.run_case(target, data, directory)
                peak = tracemalloc.get_traced_memory()[1]
                tracemalloc.stop()
                traced += 1
                if again != outcome:
                    outcome = f"escape:unrepeatable({outcome}/{again})"
            label = (index, target, mutation, size)
            outcomes[outcome] += 1
            by_mutation[f"{target}/{mutation}"][outcome] += 1
            if seconds > slowest[0]:
                slowest = (seconds, label)
            if wall > slowest_wall[0]:
                slowest_wall = (wall, label)
            if peak > heaviest[0]:
                heaviest = (peak, label)
            if seconds > TIME_LIMIT:
                over_time.append((seconds, label))
            if size < 2**20 and peak > MEMORY_LIMIT:
                over_memory.append((peak, label))
            if outcome.startswith("escape:"):
                escapes.append((outcome, label))
                args.out.mkdir(parents=True, exist_ok=True)
                suffix = ".icarus" if target == "plan" else ".toml"
                raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data
                (args.out / f"case-{args.seed}-{index}{suffix}").write_bytes(raw)
            if done % 5000 == 0:
                print(f"  {done:,} cases, {time.perf_counter() - started:,.0f} s", file=sys.stderr, flush=True)

    total = sum(outcomes.values())
    first = indices[0]  # --replay runs one case, not --start's
    print(f"cases {first:,}..{first + total - 1:,} (seed {args.seed}): {total:,} in "
          f"{time.perf_counter() - started:,.1f} s" + (" (stopped by SIGTERM before the end)" if stopped else ""))
    for outcome, count in outcomes.most_common():
        print(f"  {outcome:<22} {count:>8,}")
    print("by target/mutation:")
    for key in sorted(by_mutation):
        print(f"  {key:<22} " + ", ".join(f"{o} {c:,}" for o, c in by_mutation[key].most_common()))
    print(f"escapes: {len(escapes)}" + "".join(f"\n  {o} case {lab}" for o, lab in escapes[:20]))
    print(f"slowest case: {slowest[0]:.3f} s of CPU  (index, target, mutation, bytes) = {slowest[1]}")
    print(f"slowest case by the clock: {slowest_wall[0]:.3f} s  {slowest_wall[1]}")
    print(f"cases over {TIME_LIMIT:g} s of CPU: {len(over_time)}"
          + "".join(f"\n  {s:.2f} s {lab}" for s, lab in over_time[:20]))
    if not args.no_memory:
        print(f"largest per-case peak (tracemalloc, {traced:,} cases traced): {heaviest[0] / 2**20:.1f} MB  {heaviest[1]}")
        print(f"traced cases under 1 MB over {MEMORY_LIMIT / 2**20:.0f} MB: {len(over_memory)}")
    print(f"largest input: {largest_input:,} bytes")
    print(f"process peak RSS (everything loaded, numba included): "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    sys.exit(1 if escapes or over_time or over_memory else 0)


if __name__ == "__main__":
    main()
