"""Training a driver: SHARSHA learning from a reward table while the skill drives the freeway.

Used by ``icarus train`` and by the experiments; the CLI adds progress,
checkpoints and rendering. The cycle is the generic agent loop
(``icarus_lang/agent.py``, through ``run.Drive``); this adds the freeway's
settings, checkpoints that continue a run bit for bit, and its models.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .. import load
from ..errors import ConfigError
from ..learning import Learner, SharshaSettings
from ..learning.diagnostics import DiagnosticsSettings, Report, continues_run
from ..learning.saved_state import MALFORMED
from ..models import Model, file_sha256
from ..rewards import RewardTable
from .features import CONDITIONS
from .params import FreewaySettings
from .run import Drive
from .world import FreewayWorld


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
                 diagnostics: DiagnosticsSettings | None = DiagnosticsSettings(), world=None):
        """``freeway`` and ``learner`` settings default to the code's; ``window`` to the whole run; ``world``
        (a world with the freeway's vocabulary, as the SUMO world) to ``FreewayWorld(freeway, seed)``."""
        freeway = freeway if freeway is not None else FreewaySettings()
        learner = learner if learner is not None else SharshaSettings()
        self.plan_file, self.reward, self.freeway, self.seed, self.cycles = str(plan_file), reward, freeway, seed, cycles
        self.world = world if world is not None else FreewayWorld(freeway, seed)
        program = load(plan_file, self.world.vocabulary)
        functions = resume.functions if resume is not None and state is None else {}
        start = resume.cycles if resume is not None and state is None else 0
        self.requested_window, measured = window, cycles - start
        self.window = measured if window is None else min(window, measured)
        self.drive = Drive(program, self.world, reward=reward, learner=learner, seed=seed, functions=functions,
                           cycle=start, record_from=cycles - self.window, history=self.window)
        self.learner = self.drive.learner
        self.drive.cycle = start
        self.plan_sha256 = file_sha256(plan_file)
        if state is not None:
            self.restore(state)
        self.diagnostics = None
        self.diagnostics_restored = False  # whether they go on from the checkpoint's, as the run never stopped
        if diagnostics is not None:  # it passes every choice on to the learner
            # The window's start counted from this run's first cycle, as the diagnostics count.
            self.diagnostics = self.drive.record_diagnostics(diagnostics, cycles - self.window - self.learner.cycle)
            if state is not None:
                self._restore_diagnostics(state)

    @property
    def cycle(self) -> int:
        """Cycles trained, those of the model resumed included."""
        return self.drive.cycle

    def step(self):
        return self.drive.step()

    def state(self) -> dict:
        """The whole state of the run between two cycles, as JSON values: what a checkpoint holds
        (``icarus_lang/checkpoint.py``) besides the identity of the run."""
        state = {"cycles": self.cycle, "planned": self.cycles, "window": self.requested_window,
                 "world": self.world.state(), "interpreter": self.drive.interpreter.state(),
                 "learner": self.learner.state(), "drive": self.drive.loop_state()}
        if self.diagnostics is not None:
            state["diagnostics"] = {"settings": dataclasses.asdict(self.diagnostics.settings),
                                    **self.diagnostics.state()}
        return state

    def restore(self, state: dict) -> None:
        """Put this freshly built run into the state of a checkpoint of a run of the same identity."""
        file = state.get("file", "checkpoint")
        for part, restore in (("world", self.world.restore), ("interpreter", self.drive.interpreter.restore),
                              ("learner", self.learner.restore), ("drive", self.drive.restore_loop)):
            try:
                restore(state[part])
            except MALFORMED as error:
                raise ConfigError(file, part, f"malformed training checkpoint: {error}") from None

    def _restore_diagnostics(self, state: dict) -> None:
        """Go on with the checkpoint's diagnostics if it has them, counted from the run's first cycle, of the
        same settings and final window; otherwise these start afresh at the resume, and the caller joins them
        to those saved beside the model (``diagnostics_report.continued``)."""
        saved = state.get("diagnostics")
        fresh = self.diagnostics
        if saved is None:  # a checkpoint of a run without diagnostics, or of an older icarus
            return
        try:
            if saved["settings"] != dataclasses.asdict(fresh.settings):
                return
            if not continues_run(saved, self.cycles - self.window):  # else the caller joins them
                return
            fresh.restore(saved, state["cycles"])
        except MALFORMED as error:
            raise ConfigError(state.get("file", "checkpoint"), "diagnostics",
                              f"malformed training checkpoint: {error}") from None
        self.diagnostics_restored = True

    def report(self) -> Report | None:
        """The diagnostics so far, or None without them."""
        return self.diagnostics.report() if self.diagnostics is not None else None

    def model(self) -> Model:
        """The model reached so far (traces folded into the weights); Divergence if not finite.

        The learner is left as it was (``Agent.trained_functions``): a run saved at
        every checkpoint trains the same values as one never saved.
        """
        return Model(self.plan_file, self.plan_sha256, self.learner.settings, self.drive.trained_functions(),
                     self.reward.to_json(), {"freeway": dataclasses.asdict(self.freeway)}, self.seed,
                     self.learner.cycle, self.drive.metrics.summary())
