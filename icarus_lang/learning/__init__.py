"""SHARSHA: hierarchical SARSA over Icarus calling stacks (docs/learning.md)."""

from .settings import Schedule, SharshaSettings
from .sharsha import Divergence, Learner

__all__ = ["Divergence", "Learner", "Schedule", "SharshaSettings"]
