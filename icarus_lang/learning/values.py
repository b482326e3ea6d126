"""Linear value functions over frames, and the features a frame is valued by.

A frame's features (paper 2.2): a bias, the world's state features (by
default the current values of the reward's own features; docs/learning.md
says why), the numeric bindings of every plan above it (the implicit
context, outermost first), and its own numeric bindings (a plan's
parameters and the variables its :objective and :requires bound; an
action's arguments). Non-numbers (a car, a missing value) count 0. Each
distinct *calling path* (the chain of call sites from the top plan, named by
the plans' structure: ``paths.py``) has its own value function, so its
feature layout is fixed.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable

import numpy as np

from ..runtime import Action
from .paths import step_label


def _number(value) -> float:
    if value is True:
        return 1.0
    if value is False:
        return 0.0
    if type(value) is float or type(value) is int:
        return float(value)
    return 0.0


def _own(frame) -> list[float]:
    """A frame's own features: an action's arguments, or a plan frame's numeric bindings."""
    if type(frame) is Action:
        return [a if type(a) is float else _number(a) for a in frame.args]
    env = frame.env
    return [env[s] if type(env[s]) is float else _number(env[s]) for s in frame.plan.numeric_slots]


REFRESH = 32  # observations between refreshes of the mean and scale used to normalise


