"""The learner's settings: one dataclass, every field documented; a --config file's [learner] table sets them
(``icarus_lang/settings.py``)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from .values import bins_problem

EXPLORATION = ("epsilon-greedy", "softmax", "greedy")
VALUES = ("additive", "separate")
TRACES = ("accumulating", "replacing")
ALPHA_COUNTS = ("cycles", "updates")
EXPLORING_PICKS = ("uniform", "least-tried")
SHAPES = ("constant", "linear", "exponential")
TEMPERATURE_UNITS = ("value", "td-error")


@dataclass(frozen=True)
class Schedule:
    """A value that decays with training cycles, from ``start`` toward ``end``."""

    start: float  #: value at cycle 0
    end: float  #: value approached (linear: reached at ``cycles``)
    cycles: int = 32_000  #: linear: cycles to reach ``end``; exponential: cycles to cover 1 - 1/e of the way
    shape: str = "linear"  #: constant, linear or exponential

    @classmethod
    def from_number(cls, value: float) -> Schedule:
        """The schedule a settings file's plain number means (``alpha = 0.1``): that value at every cycle."""
        return cls(value, value, shape="constant")

    def at(self, cycle: int) -> float:
        if self.shape == "constant" or self.cycles <= 0:
            return self.start
        if self.shape == "linear":
            return self.end + (self.start - self.end) * max(0.0, 1.0 - cycle / self.cycles)
        return self.end + (self.start - self.end) * math.exp(-cycle / self.cycles)


