"""benchmarks/training.py: the choices a run meets per cycle, which the rates are read beside."""

from __future__ import annotations

from conftest import benchmark

from icarus_lang.freeway.features import FEATURES
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.train import Training
from icarus_lang.learning import Learner
from icarus_lang.rewards import load_reward


def test_choices_per_cycle_counts_every_choice_the_learner_was_asked_to_make(monkeypatch):
    training_benchmark = benchmark("training")
    asked = []
    choose = Learner.choose
    monkeypatch.setattr(Learner, "choose", lambda self, *args: asked.append(1) or choose(self, *args))
    table = load_reward("rewards/airport.toml", FEATURES)
    run = Training("plans/drive.icarus", reward=table, freeway=FreewaySettings().with_density("high"), seed=2,
                   cycles=600)
    for _ in range(600):
        run.step()
    assert asked  # the high-density airport driver meets choices
    assert training_benchmark.choices_per_cycle(run) == len(asked) / 600