class ValueFunction:
    """w . normalise(x) for one calling path, with its trace and normalisation statistics.

    Statistics: the running mean and variance of each feature, over the
    frames on this path that were in a cycle's calling stack. Observations
    are kept until the next refresh, then merged in one batch (Chan et al.'s
    pairwise update of Welford's sums): per observation that costs a list
    append, not two passes over the features. The mean and scale applied are
    refreshed from them every REFRESH observations.

    With ``bins`` (edges in standard deviations, increasing), each normalised
    feature after the bias is coded one-hot into the bins between them, so
    that the value can rise and fall with it: the weights are then one per
    bin (:meth:`terms` names them).
    """

    __slots__ = ("key", "names", "bins", "weights", "trace", "mark", "count", "_mean", "_m2", "_pending",
                 "_centre", "_scale", "_stamp")

    def __init__(self, key: str, names: list[str], bins: tuple[float, ...] = ()):
        self.key = key
        self.names = names
        self.bins = tuple(bins)
        n = len(names)
        self.weights = [0.0] * self.width
        self.trace: list[float] | None = None  # scaled trace (see Learner), None when zero
        self.mark = 0.0  # the learner's accumulator when the trace was last folded into the weights
        self.count = 0  # observations, the pending ones included
        self._mean = [0.0] * n
        self._m2 = [0.0] * n  # sums of squared deviations from the mean
        self._pending: list[list[float]] = []  # observations not yet merged into _mean and _m2
        self._stamp = -1  # count at which _centre and _scale were computed

    def observe(self, x: list[float]) -> None:
        """One more observation of the features (merged into the statistics at the next refresh)."""
        self._pending.append(x)
        self.count += 1
        if len(self._pending) >= REFRESH:  # bounded, even for a path that is observed but never valued
            self._merge()

    def _merge(self) -> None:
        rows = self._pending
        if not rows:
            return
        self._pending = []
        batch = np.array(rows)
        k, before = len(rows), self.count - len(rows)
        batch_mean = batch.mean(axis=0)
        batch_m2 = ((batch - batch_mean) ** 2).sum(axis=0)
        mean = np.array(self._mean)
        shift = batch_mean - mean
        mean += shift * (k / self.count)
        m2 = np.array(self._m2) + batch_m2 + shift * shift * (before * k / self.count)
        mean[0] = m2[0] = 0.0  # the bias is not normalised
        self._mean, self._m2 = mean.tolist(), m2.tolist()

    @property
    def mean(self) -> list[float]:
        self._merge()
        return self._mean

    @property
    def m2(self) -> list[float]:
        self._merge()
        return self._m2

    def std(self) -> list[float]:
        n = self.count
        return [math.sqrt(v / n) if n > 1 else 0.0 for v in self.m2]

    def _refresh(self) -> None:
        self._centre = list(self.mean)
        self._centre[0] = 0.0
        # A feature that has not varied gets scale 0: it contributes nothing until it does.
        self._scale = [1.0 / sd if sd > 1e-9 else 0.0 for sd in self.std()]
        self._scale[0] = 1.0
        self._stamp = self.count

    @property
    def width(self) -> int:
        """How many weights: one per feature, or with bins the bias and one per bin of each other feature."""
        n = len(self.names)
        return 1 + (n - 1) * (len(self.bins) + 1) if self.bins and n else n

    def terms(self) -> list[tuple[str, int]]:
        """Per weight, what it multiplies (a feature's name, with its bin when binned) and that feature's index."""
        if not self.bins:
            return [(name, i) for i, name in enumerate(self.names)]
        edges = [f"{edge:g}" for edge in self.bins]
        ranges = [f"< {edges[0]}", *(f"in [{a}, {b})" for a, b in zip(edges, edges[1:])), f">= {edges[-1]}"]
        return [(self.names[0], 0)] + [(f"{name} {where}", i) for i, name in enumerate(self.names) if i
                                       for where in ranges]

    def normalise(self, x: list[float], clip: float, unknown: int = 0) -> list[float]:
        """(x - mean) / std per feature, clipped to [-clip, clip]; the bias stays 1.

        The last ``unknown`` features are taken at their mean (0). With bins,
        each normalised feature then becomes its bin's indicator; one that has
        not varied (scale 0) codes as no bin, so that it adds nothing, as it
        does unbinned.
        """
        if self._stamp < 0 or self.count - self._stamp >= REFRESH:
            self._refresh()
        low = -clip
        z = [low if (v := (xi - ci) * si) < low else clip if v > clip else v
             for xi, ci, si in zip(x, self._centre, self._scale)]
        if unknown:
            z[len(z) - unknown:] = [0.0] * unknown
        if not self.bins:
            return z
        edges, k, coded = self.bins, len(self.bins) + 1, [1.0]
        for zi, si in zip(z[1:], self._scale[1:]):
            code = [0.0] * k
            if si:
                code[bisect_right(edges, zi)] = 1.0
            coded += code
        return coded

    def to_json(self) -> dict:
        if self._stamp < 0:
            self._refresh()
        # "applied" is the centre and scale the weights were last trained against (refreshed
        # every REFRESH observations), so a loaded model values frames exactly as it did.
        binned = {"bins": list(self.bins)} if self.bins else {}  # absent: linear, as before bins existed
        return {"features": self.names, **binned, "weights": self.weights,
                "normalization": {"count": self.count, "mean": self.mean, "m2": self.m2, "std": self.std(),
                                  "applied": {"at": self._stamp, "centre": self._centre, "scale": self._scale}}}

    @classmethod
    def from_json(cls, key: str, data: dict) -> ValueFunction:
        vf = cls(key, [str(name) for name in data["features"]], bin_edges(data.get("bins", []), key))
        vf.weights = [float(w) for w in data["weights"]]
        norm = data["normalization"]
        vf.count = int(norm["count"])
        if not 0 <= vf.count < 2 ** 53:  # a float's exact integers: the statistics divide by it
            raise ValueError(f"value function {key}: normalization.count must be a whole number from 0 to 2**53")
        vf._mean, vf._m2 = [float(v) for v in norm["mean"]], [float(v) for v in norm["m2"]]
        if not (len(vf._mean) == len(vf._m2) == len(vf.names)) or len(vf.weights) != vf.width:
            raise ValueError(f"value function {key}: features, weights and statistics differ in length")
        if not all(map(math.isfinite, vf.weights + vf.mean + vf.m2)):
            raise ValueError(f"value function {key}: a number is not finite")
        applied = norm.get("applied")
        if applied is not None:
            vf._centre, vf._scale = [float(v) for v in applied["centre"]], [float(v) for v in applied["scale"]]
            vf._stamp = int(applied["at"])
            if not -1 <= vf._stamp < 2 ** 53:
                raise ValueError(f"value function {key}: normalization.applied.at must be a whole number below 2**53")
            if not len(vf._centre) == len(vf._scale) == len(vf.names):
                raise ValueError(f"value function {key}: applied normalisation differs in length")
        return vf

    def state(self) -> dict:
        """Everything, unmerged observations and trace included, as JSON values (checkpoint.py).

        Unlike :meth:`to_json` it changes nothing: merging or refreshing the
        statistics early would round differently from the run not checkpointed.
        """
        applied = None if self._stamp < 0 else {"at": self._stamp, "centre": list(self._centre),
                                                "scale": list(self._scale)}
        return {"names": list(self.names), "bins": list(self.bins), "weights": list(self.weights),
                "trace": None if self.trace is None else list(self.trace), "mark": self.mark, "count": self.count,
                "mean": list(self._mean), "m2": list(self._m2), "pending": [list(row) for row in self._pending],
                "applied": applied}

    def restore(self, state: dict) -> None:
        """Take the state :meth:`state` described (for a function with the same feature names and bins)."""
        def floats(values, n=len(self.names)):
            values = [float(v) for v in values]
            if len(values) != n:
                raise ValueError(f"value function {self.key}: {len(values)} numbers for {n}")
            return values

        if [str(name) for name in state["names"]] != self.names or \
                bin_edges(state.get("bins", []), self.key) != self.bins:
            raise ValueError(f"value function {self.key}: its features differ from the checkpoint's")
        self.weights = floats(state["weights"], self.width)
        self.trace = None if state["trace"] is None else floats(state["trace"], self.width)
        self.mark, self.count = float(state["mark"]), int(state["count"])
        self._mean, self._m2 = floats(state["mean"]), floats(state["m2"])
        self._pending = [floats(row) for row in state["pending"]]
        applied = state["applied"]
        if applied is None:
            self._stamp = -1
        else:
            self._stamp, self._centre, self._scale = int(applied["at"]), floats(applied["centre"]), floats(applied["scale"])