@dataclass(frozen=True)
class SharshaSettings:
    """SHARSHA's settings (docs/learning.md gives the update they parameterise)."""

    # The step size decays so that each run's values settle, as stochastic approximation needs.
    # In the default experiment, against a constant 0.1: the profiles' rank agreement from low to
    # high density +0.59 -> +0.77, and a road-rage table's cutoffs 1.9x -> 6.3x the reckless
    # teenager's (one experiment of ten runs each; README, "What comes out").
    # 0.03 -> 0.003 rather than 0.1 -> 0.01, with state features: the region a joint search of the
    # settings found at design seeds; at two design sets, three fresh ones and one on SUMO it beat both
    # fixed policies in more cells and named the driver from one high-density run more often
    # (docs/learning.md, "The learner's settings searched together").
    alpha: Schedule = field(default_factory=lambda: Schedule(0.03, 0.003, cycles=32_000))  #: learning rate, divided by the squared length of each frame's features (at least 1)
    # 0.95 with state features won more seeds at design seeds 500-504 (42 of 60 against 35) but not at
    # the fresh seeds 9000-9009 (63 of 120 against 60, and single runs identified their driver less
    # often): docs/learning.md, "Why the reward did not decide the behaviour".
    # A value function in the stack every cycle counts as many updates as cycles; an option taken a
    # few hundred times keeps the schedule's start under "updates" (per-pair step sizes, as in the
    # convergence conditions of Singh et al. 2000): docs/learning.md, "Runs of one reward table".
    alpha_counts: str = "cycles"  #: what the alpha schedule counts: cycles (the run's) or updates (each value function's own observations)
    # A value function starts at 0 and its steps are a small fraction of the way to each target, so an
    # option taken a few dozen times is still near 0 at the end of a run: a sample average for its first
    # updates (step 1/n, Sutton & Barto's "unbiased constant-step-size trick") starts it at its targets' mean.
    sample_average_start: bool = False  #: each value function steps at least 1/n of the way to its target (n: its updates so far): a new option starts at its targets' mean, not 0
    gamma: float = 0.99  #: discount per cycle (0.2 s): a horizon of about 100 cycles, 20 s
    lam: float = 0.8  #: eligibility trace decay lambda
    # Values start at 0, so without centring a constant added to every reward, which changes no policy's
    # ranking in a world that never ends, decides how far every value starts from its return: the airport
    # driver's +4 per cycle took its lane changes from 144 to 1 (benchmarks/reward_shift.py). Centred, the
    # learner is exactly invariant to it. Only where no episode ends: there a constant reward per step
    # (CartPole's +1) is part of the task, and subtracting it would change the task (docs/learning.md).
    reward_centering: float = 0.001  #: step size of the running mean reward subtracted from every reward before learning (Naik et al. 2024), in a world that never ends an episode; 0: off
    # Values start at 0: with rewards centred that is neutral for every option. Lowering every centred
    # reward by a constant leaves the policies' ranking alone but makes 0 a hopeful start, so an option is
    # tried until its own updates bring it down to its worth (optimistic initial values, Sutton & Barto
    # 2018, 2.6); in units of the reward's running standard deviation it means the same for every driver.
    optimism: float = 0.0  #: with reward_centering: the centred reward is also lowered by this many running standard deviations of the reward, so that a new option's 0 is hopeful; 0: off
    traces: str = "accumulating"  #: accumulating (e <- gl e + x) or replacing (e <- x)
    exploration: str = "epsilon-greedy"  #: epsilon-greedy, softmax or greedy
    # Exploration ends at cycle 12,000, before the paper's measured window (the last 20,000 of
    # 32,000): with epsilon still 0.01-0.1 there, random picks (half of them lane changes) made
    # as many lane changes as the drivers' preferences did, and hid the differences between them.
    epsilon: Schedule = field(default_factory=lambda: Schedule(0.2, 0.0, cycles=12_000))  #: epsilon-greedy: chance of a random option
    # Uniform picks leave options that apply rarely (the lane changes) with a few dozen updates, and their
    # values far from their returns; least-tried ("balanced wandering", Kearns & Singh 2002) spends the
    # exploring picks on them (docs/learning.md, "Balanced exploration").
    exploring_pick: str = "uniform"  #: epsilon-greedy's exploring pick: uniform, or least-tried (the option taken fewest times, ties uniform)
    # SPIBB (Laroche, Trichelair & Tachet des Combes 2019): where the data are too few to trust, keep the
    # baseline's choice. The skill's baseline is its first applicable option; one horizon, 1 / (1 - gamma)
    # updates, is the natural unit (docs/learning.md, "Trusting only what was tried").
    trust_updates: int = 0  #: the greedy choice prefers an option over the first applicable one only once its value has this many updates; 0: off
    temperature: Schedule = field(default_factory=lambda: Schedule(1.0, 0.05))  #: softmax: temperature, in units of value (or of the TD error's scale)
    # Values are about 1 / (1 - gamma) times the reward per cycle, and drivers' rewards differ in scale by
    # as much, so one temperature in units of value is near greedy for one driver and near uniform for
    # another. In units of the running root mean square TD error it is a multiple of the noise the
    # updates leave in the values, for every driver (docs/learning.md, "A soft policy").
    temperature_unit: str = "value"  #: softmax's temperature in units of value, or of td-error: the running root mean square TD error
    # Additive values let a rarely taken option start from its callers' estimate instead of zero;
    # measured at five design seeds they did not beat separate ones (docs/learning.md).
    values: str = "separate"  #: separate: each frame its own estimate (the paper's reading); additive: its callers' terms plus its own
    # With them a lane change's value can see that the lane it led to is emptier. With alpha 0.1 they
    # helped the crowd lover and hater and hurt the airport driver and the goldfish at fresh seeds; with
    # the smaller step size they help (docs/learning.md, "The learner's settings searched together").
    state_features: bool = True  #: every value function also sees the current values of the reward table's conditions (the world's features declared as conditions)
    normalize: bool = True  #: normalise features by running mean and standard deviation
    # Linear in a normalised feature, a value can only rise or only fall with it: a gap best neither
    # short nor long, or a closing speed that matters only past some point, cannot be valued. One-hot
    # bins of standard deviations (tile coding with one tiling: Sutton & Barto 2018, 9.5.4) can. Measured,
    # they ended most of the goldfish's chatter and did not make the trained policy win more seeds, at
    # design seeds or fresh ones (docs/learning.md, "Binned features").
    feature_bins: tuple[float, ...] = ()  #: with normalize: each normalised feature is coded one-hot into the bins between these edges (standard deviations, increasing), e.g. [-2, -1, 0, 1, 2]; empty: linear
    clip: float = 5.0  #: normalised features are clipped to [-clip, clip]
    learn: bool = True  #: update values and normalisation statistics (False: evaluate a trained model)

    def check(self) -> str | None:
        """What is wrong with these settings, or None."""
        if self.exploration not in EXPLORATION:
            return f"exploration must be one of {', '.join(EXPLORATION)}"
        if self.values not in VALUES:
            return f"values must be one of {', '.join(VALUES)}"
        if self.exploring_pick not in EXPLORING_PICKS:
            return f"exploring_pick must be one of {', '.join(EXPLORING_PICKS)}"
        if self.exploring_pick == "least-tried" and not self.normalize:
            return "exploring_pick = least-tried counts the options' observations, which need normalize on"
        if self.alpha_counts not in ALPHA_COUNTS:
            return f"alpha_counts must be one of {', '.join(ALPHA_COUNTS)}"
        if self.alpha_counts == "updates" and (not self.normalize or self.values == "additive"):
            return "alpha_counts = updates counts the value functions' observations: it needs normalize on and separate values"
        if self.sample_average_start and (not self.normalize or self.values == "additive"):
            return "sample_average_start counts the value functions' observations: it needs normalize on and separate values"
        if self.temperature_unit not in TEMPERATURE_UNITS:
            return f"temperature_unit must be one of {', '.join(TEMPERATURE_UNITS)}"
        if self.traces not in TRACES:
            return f"traces must be one of {', '.join(TRACES)}"
        for name in ("alpha", "epsilon", "temperature"):
            schedule = getattr(self, name)
            if schedule.shape not in SHAPES:
                return f"{name}.shape must be one of {', '.join(SHAPES)}"
            for end in ("start", "end"):
                if getattr(schedule, end) < 0:
                    return f"{name}.{end} must not be negative"
            if schedule.cycles < 0:
                return f"{name}.cycles must not be negative (0: constant)"
        for name in ("gamma", "lam"):
            if not 0 <= getattr(self, name) <= 1:
                return f"{name} must lie in [0, 1]"
        for end in ("start", "end"):
            if getattr(self.epsilon, end) > 1:
                return f"epsilon.{end} must lie in [0, 1]"
        if not 0 <= self.reward_centering <= 1:
            return "reward_centering must lie in [0, 1]"
        if not self.optimism >= 0:
            return "optimism must not be negative"
        if self.optimism and not self.reward_centering:
            return "optimism lowers the centred reward: it needs reward_centering"
        if isinstance(self.trust_updates, bool) or not isinstance(self.trust_updates, int) or self.trust_updates < 0:
            return "trust_updates must be a non-negative whole number"
        if self.trust_updates and not self.normalize:
            return "trust_updates counts the options' observations, which need normalize on"
        if self.clip <= 0:
            return "clip must be positive"
        if self.feature_bins:
            if not self.normalize:
                return "feature_bins code normalised features: they need normalize on"
            problem = bins_problem(self.feature_bins)
            if problem:
                return f"feature_bins: {problem}"
        return None

    def frozen(self) -> SharshaSettings:
        """These settings for evaluating trained values: nothing learned (values and statistics left alone),
        the greedy choice at every choice point."""
        return dataclasses.replace(self, learn=False, exploration="greedy")
