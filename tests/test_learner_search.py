"""benchmarks/learner_search.py: its trial 0 is the default learner, and every proposal is a valid [learner] table."""

from __future__ import annotations

import sys
from pathlib import Path

import optuna

from icarus_lang.learning import SharshaSettings
from icarus_lang.settings import load_settings

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from learner_search import DEFAULT_TRIAL, sampled_config  # noqa: E402


def test_the_first_trial_is_the_default_learner(tmp_path):
    config = tmp_path / "default.toml"
    config.write_text(sampled_config(optuna.trial.FixedTrial(DEFAULT_TRIAL)))
    assert load_settings(config, ("learner",)).learner == SharshaSettings()


def test_every_proposal_is_a_learner_table_that_loads(tmp_path):
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    loaded = set()
    for n in range(30):
        config = tmp_path / f"trial-{n}.toml"
        config.write_text(sampled_config(study.ask()))
        learner = load_settings(config, ("learner",)).learner  # a ConfigError fails the test
        loaded.add((learner.gamma, learner.feature_bins, learner.state_features))
    assert len(loaded) > 10  # the proposals vary
