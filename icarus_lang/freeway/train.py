"""Training a driver: SHARSHA learning from a reward table while the skill drives the freeway.

Used by ``icarus train`` and by the experiments; the CLI adds progress,
checkpoints and rendering.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..check import CheckedProgram
from ..learning import Divergence, Learner, Sharsha
from ..learning.diagnostics import Diagnostics, DiagnosticsSettings, Report
from ..models import Model, plan_hash
from ..rewards import RewardTable
from .params import Freeway
from .run import Drive
from .world import FreewayWorld

EXPLORATION_SEED = 7919  # the learner's random stream is seeded apart from the world's


class Training:
    """One training run: ``cycles`` cycles, metrics over the last ``window`` of them.

    ``diagnostics`` (None: none) records what the learner met and chose, and its learning curve.
    """

    def __init__(self, plan_file: str | Path, program: CheckedProgram | None, reward: RewardTable,
                 freeway: Freeway, learner: Sharsha, seed: int, cycles: int, window: int | None = None,
                 resume: Model | None = None, diagnostics: DiagnosticsSettings | None = DiagnosticsSettings()):
        self.plan_file, self.reward, self.freeway, self.seed, self.cycles = str(plan_file), reward, freeway, seed, cycles
        self.world = FreewayWorld(freeway, seed)
        if program is None:
            from .. import load

            program = load(plan_file, self.world.vocabulary)
        functions = resume.functions if resume is not None else {}
        start = resume.cycles if resume is not None else 0
        self.learner = Learner(learner, seed=seed + EXPLORATION_SEED, functions=functions, cycle=start)
        window = cycles if window is None else min(window, cycles)
        self.drive = Drive(program, self.world, learner=self.learner, reward=reward, record_from=cycles - window)
        self.plan_sha256 = plan_hash(plan_file)
        self.diagnostics = None
        if diagnostics is not None:
            interpreter = self.drive.interpreter
            self.diagnostics = Diagnostics(self.learner, interpreter.choice_points.values(), cycles - window,
                                           diagnostics)
            interpreter.chooser = self.diagnostics  # it passes every choice on to the learner

    @property
    def cycle(self) -> int:
        return self.drive.cycle

    def step(self):
        step = self.drive.step()
        if self.diagnostics is not None:
            self.diagnostics.end_cycle(self.drive.reward)
        return step

    def report(self) -> Report | None:
        """The diagnostics so far, or None without them."""
        return self.diagnostics.report() if self.diagnostics is not None else None

    def model(self) -> Model:
        """The model reached so far (traces folded into the weights); Divergence if not finite."""
        if not self.learner.finite():
            raise Divergence(f"cycle {self.learner.cycle}: a value estimate is not a finite number")
        return Model(self.plan_file, self.plan_sha256, self.learner.settings, self.learner.functions,
                     self.reward.to_json(), {"freeway": dataclasses.asdict(self.freeway)}, self.seed,
                     self.learner.cycle, self.drive.metrics.summary())
