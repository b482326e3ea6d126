"""The fast learner (lazy traces, folded weights) equals the plain eager reference on the multi-level driving skill."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from icarus_lang.freeway.features import FEATURES
from icarus_lang.freeway.params import FreewaySettings
from icarus_lang.freeway.train import Training
from icarus_lang.learning import SharshaSettings
from icarus_lang.learning.reference import EagerSharsha
from icarus_lang.rewards import load_reward


def shadowed(driver: str, density: str, settings: SharshaSettings, cycles: int, reference_lam: float | None = None):
    """Train with the fast learner while the reference is fed the same encodings each update."""
    reward = load_reward(f"rewards/{driver}.toml", FEATURES)
    training = Training("plans/drive.icarus", reward=reward, freeway=FreewaySettings().with_density(density),
                        learner=settings, seed=3, cycles=cycles)
    learner = training.learner
    lam = settings.lam if reference_lam is None else reference_lam
    reference = EagerSharsha(settings.gamma, lam, settings.traces == "replacing", settings.values == "additive",
                             settings.reward_centering)
    fast_update = learner.update
    depths = []

    def chain(encoding):
        out = []
        while encoding is not None:
            learner.features(encoding)  # the normalised features the fast update is about to use
            out.append((encoding.vf.key, list(encoding.x)))
            encoding = encoding.parent
        return out[::-1]

    def update(previous, reward, next_primitive):
        assert chain(previous[-1]) == [(e.vf.key, e.x) for e in previous]  # a stack is its primitive's chain
        reference.update(chain(previous[-1]), reward, chain(next_primitive), learner.settings.alpha.at(learner.cycle))
        depths.append(len(previous))
        fast_update(previous, reward, next_primitive)

    learner.update = update
    for _ in range(cycles):
        training.step()
    learner.finite()  # fold every trace into the weights
    return learner.functions, reference, depths


@pytest.mark.parametrize("driver, density, traces, values", [("crowd-hater", "high", "accumulating", "additive"),
                                                             ("safe", "low", "accumulating", "separate"),
                                                             ("airport", "high", "replacing", "additive"),
                                                             ("goldfish", "high", "replacing", "separate")])
def test_fast_learner_equals_eager_reference_on_the_driving_skill(driver, density, traces, values):
    equal_to_the_reference(driver, density, dataclasses.replace(SharshaSettings(), traces=traces, values=values))


def test_fast_learner_equals_eager_reference_with_binned_features():
    equal_to_the_reference("reckless", "high", dataclasses.replace(SharshaSettings(), feature_bins=(-1.0, 0.0, 1.0)))


def equal_to_the_reference(driver: str, density: str, settings: SharshaSettings):
    functions, reference, depths = shadowed(driver, density, settings, 2_000)
    assert max(depths) >= 4  # stacks of four frames and more: Drive > plan > option > action
    assert set(reference.w) <= set(functions) and len(reference.w) >= 8
    for key, w in reference.w.items():
        fast = np.array(functions[key].weights)
        assert np.allclose(fast, w, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(w).max())), key
    assert any(len(w) > 1 and np.abs(w[1:]).max() > 0.1 for w in reference.w.values())  # features learned, not just biases


def test_the_comparison_notices_a_reference_with_another_trace_decay():
    functions, reference, _ = shadowed("crowd-hater", "high", SharshaSettings(), 1_500, reference_lam=0.5)
    differs = [key for key, w in reference.w.items() if not np.allclose(functions[key].weights, w, rtol=1e-6)]
    assert len(differs) >= 3
