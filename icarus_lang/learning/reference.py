"""SHARSHA's update written plainly, with eager traces: the meaning ``Learner.update`` must keep.

Every trace decays every cycle and every weight is written at once, over
numpy arrays, in the order of docs/learning.md's equations. It is slow
(work for every value function alive, every cycle) and exists to be read
and to test the fast learner against: ``tests/test_reference_learner.py``
drives the freeway with the fast learner and checks that this one, fed the
same encodings, reaches the same weights for every value function of the
multi-level driving skill.
"""

from __future__ import annotations

import numpy as np


class EagerSharsha:
    """Weights w and traces z per value function key, updated eagerly."""

    def __init__(self, gamma: float, lam: float, replacing: bool = False, additive: bool = True,
                 centering: float = 0.0):
        self.gamma, self.lam, self.replacing, self.additive = gamma, lam, replacing, additive
        self.centering = centering
        self.rewards: list[float] = []  # every reward so far, for the centred mean's closed form
        self.w: dict[str, np.ndarray] = {}
        self.z: dict[str, np.ndarray] = {}

    def centred(self, reward: float) -> float:
        """The reward minus the recency-weighted mean of the rewards so far, this one included: weights
        beta (1 - beta)^age, normalised (what the fast learner's unbiased running mean comes to)."""
        self.rewards.append(reward)
        beta = self.centering
        ages = np.arange(len(self.rewards) - 1, -1, -1)
        weights = beta * (1.0 - beta) ** ages
        return reward - float(weights @ np.array(self.rewards) / weights.sum())

    def value(self, key: str, x) -> float:
        return float(self.w.setdefault(key, np.zeros(len(x))) @ np.asarray(x))

    def estimate(self, stack: list[tuple[str, list[float]]]) -> float:
        """The value of a stack's last frame: its own term, plus its callers' when values are additive."""
        if self.additive:
            return sum(self.value(key, x) for key, x in stack)
        return self.value(*stack[-1])

    def update(self, previous: list[tuple[str, list[float]]], reward: float, following: list[tuple[str, list[float]]],
               alpha: float) -> None:
        """previous, following: two cycles' stacks as (key, normalised features), top plan first."""
        if self.centering:
            reward = self.centred(reward)
        target = reward + self.gamma * self.estimate(following)
        if self.additive:  # one estimate, moved by one normalised step over all the frames' features
            own = [self.estimate(previous)] * len(previous)
            norm = sum(float(np.dot(x, x)) for _, x in previous)
            rates = [alpha / max(1.0, norm)] * len(previous)
        else:  # each frame its own estimate and step
            own = [self.value(key, x) for key, x in previous]
            rates = [alpha / max(1.0, float(np.dot(x, x))) for _, x in previous]
        delta_p = target - own[-1]  # the primitive action's error: what past frames' traces earn
        if self.replacing:
            for key, _ in previous:
                self.z.pop(key, None)
        for key in self.z:
            self.z[key] *= self.gamma * self.lam
            self.w[key] += delta_p * self.z[key]
        for (key, x), estimate, rate in zip(previous, own, rates):
            x = np.asarray(x)
            self.w[key] += rate * (target - estimate) * x  # each frame toward the target, its own error
            self.z[key] = self.z.get(key, 0.0) + rate * x
