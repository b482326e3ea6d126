"""One trained run against fixed policies on its own world, seed and window: did training beat never learning?

``icarus train --against first,random`` asks this of a single run; ``icarus
experiment`` asks it over seeds (``experiments/policies.py``, whose choosers
these are). A fixed policy drives a world built as the trained run's was
(same factory, same seed) for as many cycles, and earns the trained run's
reward table over the same last cycles. One seed is one sample: a trained
policy may lose to a fixed one on a seed and beat it on most others.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

from .agent import Agent, Tally
from .check import CheckedProgram
from .errors import ConfigError
from .experiments.policies import check_policy, chooser, unreachable_preference
from .heap import settled
from .rewards import RewardTable
from .world import World

PROGRESS_EVERY = 500  # cycles between two calls of ``progress``


@dataclass(frozen=True)
class Against:
    """The trained run's reward per cycle over the window, and each fixed policy's on the same world and seed;
    in a world whose episodes end, their mean return per episode too (None where none ended in the window)."""

    trained: float  #: the trained run's mean reward per cycle over the window
    fixed: dict[str, float]  #: fixed policy name -> its mean reward per cycle over the same window
    window: int  #: cycles the means are over (the last of the run)
    seed: int  #: the world's seed (and the random policy's)
    trained_return: float | None = None  #: the trained run's mean return per episode begun and ended in the window
    fixed_returns: dict[str, float | None] = field(default_factory=dict)  #: fixed policy name -> the same

    def losses(self) -> list[str]:
        """The fixed policies that earned more than the trained one."""
        return [name for name, reward in self.fixed.items() if reward > self.trained]

    def ties(self) -> list[str]:
        """The fixed policies that earned exactly as much: a tie is not a win."""
        return [name for name, reward in self.fixed.items() if reward == self.trained]

    @property
    def episodic(self) -> bool:
        """Whether episodes ended in the window, so that the returns per episode can be compared."""
        return self.trained_return is not None or any(r is not None for r in self.fixed_returns.values())

    def per_cycle(self) -> dict[str, str]:
        """Each fixed policy: ``more``, ``less`` or ``tie``, the trained run's reward per cycle against it."""
        return {name: _verdict(self.trained, r) for name, r in self.fixed.items()}

    def per_episode(self) -> dict[str, str]:
        """The same over the returns per episode (a policy or run that ended no episode in the window left out)."""
        if self.trained_return is None:
            return {}
        return {name: _verdict(self.trained_return, r) for name, r in self.fixed_returns.items() if r is not None}


def _verdict(mine: float, theirs: float) -> str:
    return "tie" if mine == theirs else "more" if mine > theirs else "less"


def policies_option(text: str, programs: list[CheckedProgram] | None, option: str = "--against") -> tuple[str, ...]:
    """The fixed policies a comma-separated ``text`` names, each once (first, random, prefer-K), checked
    against the skills' choice points (``programs``; None: only the names); a ConfigError naming ``option``
    otherwise."""
    names = [name.strip() for name in text.split(",")]
    if not all(names):
        raise ConfigError(option, "", f"expected fixed policies separated by commas (first, random, prefer-K), not {text!r}")
    names = [check_policy(name, option, "") for name in names]
    unreachable = unreachable_preference(names, programs) if programs is not None else None
    if unreachable:
        raise ConfigError(option, "", unreachable)
    return tuple(dict.fromkeys(names))


def fixed_reward(program: CheckedProgram, world: World, policy: str, seed: int, reward: RewardTable, cycles: int,
                 window: int, progress: Callable[[int], None] | None = None) -> float:
    """Mean reward per cycle over the last ``window`` of ``cycles`` cycles of ``policy`` driving ``world``
    (built as the trained run's was, with ``seed``), by the trained run's ``reward`` table."""
    return fixed_earnings(program, world, policy, seed, reward, cycles, window, progress)[0]


def fixed_earnings(program: CheckedProgram, world: World, policy: str, seed: int, reward: RewardTable, cycles: int,
                   window: int, progress: Callable[[int], None] | None = None) -> tuple[float, float | None]:
    """:func:`fixed_reward`, and the mean return per episode begun and ended in the window, counted by an
    ``agent.Tally`` as the trained run's are (None if none was)."""
    if not 0 < window <= cycles:
        raise ValueError(f"window {window} must lie in 1..{cycles} cycles")
    agent = Agent(program, world, chooser=chooser(policy, seed))  # no reward: it would make the agent learn
    first, tally = cycles - window, Tally(world.reward_features)
    with settled():
        for cycle in range(cycles):
            step = agent.step()
            if cycle >= first:
                tally.record(replace(step, reward=reward.reward(step.features)))
            if progress is not None and cycle % PROGRESS_EVERY == PROGRESS_EVERY - 1:
                progress(cycle + 1)
    summary = tally.summary()
    return summary["reward"], summary["return"]
