"""SHARSHA: SARSA's inner loop over stacks of state-action pairs (paper 2.3, Figure 2).

After the reward r for the previous cycle and the choice of the next
cycle's stack, every frame f of the previous stack moves toward
r + gamma Q(next primitive action):

    delta_f = r + gamma Q(a') - Q_f(x_f)            own error of each frame
    alpha_f = alpha / max(1, |x_f|^2)                 normalised step (docs/learning.md: why)
    e      <- gamma lambda e                          all traces decay
    w_k    += delta_p e_k       for every k          past frames, the primitive's error
    w_f    += alpha_f delta_f x_f   for f in stack   each frame, its own error
    e_f    <- e_f + alpha_f x_f  (accumulating) or alpha_f x_f (replacing)

When the world ends an episode (``end_episode``) nothing follows to bootstrap from: the target is
r alone, then every trace is cut, so that no update crosses into the next episode.

For a one-level plan (the top plan choosing primitive actions) the action
values follow exactly SARSA(lambda) with linear function approximation.
docs/learning.md derives it; ``Learner.update`` is the code, and
``reference.py`` the same update written plainly with eager traces.

With ``values = "additive"`` a frame's estimate is its own term plus its
callers': every frame of a stack moves by the primitive's one error and one
step normalised over all the stack's features, i.e. linear Sarsa(lambda)
over the frames' features side by side.

Traces decay lazily: a trace is stored divided by the global decay factor,
and the primitive errors are summed into one accumulator, so a cycle costs
work only for the frames it touches, not for every trace alive.
"""

from __future__ import annotations

import math
import random
from operator import mul

from ..errors import IcarusError
from ..runtime import Action, Frame
from ..sequential import total
from .running import RunningMoments
from .saved_state import checked_random_state, maybe_number, random_state
from .settings import SharshaSettings
from .values import Encoder, Encoding, ValueFunction, bin_edges

# Raised whenever this code changes what a run learns with the same settings and seed, so that an
# experiment does not reuse runs saved before (experiments/runner.py; settings are fingerprinted anyway).
# 2: the bootstrap at an episode's time limit is no longer counted as a cycle (schedules, cycles trained).
BEHAVIOUR = 2

# Fold the decay factor into the traces, and restart the accumulator, once the factor is this
# small: the accumulator must stay of the size of its increments, or (A - A_last) loses them
# to rounding (at 1e-20 it loses everything). Every ~15 cycles at gamma lambda = 0.63.
_RESCALE = 1e-3


# temperature_unit = td-error: the step of the TD error's running mean square, about its last 500 updates
# (five horizons of 1 / (1 - gamma) at the default gamma).
_TD_SCALE_STEP = 0.002


class Divergence(IcarusError):
    """A value estimate became NaN or infinite: training stops; the last good model is kept."""


