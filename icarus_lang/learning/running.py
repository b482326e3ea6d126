"""A recency-weighted running mean and variance, for reward centring and the TD error's scale."""

from __future__ import annotations


class RunningMoments:
    """Mean and variance of a stream, each new value weighing ``step`` against the past's ``1 - step``.

    The unbiased constant-step-size trick (Sutton & Barto 2018, exercise 2.7): steps step / weight,
    weight <- weight + step (1 - weight), so the first value sets the mean and nothing is biased
    toward the starting 0. The variance follows the same weights (Finch 2009, "Incremental
    calculation of weighted mean and variance").
    """

    __slots__ = ("step", "mean", "variance", "weight")

    def __init__(self, step: float):
        self.step, self.mean, self.variance, self.weight = step, 0.0, 0.0, 0.0

    def add(self, value: float) -> None:
        self.weight += self.step * (1.0 - self.weight)
        rate = self.step / self.weight
        deviation = value - self.mean  # from the mean before this value: the variance's own step
        self.mean += rate * deviation
        self.variance += rate * ((1.0 - rate) * deviation * deviation - self.variance)

    def state(self) -> list[float]:
        return [self.mean, self.weight, self.variance]

    def restore(self, saved) -> None:
        """Take :meth:`state`'s list (an older checkpoint's [mean, weight] has no variance: 0)."""
        values = [float(v) for v in saved]
        self.mean, self.weight = values[:2]
        self.variance = values[2] if len(values) > 2 else 0.0