MAX_BINS = 64  # edges a value function may have: each multiplies its weights


def binnable(vf: ValueFunction) -> bool:
    """Whether other bin edges would change ``vf``'s weights: it has a feature besides the bias."""
    return len(vf.names) > 1


def bins_problem(edges: tuple[float, ...]) -> str | None:
    """What is wrong with these bin edges (at most MAX_BINS, finite, increasing), or None."""
    if len(edges) > MAX_BINS:
        return f"at most {MAX_BINS} edges, not {len(edges)}"
    if not all(map(math.isfinite, edges)) or any(a >= b for a, b in zip(edges, edges[1:])):
        return "edges must be finite and increasing"
    return None


def bin_edges(values, key: str) -> tuple[float, ...]:
    """A saved function's bin edges, checked: a list of numbers that :func:`bins_problem` accepts."""
    if not isinstance(values, list) or not all(type(v) in (int, float) for v in values):
        raise ValueError(f"value function {key}: bin edges must be a list of numbers")
    edges = tuple(float(v) for v in values)
    problem = bins_problem(edges)
    if problem:
        raise ValueError(f"value function {key}: bins: {problem}")
    return edges


class Encoding:
    """A frame as the learner sees it: its value function, raw features and caller (cached per cycle)."""

    __slots__ = ("vf", "raw", "x", "parent")

    def __init__(self, vf: ValueFunction, raw: list[float], parent: Encoding | None = None):
        self.vf, self.raw, self.parent = vf, raw, parent
        self.x: list[float] | None = None  # normalised features, filled on first use