class Learner:
    """The SHARSHA chooser and learner. Plug it into an Interpreter as its chooser.

    Per cycle: the interpreter calls :meth:`choose` / :meth:`rank` at choice
    points; the training loop calls :meth:`observe` with the cycle's stack
    and the reward that followed the previous one.
    """

    def __init__(self, settings: SharshaSettings | None = None, seed: int = 0,
                 functions: dict[str, ValueFunction] | None = None, cycle: int = 0,
                 state: tuple[str, ...] = (), read_state=None, continuing: bool = True):
        """``state``: names of world quantities every value function also sees; ``read_state()`` their values now.
        ``continuing``: the world never ends an episode, so rewards are centred (``reward_centering``)."""
        self.settings = settings or SharshaSettings()
        self.continuing = continuing
        self.functions: dict[str, ValueFunction] = functions if functions is not None else {}
        self.encoder = Encoder(self.functions, state, read_state, self.settings.feature_bins)
        self._additive = self.settings.values == "additive"
        self._balanced = self.settings.exploring_pick == "least-tried"
        self.random = random.Random(seed)
        self.cycle = cycle  # cycles trained: drives the schedules
        self._scale = 1.0  # product of gamma lambda since the traces were last rescaled
        self._accumulator = 0.0  # sum of delta_p * scale over cycles: traces fold in differences of it
        self._previous: list[Encoding] | None = None
        self.last_values: dict[int, list[tuple]] = {}  # id(choosing frame) -> [(candidate, value)], this cycle
        self.shown_values: dict[int, list[tuple]] = {}  # the same for the cycle last observed, for display
        self.td_error: float | None = None  # delta_p of the last update, for diagnostics to read
        self.rewards = RunningMoments(self.settings.reward_centering)  # centring's mean, optimism's variance
        self.td_squares = RunningMoments(_TD_SCALE_STEP)  # temperature_unit = td-error: the mean square TD error

    # -- values ----------------------------------------------------------------

    def _fold(self, vf: ValueFunction) -> None:
        """Bring vf's weights up to date with the primitive errors its trace has earned."""
        if vf.trace is not None:
            d = self._accumulator - vf.mark
            if d:
                vf.weights = [w + d * e for w, e in zip(vf.weights, vf.trace)]
        vf.mark = self._accumulator

    def features(self, encoding: Encoding) -> list[float]:
        """The features a frame is valued by: its raw ones normalised, computed once per encoding."""
        if encoding.x is None:
            s = self.settings
            encoding.x = encoding.vf.normalise(encoding.raw, s.clip) if s.normalize else encoding.raw
        return encoding.x

    def _terms(self, encodings) -> list[float]:
        """Each encoding's own value function at its features."""
        learn, accumulator = self.settings.learn, self._accumulator
        values = []
        for encoding in encodings:
            vf = encoding.vf
            x = encoding.x
            if x is None:
                x = self.features(encoding)
            value = total(map(mul, vf.weights, x))
            # The weights as folded, w + d e, valued without writing them: this is the learner's hottest
            # loop, and the update writes them anyway. A learner that does not learn never folds: the
            # traces and marks belong to the learner that made them.
            trace = vf.trace
            if trace is not None and learn:
                d = accumulator - vf.mark
                if d:
                    value += d * total(map(mul, trace, x))
            values.append(value)
        return values

    def _chain(self, encoding: Encoding) -> list[Encoding]:
        """The encoding and its callers', innermost first."""
        chain = [encoding]
        while (encoding := encoding.parent) is not None:
            chain.append(encoding)
        return chain

    def value(self, encoding: Encoding) -> float:
        """The estimate for a frame: its own term, plus its callers' terms when values are additive."""
        if not self._additive:
            return self._terms((encoding,))[0]
        return total(self._terms(self._chain(encoding)))

    def value_of(self, frame) -> float:
        """The current estimate for a frame or action (of this cycle)."""
        return self.value(self.encoder.encode(frame))

    # -- the chooser interface ---------------------------------------------------

    def _explore(self) -> tuple[str, float]:
        s = self.settings
        if s.exploration == "epsilon-greedy":
            return s.exploration, s.epsilon.at(self.cycle)
        if s.exploration == "softmax":
            temperature = s.temperature.at(self.cycle)
            if s.temperature_unit == "td-error":
                temperature *= math.sqrt(self.td_squares.mean)
            return s.exploration, temperature
        return "greedy", 0.0

    def choose(self, point, frame, candidates):
        # Additive values rate an option by the action it returned, the stack SARSA would take;
        # separate ones by the option's own frame. A statement option has only the action.
        additive = self._additive
        encode = self.encoder.encode
        if additive:
            values = [self.value(encode(c.value)) for c in candidates]
        else:
            values = self._terms([encode(c.value if c.frame is None else c.frame) for c in candidates])
        self.last_values[id(frame)] = list(zip(candidates, values))
        mode, parameter = self._explore()
        if mode == "epsilon-greedy" and self.random.random() < parameter:
            if self._balanced:
                taken = self._updates(candidates)
                fewest = [c for c, n in zip(candidates, taken) if n == min(taken)]
                return fewest[self.random.randrange(len(fewest))]
            return candidates[self.random.randrange(len(candidates))]
        if mode == "softmax" and parameter > 0:
            top = max(values)
            weights = [math.exp((v - top) / parameter) for v in values]
            return self.random.choices(candidates, weights)[0]
        if self.settings.trust_updates:
            values = self._trusted(values, self._updates(candidates))
        best = max(range(len(values)), key=values.__getitem__)
        return candidates[best]

    def _updates(self, candidates) -> list[int]:
        """Times each option's own frame (a statement option's action) was in a calling stack."""
        encode = self.encoder.encode
        return [encode(c.value if c.frame is None else c.frame).vf.count for c in candidates]

    def _trusted(self, values: list[float], updates: list[int]) -> list[float]:
        """The values greedy choice goes by under ``trust_updates``: an option updated fewer times is
        valued at most as the first option, which therefore wins the tie."""
        first, enough = values[0], self.settings.trust_updates
        return [v if i == 0 or v <= first or updates[i] >= enough else first for i, v in enumerate(values)]

    def rank(self, point, frame, candidates):
        """Commit mode: order by the value of each option's callee given only its arguments."""
        taken = []  # least-tried and trust_updates: times each option's frame was in a calling stack
        values = [self._commit_value(frame, c, taken) for c in candidates]
        self.last_values[id(frame)] = list(zip(candidates, values))
        mode, parameter = self._explore()
        greedy = self._trusted(values, taken) if self.settings.trust_updates else values
        order = sorted(range(len(candidates)), key=lambda i: -greedy[i])  # stable: ties in the skill's order
        if mode == "epsilon-greedy" and self.random.random() < parameter:
            self.random.shuffle(order)
            if self._balanced:  # the least tried first, ties in the shuffled order
                order.sort(key=taken.__getitem__)
        elif mode == "softmax" and parameter > 0:
            remaining, order = list(range(len(candidates))), []
            while remaining:  # sample without replacement in proportion to exp(value / T)
                top = max(values[i] for i in remaining)
                weights = [math.exp((values[i] - top) / parameter) for i in remaining]
                pick = self.random.choices(remaining, weights)[0]
                order.append(pick)
                remaining.remove(pick)
        return [candidates[i] for i in order]

    def _commit_value(self, frame, candidate, taken: list[int] | None = None) -> float:
        """Before investigation a callee has only its arguments: its other own features count 0.

        Appends to ``taken`` (if given) the times the option's frame was in a calling stack (0 for a statement).
        """
        site = candidate.site
        if site.kind == "plan":
            probe = Frame(site.target, site, candidate.args, frame)
            plan = site.target
            unknown = sum(1 for slot in plan.numeric_slots if slot >= len(plan.params))
        elif site.kind == "action":
            probe, unknown = Action(site.callee, candidate.args, site, frame), 0
        else:
            if taken is not None:
                taken.append(0)
            return 0.0
        encoding = self.encoder.encode(probe)
        if taken is not None:
            taken.append(encoding.vf.count)
        if unknown:  # not yet bound: at their mean, i.e. 0 once normalised
            s = self.settings
            encoding.x = (encoding.vf.normalise(encoding.raw, s.clip, unknown) if s.normalize
                          else encoding.raw[:-unknown] + [0.0] * unknown)
        return self.value(encoding)

    # -- learning ------------------------------------------------------------------

    def observe(self, stack, reward: float | None, cycle: bool = True) -> None:
        """A new cycle's stack; ``reward`` followed the previous cycle's action (None on the first).

        ``cycle=False``: the stack the skill would choose where an episode's time ran out, observed only to
        bootstrap from; it is not a cycle of training, so the schedules and the cycles trained do not count it.
        """
        encoder = self.encoder
        current = encoder.encode_stack(stack)
        if self.settings.learn:
            if self._previous is not None and reward is not None and current:
                self.update(self._previous, reward, current[-1])
            for encoding in current:
                if self.settings.normalize:
                    encoding.vf.observe(encoding.raw)
            if cycle:
                self.cycle += 1
        self._previous = current or None
        encoder.cache.clear()
        self.shown_values, self.last_values = self.last_values, {}

    def end_episode(self, reward: float | None) -> None:
        """``reward`` followed the last action and ended the episode: the last stack moves toward it
        alone (nothing follows to bootstrap from), every trace is cut, and the next :meth:`observe`
        starts afresh, with no update across the boundary."""
        if self.settings.learn:
            if self._previous is not None and reward is not None:
                self.update(self._previous, reward, None)
            self._rescale()  # the traces' earnings folded in, then the traces dropped
            for vf in self.functions.values():
                vf.trace = None
        self._previous = None

    def update(self, previous: list[Encoding], reward: float, next_primitive: Encoding | None) -> None:
        """One SHARSHA step for the transition previous stack -> reward -> next primitive action
        (None: the episode ended, the target is the reward alone)."""
        s = self.settings
        alpha = s.alpha.at(self.cycle)
        beta = s.reward_centering if self.continuing else 0.0
        if beta:  # learn values of reward minus its running mean: policy-invariant for a constant mean
            rewards = self.rewards
            rewards.add(reward)
            reward -= rewards.mean
            if s.optimism:
                reward -= s.optimism * math.sqrt(rewards.variance)
        target = reward + s.gamma * self.value(next_primitive) if next_primitive is not None else reward
        if self._additive:
            # One estimate, the primitive's, is the sum of every frame's term; it moves as one linear
            # Sarsa(lambda) over the frames' features side by side (docs/learning.md).
            own = [total(self._terms(previous))] * len(previous)
            rates = [alpha / max(1.0, total(total(map(mul, e.x, e.x)) for e in previous))] * len(previous)
        else:
            # Each frame's own estimate, with the weights as they are now (Sutton & Barto's Sarsa(lambda)).
            own = self._terms(previous)
            if s.alpha_counts == "updates" or s.sample_average_start:
                rates = self._own_rates(previous, alpha)
            else:
                rates = [alpha / max(1.0, total(map(mul, e.x, e.x))) for e in previous]
        delta_p = self.td_error = target - own[-1]
        if not math.isfinite(delta_p):
            raise Divergence(f"cycle {self.cycle}: the value of {previous[-1].vf.key} diverged "
                             f"(TD error {delta_p}); lower alpha or keep normalize on")
        if s.temperature_unit == "td-error":
            self.td_squares.add(delta_p * delta_p)
        replacing = s.traces == "replacing"
        if replacing:  # the stack's own traces are replaced, not decayed: they earn no part of delta_p
            for encoding in previous:
                self._fold(encoding.vf)  # what the trace has earned so far
                encoding.vf.trace = None
        decay = s.gamma * s.lam
        self._scale *= decay
        # Past frames' traces earn the primitive's error: the traces hold each frame's own step
        # size, so the accumulator holds delta_p * scale alone.
        self._accumulator += delta_p * self._scale
        accumulator = self._accumulator
        for encoding, estimate, rate in zip(previous, own, rates):
            vf = encoding.vf
            x = encoding.x  # computed by value() above
            step = rate * (target - estimate)
            trace = vf.trace
            if trace is not None:  # fold this cycle's primitive error and add the frame's own, in one pass
                d = accumulator - vf.mark
                vf.weights = [w + d * e + step * xi for w, e, xi in zip(vf.weights, trace, x)]
            else:
                vf.weights = [w + step * xi for w, xi in zip(vf.weights, x)]
            vf.mark = accumulator
            if decay == 0.0:
                vf.trace = None
                continue
            # Store rate * x / scale: folding multiplies by differences of delta_p * scale.
            factor = rate / self._scale
            if vf.trace is None or replacing:
                vf.trace = [factor * xi for xi in x]
            else:
                vf.trace = [e + factor * xi for e, xi in zip(vf.trace, x)]
        if self._scale < _RESCALE:
            self._rescale()

    def _own_rates(self, previous: list[Encoding], alpha: float) -> list[float]:
        """Each frame's step size from its own value function's updates (``alpha_counts``,
        ``sample_average_start``), normalised by its features' squared length."""
        s = self.settings
        steps = [s.alpha.at(e.vf.count) for e in previous] if s.alpha_counts == "updates" else [alpha] * len(previous)
        if s.sample_average_start:  # a frame in its n-th stack moves at least 1/n of the way to its target
            steps = [max(step, 1.0 / max(1, e.vf.count)) for step, e in zip(steps, previous)]
        return [step / max(1.0, total(map(mul, e.x, e.x))) for step, e in zip(steps, previous)]

    def _rescale(self) -> None:
        scale = self._scale
        for vf in self.functions.values():
            self._fold(vf)
            vf.mark = 0.0
            if vf.trace is not None:
                vf.trace = [e * scale for e in vf.trace]
                if max(map(abs, vf.trace)) < 1e-12:  # a trace this small earns nothing measurable
                    vf.trace = None
        self._scale = 1.0
        self._accumulator = 0.0

    def finite(self) -> bool:
        """Fold every trace into its weights and say whether every weight is a finite number.

        Afterwards marks and the accumulator are zero, so the weights can be shared with
        another learner (or saved) as they are.
        """
        if self.settings.learn:
            self._rescale()
        return all(all(map(math.isfinite, vf.weights)) for vf in self.functions.values())

    # -- checkpoints -------------------------------------------------------------------

    def state(self) -> dict:
        """Everything the learner's future depends on, as JSON values (``icarus_lang/checkpoint.py``).

        Between cycles the encoder's cache is empty; the values offered at the
        last choices are for display only.
        """
        previous = None if self._previous is None else [
            {"function": e.vf.key, "raw": list(e.raw), "x": None if e.x is None else list(e.x)} for e in self._previous]
        return {"random": random_state(self.random), "cycle": self.cycle, "scale": self._scale,
                "accumulator": self._accumulator, "previous": previous,
                "average_reward": self.rewards.state(), "mean_square_td": self.td_squares.state(),
                "td_error": self.td_error,  # an episode's terminal update, not yet counted by the diagnostics
                "functions": {key: vf.state() for key, vf in self.functions.items()}}

    def restore(self, state: dict) -> None:
        """Continue exactly from :meth:`state` (same settings and program)."""
        self.random.setstate(checked_random_state(state["random"]))
        self.cycle, self._scale, self._accumulator = int(state["cycle"]), float(state["scale"]), float(state["accumulator"])
        self.rewards.restore(state.get("average_reward", (0.0, 0.0)))
        self.td_squares.restore(state.get("mean_square_td", (0.0, 0.0)))
        self.td_error = maybe_number(state.get("td_error"))
        functions = {}
        for key, saved in state["functions"].items():
            vf = functions[key] = ValueFunction(key, [str(name) for name in saved["names"]],
                                                bin_edges(saved.get("bins", []), key))
            if vf.bins != self.settings.feature_bins:  # the encoder would start it again: not this run's state
                raise ValueError(f"value function {key}: its bins differ from the learner's feature_bins")
            vf.restore(saved)
        self.functions.clear()  # the same dict: a model holding it sees the restored functions
        self.functions.update(functions)
        # Its calling paths are found again on first use; what it reads of the world stays.
        self.encoder = Encoder(self.functions, self.encoder.state, self.encoder._read_state, self.encoder.bins)
        self._previous = None
        if state["previous"] is not None:
            self._previous = []
            for saved in state["previous"]:
                encoding = Encoding(functions[saved["function"]], [float(v) for v in saved["raw"]],
                                    self._previous[-1] if self._previous else None)
                encoding.x = None if saved["x"] is None else [float(v) for v in saved["x"]]
                self._previous.append(encoding)
        self.last_values, self.shown_values = {}, {}
