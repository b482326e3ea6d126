"""The freeway's behaviour metrics (docs/freeway.md) for the SUMO world, beside every world's tally."""

from __future__ import annotations

from ..agent import Step, Tally
from ..freeway.features import METRICS, Metrics


class SumoTally(Tally):
    """The generic tally (each action's share, each feature's mean, reward) and the freeway's metrics:
    lane changes, speed changes, following distance, lanes, collisions, ... over the cycles recorded."""

    def __init__(self, world):
        super().__init__(world.reward_features)
        self.world, self.metrics = world, Metrics()

    def record(self, step: Step) -> None:
        super().record(step)
        world, action = self.world, step.decision.action
        self.metrics.record(None if action is None else action.name, step.features, world.sense_lane() - 1,
                            world.sensor_functions["distance-ahead"]())

    def summary(self) -> dict[str, float | int | None]:
        return {**self.metrics.summary(), **super().summary()}

    def definitions(self) -> dict[str, str]:
        return {**METRICS, **super().definitions()}