class Encoder:
    """Maps frames to their calling path's value function and feature vector.

    ``state`` names quantities of the world that every frame is also valued
    by, and ``read_state`` returns their current values; they come right
    after the bias, as the top plan's implicit context.
    """

    def __init__(self, functions: dict[str, ValueFunction], state: tuple[str, ...] = (),
                 read_state: Callable[[], list[float]] | None = None, bins: tuple[float, ...] = ()):
        self.functions = functions  # key -> ValueFunction, shared with the learner and the model file
        self.bins = tuple(bins)  # the bin edges of every function it makes (SharshaSettings.feature_bins)
        self.state, self._read_state = tuple(state), read_state
        if self.state and read_state is None:
            raise ValueError("state features need a function that reads them")
        # A calling path's function, keyed by its last step: the top plan, or (the caller's function, the
        # call site). Labels are unique per call site (paths.py), so a caller's function and a site name one
        # path, with a hash of two objects where the whole path's tuple would hash every step of it.
        self._paths: dict[object, ValueFunction] = {}
        # id(frame) -> (Encoding, frame); cleared each cycle. Holding the frame keeps it
        # alive, so that no other object can take its id within the cycle.
        self.cache: dict[int, tuple] = {}

    def encode(self, frame) -> Encoding:
        cache = self.cache
        hit = cache.get(id(frame))
        if hit is not None:
            return hit[0]
        parent = frame.parent
        if parent is None:
            step, raw, above = frame.plan, self._root() + _own(frame), None
        else:
            hit = cache.get(id(parent))
            above = hit[0] if hit is not None else self.encode(parent)
            step, raw = (above.vf, frame.site), above.raw + _own(frame)  # bias, the callers' features, own
        encoding = Encoding(self._paths.get(step) or self._function(step, frame), raw, above)
        cache[id(frame)] = (encoding, frame)
        return encoding

    def encode_stack(self, stack) -> list[Encoding]:
        """A calling stack (top plan first, each entry the parent of the next), with its final bindings.

        A frame encoded at a choice point keeps that encoding (and the
        normalised features computed for the choice) if its features have not
        changed since; a caller may have bound more variables after the choice.
        """
        encodings, parent, raw, cache, paths = [], None, self._root(), self.cache, self._paths
        for frame in stack:
            step = frame.plan if parent is None else (parent.vf, frame.site)
            raw = raw + _own(frame)
            hit = cache.get(id(frame))
            if hit is not None and hit[0].raw == raw:
                encoding = hit[0]
                encoding.parent = parent
            else:
                encoding = Encoding(paths.get(step) or self._function(step, frame), raw, parent)
            encodings.append(encoding)
            parent = encoding
        return encodings

    def _root(self) -> list[float]:
        """The bias and the state features: what every frame's features begin with."""
        if not self.state:
            return [1.0]
        return [1.0, *map(float, self._read_state())]

    def _function(self, step, frame) -> ValueFunction:
        labels, names, node, chain = [], ["bias", *(f"state.{name}" for name in self.state)], frame, []
        while node is not None:
            chain.append(node)
            node = node.parent
        chain.reverse()
        labels.append(chain[0].plan.name)
        for node in chain[1:]:
            labels.append(step_label(node.site, node.parent.plan.node))
        for node in chain:
            if isinstance(node, Action):
                names += [f"{node.name}.arg{i + 1}" for i in range(len(node.args))]
            else:
                names += [f"{node.plan.name}.{node.plan.slot_names[s]}" for s in node.plan.numeric_slots]
        key = ">".join(labels)
        vf = self.functions.get(key)
        if vf is not None and vf.names == names and vf.bins != self.bins and not binnable(vf):
            vf.bins = self.bins  # a bias alone is one weight however the rest is binned: it keeps what it learned
        if vf is None or vf.names != names or vf.bins != self.bins:
            vf = self.functions[key] = ValueFunction(key, names, self.bins)
        self._paths[step] = vf
        return vf
