"""Training a driver: SHARSHA learning from a reward table while the skill drives the freeway.

Used by ``icarus train`` and by the experiments; the CLI adds progress,
checkpoints and rendering.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .. import load
from ..errors import ConfigError
from ..learning import Divergence, Learner, SharshaSettings
from ..learning.diagnostics import Diagnostics, DiagnosticsSettings, Report
from ..learning.values import ValueFunction
from ..models import Model, file_sha256
from ..rewards import RewardTable
from .features import CONDITIONS
from .params import FreewaySettings
from .run import Drive
from .world import FreewayWorld

EXPLORATION_SEED = 7919  # the learner's random stream is seeded apart from the world's


def reward_state(world: FreewayWorld, weights: dict[str, float], settings: SharshaSettings) -> dict:
    """The state features a learner values frames by: the current values of the reward's own conditions."""
    if not settings.state_features:
        return {}
    names = tuple(name for name in weights if name in CONDITIONS)
    return {"state": names, "read_state": lambda: [world.features[name] for name in names]}


def evaluation_learner(model: Model, world: FreewayWorld, seed: int = 0) -> Learner:
    """A trained model's greedy policy, learning off: what ``icarus run --model`` drives with."""
    frozen = model.learner.frozen()
    return Learner(frozen, seed=seed, functions=model.functions, cycle=model.cycles,
                   **reward_state(world, model.reward["weights"], frozen))


class Training:
    """One training run to ``cycles`` cycles in all; metrics over the last ``window`` of them.

    ``state``, a checkpoint of this run (``icarus_lang/checkpoint.py``),
    continues it exactly: to the same end it gives the run never
    interrupted, bit for bit. Without one, ``resume`` continues a saved
    model's values (and its cycle count, which drives the schedules) in a
    new run of the world, whose metrics cover only the cycles it trains.

    ``diagnostics`` (None: none) records what the learner met and chose, and its learning curve.
    """

    def __init__(self, plan_file: str | Path, *, reward: RewardTable, cycles: int, seed: int = 0,
                 freeway: FreewaySettings | None = None, learner: SharshaSettings | None = None,
                 window: int | None = None, resume: Model | None = None, state: dict | None = None,
                 diagnostics: DiagnosticsSettings | None = DiagnosticsSettings()):
        """``freeway`` and ``learner`` settings default to the code's; ``window`` to the whole run."""
        freeway = freeway if freeway is not None else FreewaySettings()
        learner = learner if learner is not None else SharshaSettings()
        self.plan_file, self.reward, self.freeway, self.seed, self.cycles = str(plan_file), reward, freeway, seed, cycles
        self.world = FreewayWorld(freeway, seed)
        program = load(plan_file, self.world.vocabulary)
        functions = resume.functions if resume is not None and state is None else {}
        start = resume.cycles if resume is not None and state is None else 0
        self.learner = Learner(learner, seed=seed + EXPLORATION_SEED, functions=functions, cycle=start,
                               **reward_state(self.world, reward.weights, learner))
        self.requested_window, measured = window, cycles - start
        self.window = measured if window is None else min(window, measured)
        self.drive = Drive(program, self.world, learner=self.learner, reward=reward, record_from=cycles - self.window,
                           history=self.window)
        self.drive.cycle = start
        self.plan_sha256 = file_sha256(plan_file)
        if state is not None:
            self.restore(state)
        self.diagnostics = None
        if diagnostics is not None:
            interpreter = self.drive.interpreter
            self.diagnostics = Diagnostics(self.learner, interpreter.choice_points.values(), cycles - self.window,
                                           diagnostics)
            interpreter.chooser = self.diagnostics  # it passes every choice on to the learner

    @property
    def cycle(self) -> int:
        """Cycles trained, those of the model resumed included."""
        return self.drive.cycle

    def step(self):
        step = self.drive.step()
        if self.diagnostics is not None:
            self.diagnostics.end_cycle(self.drive.reward)
        return step

    def state(self) -> dict:
        """The whole state of the run between two cycles, as JSON values: what a checkpoint holds
        (``icarus_lang/checkpoint.py``) besides the identity of the run."""
        return {"cycles": self.cycle, "planned": self.cycles, "window": self.requested_window,
                "world": self.world.state(), "interpreter": self.drive.interpreter.state(),
                "learner": self.learner.state(), "drive": self.drive.state()}

    def restore(self, state: dict) -> None:
        """Put this freshly built run into the state of a checkpoint of a run of the same identity."""
        file = state.get("file", "checkpoint")
        for part, holder in (("world", self.world), ("interpreter", self.drive.interpreter),
                             ("learner", self.learner), ("drive", self.drive)):
            try:
                holder.restore(state[part])
            except (KeyError, TypeError, ValueError, IndexError, AttributeError) as error:
                raise ConfigError(file, part, f"malformed training checkpoint: {error}") from None

    def report(self) -> Report | None:
        """The diagnostics so far, or None without them."""
        return self.diagnostics.report() if self.diagnostics is not None else None

    def model(self) -> Model:
        """The model reached so far (traces folded into the weights); Divergence if not finite.

        Folding and saving change the learner's arithmetic from then on (rescaled
        traces, statistics merged early), so the learner is put back as it was:
        a run saved at every checkpoint trains the same values as one never saved.
        """
        learner = self.learner
        before = learner.state()
        try:
            if not learner.finite():
                raise Divergence(f"cycle {learner.cycle}: a value estimate is not a finite number")
            functions = {key: ValueFunction.from_json(key, vf.to_json()) for key, vf in learner.functions.items()}
        finally:
            learner.restore(before)
        return Model(self.plan_file, self.plan_sha256, learner.settings, functions, self.reward.to_json(),
                     {"freeway": dataclasses.asdict(self.freeway)}, self.seed, learner.cycle,
                     self.drive.metrics.summary())
