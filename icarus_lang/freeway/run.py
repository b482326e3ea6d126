"""Driving a program in the freeway world: ``icarus run`` and training, the generic agent loop with metrics.

One cycle (``icarus_lang/agent.py``): the interpreter decides from the
sensors, the learner learns, the world carries out the action and advances
one time step; then the metrics record the result.
"""

from __future__ import annotations

from collections import deque

from ..agent import Agent, Step
from ..check import CheckedProgram
from ..errors import ConfigError
from .features import Metrics
from .params import DENSITIES
from .world import FreewayWorld


def parse_density(text: str) -> float | str:
    """``low``, ``high`` or a number of cars per mile per lane."""
    if text in DENSITIES:
        return text
    try:
        value = float(text)
    except ValueError:
        raise ConfigError("--density", "", f"expected {' or '.join(DENSITIES)} or cars per mile per lane, not {text!r}") from None
    if not 0 < value <= 60:
        raise ConfigError("--density", "", f"expected a density above 0 and at most 60 cars per mile per lane, not {value:g}")
    return value


def density_name(text: str) -> str:
    """One name for one density: ``low``, ``high``, or cars per mile per lane as ``%g`` (8 is low, 25 is
    high, 12.0 is 12), so that runs at one density are reported together; a ConfigError as for parse_density."""
    density = parse_density(text)
    if isinstance(density, str):
        return density
    return next((name for name, cars in DENSITIES.items() if cars == density), f"{density:g}")


# The reward features Metrics.record reads: a checkpoint keeps these of each cycle recorded.
RECORDED_FEATURES = ("speed-deviation", "lane-change", "cutoff", "collision", "passed")


class Drive(Agent):
    """A program driving one freeway world; metrics over the cycles from ``record_from`` on.

    The cycle is the generic one of :class:`~icarus_lang.agent.Agent` (the
    freeway's episode never ends); this adds the freeway's behaviour
    metrics. With a ``learner`` (a :class:`~icarus_lang.learning.Learner`,
    or settings to build one with ``seed``, ``functions`` and ``cycle``)
    and a ``reward`` table, each cycle also trains.
    """

    def __init__(self, program: CheckedProgram, world: FreewayWorld, chooser=None, record_from: int = 0,
                 learner=None, reward=None, history: int = 0, **agent):
        super().__init__(program, world, reward=reward, learner=learner, chooser=chooser, **agent)
        self.metrics = Metrics()
        self.record_from = record_from
        # What the metrics recorded, of the last ``history`` cycles: a run resumed and trained for
        # longer measures a later window, and replays its start from here.
        self.history: deque | None = deque(maxlen=history) if history else None

    def step(self) -> Step:
        step = super().step()
        if self.cycle > self.record_from:  # the cycle just run, counted from 0, is in the window
            world = self.world
            record = (world.last_action, step.features, world.agent_lane, world.following_gap())
            self.metrics.record(*record)
            if self.history is not None:
                self.history.append(record)
        return step

    # -- checkpoints ------------------------------------------------------------------

    def state(self) -> dict:
        """Not this: a freeway run's whole state, its metrics' history included, is its Training's."""
        raise TypeError("a freeway run's state is Training.state() (icarus_lang/freeway/train.py), not its Drive's")

    def loop_state(self) -> dict:
        """The loop's counters and the recorded history, as JSON values: the part of a freeway checkpoint
        (``icarus_lang/checkpoint.py``) that is the drive's own; ``Training.state`` holds the rest."""
        records = list(self.history or ())
        history = {"actions": [r[0] for r in records], "lanes": [r[2] for r in records],
                   "following": [r[3] for r in records],
                   "features": {name: [r[1][name] for r in records] for name in RECORDED_FEATURES}}
        return {"cycle": self.cycle, "reward": self.reward, "reward_sum": self.reward_sum, "history": history}

    def restore_loop(self, state: dict) -> None:
        """Continue from :meth:`loop_state`: the metrics are those of the cycles from ``record_from`` on,
        replayed from the history in the order they were recorded."""
        self.cycle, self.reward_sum = int(state["cycle"]), float(state["reward_sum"])
        self.reward = None if state["reward"] is None else float(state["reward"])
        self.features = self.world.feature_values()  # the restored world's: what state features read
        saved = state["history"]
        columns = {name: [float(v) for v in values] for name, values in saved["features"].items()}
        kept = len(saved["actions"])
        if not all(len(c) == kept for c in (saved["lanes"], saved["following"], *columns.values())):
            raise ValueError("history: its columns differ in length")
        first = self.cycle - kept  # the cycle of the oldest record kept, or this one if none is
        if self.record_from < first:
            raise ValueError(f"history: the metrics window starts at cycle {self.record_from}, "
                             f"but the records kept start at cycle {first}")
        self.metrics = Metrics()
        if self.history is not None:
            self.history.clear()
        for i in range(kept):
            following = saved["following"][i]
            record = (saved["actions"][i], {name: column[i] for name, column in columns.items()},
                      int(saved["lanes"][i]), None if following is None else float(following))
            if self.history is not None:
                self.history.append(record)
            if first + i >= self.record_from:
                self.metrics.record(*record)
