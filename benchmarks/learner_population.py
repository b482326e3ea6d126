"""Probe: within one run, several learners take turns and the one that earns most is kept.

Keeping the better of two whole runs by its own reward helps (docs/learning.md, "The better of two
runs"), at twice the training. This asks whether the same choice can be made inside one run of the
protocol's length: K learners, each with its own value functions, drive the one world in turn, a block
of cycles each, and each updates its values only from its own blocks (on-policy, as SHARSHA is; the
running mean reward that centring subtracts is the run's, shared); from ``--from`` on every reward is
credited to the learner whose action earned it, except in the first ``--settle`` cycles of a block,
spent in the state the last learner left, and the last one, whose reward comes in the next block; at
the first block's end from ``--select-at`` on, the learner with the highest mean credited reward drives
and learns alone to the run's end. The schedules count the run's cycles, so exploration still ends at
12,000. Close to population-based training (Jaderberg et al. 2017), with one world shared in time
rather than one each.

It is a probe, not a learner of the product: it runs ``icarus experiment`` with SHARSHA's learner
replaced in the worker processes (forked, as on Linux), so the experiment's reports, fixed policies and
checks apply unchanged; every option after the probe's own is the experiment's. The probe's settings
are in every run's fingerprint, so a folder's runs are reused only by the same probe with the same
settings. Only the active learner's state is checkpointed, so ``icarus train`` is not offered.

Run:  python benchmarks/learner_population.py [--members 2] [--block 500] [--from 6000]
          [--select-at 12000] [--settle 100] experiment --seed 1100 --runs 10 --out results-population
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from icarus_lang import agent  # noqa: E402
from icarus_lang.experiments import runner  # noqa: E402
from icarus_lang.learning import Learner  # noqa: E402
from icarus_lang.learning.values import Encoder  # noqa: E402


class Population(Learner):
    """SHARSHA with ``members`` sets of value functions taking turns; see the module's docstring."""

    members, block, credit_from, select_at, settle = 2, 500, 6000, 12000, 100  # set by main()

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        encoder = self.encoder
        self.sets = [(self.functions, encoder)]
        for _ in range(self.members - 1):
            functions: dict = {}
            self.sets.append((functions, Encoder(functions, encoder.state, encoder._read_state, encoder.bins)))
        self.active = self.actor = 0  # who chooses now; whose action the next reward follows
        self.selected = self.members == 1
        self.sums, self.counts = [0.0] * self.members, [0] * self.members
        self.block_start = 0

    def observe(self, stack, reward, cycle: bool = True) -> None:
        credited = self.cycle >= self.credit_from and self.cycle - self.block_start > self.settle
        if reward is not None and not self.selected and credited:
            self.sums[self.actor] += reward
            self.counts[self.actor] += 1
        super().observe(stack, reward, cycle)
        self.actor = self.active
        if self.selected or not cycle or self.cycle % self.block:
            return
        if self.cycle >= self.select_at:
            self._hand_over(max(range(self.members), key=self.mean_credited))
            self.selected = True
        else:
            self._hand_over((self.active + 1) % self.members)
        self.block_start = self.cycle

    def mean_credited(self, member: int) -> float:
        """The mean reward credited to a member so far (-inf before any: never kept over one that earned)."""
        return self.sums[member] / self.counts[member] if self.counts[member] else float("-inf")

    def _hand_over(self, member: int) -> None:
        """The traces of the learner handing over end, as at an episode's end, with no update across."""
        if member == self.active:
            return
        self._rescale()
        for vf in self.functions.values():
            vf.trace = None
        self._previous = None
        self.active = member
        self.functions, self.encoder = self.sets[member]

    def restore(self, state: dict) -> None:
        """The active learner's state (as ``Agent.trained_functions`` saves and restores it), its new encoder kept."""
        super().restore(state)
        self.sets[self.active] = (self.functions, self.encoder)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--members", type=int, default=2, help="learners taking turns (1: SHARSHA as it is)")
    parser.add_argument("--block", type=int, default=500, help="cycles a learner drives before the next")
    parser.add_argument("--from", dest="credit_from", type=int, default=6000, help="first cycle credited")
    parser.add_argument("--select-at", type=int, default=12000, help="cycle at which the best is kept")
    parser.add_argument("--settle", type=int, default=100, help="cycles of a block not credited")
    known, rest = parser.parse_known_args(argv)
    if known.members < 1 or known.block < 1 or known.settle >= known.block:
        parser.error("--members and --block must be at least 1, and --settle less than --block")
    if not rest or rest[0] != "experiment":
        parser.error("the probe runs icarus experiment: give 'experiment' and its options after the probe's")
    names = ("members", "block", "credit_from", "select_at", "settle")
    for name in names:
        setattr(Population, name, getattr(known, name))
    agent.Learner = Population  # what Agent._learner builds; the experiment's forked workers inherit it
    plain = runner.code_inputs
    probe = ",".join(f"{name}={getattr(known, name)}" for name in names)
    runner.code_inputs = lambda: {**plain(), "learner_population": probe}  # not reused as SHARSHA's, nor it as ours
    from icarus_lang.cli.app import main as icarus

    sys.argv = ["icarus", *rest]
    return icarus()


if __name__ == "__main__":
    sys.exit(main())
