"""Fingerprint of everything a refactor must leave bit-identical.

Runs a short experiment (every driver, both densities, road rage, fixed
policies: one run each of 3,000 cycles) and one saved model per density,
and prints a SHA-256 per output with the timing columns removed. Run it
on the commit before a change and after it; the lines must match:

    python benchmarks/fingerprint.py > before.txt   # on the old commit
    python benchmarks/fingerprint.py | diff before.txt -
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TIMING = {"seconds", "cycles_per_second", "elapsed", "started", "finished"}


def icarus(*args: str) -> None:
    command = [sys.executable, "-c", "import sys, cli; sys.exit(cli.main())", *args]
    subprocess.run(command, cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def digest_csv(path: Path) -> str:
    rows = list(csv.DictReader(path.open()))
    kept = [{k: v for k, v in row.items() if k not in TIMING} for row in rows]
    out = io.StringIO()
    for row in kept:
        out.write(json.dumps(row, sort_keys=True) + "\n")
    return hashlib.sha256(out.getvalue().encode()).hexdigest()


def strip_timing(value):
    if isinstance(value, dict):
        return {k: strip_timing(v) for k, v in value.items() if k not in TIMING}
    if isinstance(value, list):
        return [strip_timing(v) for v in value]
    return value


def digest_json(path: Path) -> str:
    data = strip_timing(json.loads(path.read_text()))
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        icarus("experiment", "--runs", "1", "--cycles", "3000", "--window", "2000",
               "--policies", "first,random,prefer-1", "--out", str(out / "experiment"), "--workers", "1")
        for name in ("runs.csv", "policies.csv", "summary.csv"):
            print(f"{name:28} {digest_csv(out / 'experiment' / name)}")
        for density in ("low", "high"):
            model = out / f"reckless-{density}.json"
            icarus("train", "plans/drive.icarus", "--reward", "rewards/reckless.toml", "--iterations", "5000",
                   "--window", "2000", "--density", density, "--seed", "7", "--out", str(model))
            print(f"{'model ' + density:28} {digest_json(model)}")
            print(f"{'checkpoint ' + density:28} {digest_json(model.with_suffix('.state.json'))}")


if __name__ == "__main__":
    main()
