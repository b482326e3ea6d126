"""Training diagnostics: what the learner met, what it chose, whether its choices settled (docs/learning.md).

:class:`Diagnostics` stands between the interpreter and a :class:`Learner`
as the chooser: it hands every choice to the learner unchanged and counts,
per choice point and option (keyed by ``OptionSite.key``, so any world and
plan file), the times the point was met, each option applicable, chosen
greedily and chosen exploring. It keeps a reservoir sample of the
situations met at each choice point and every ``every`` cycles re-values
them with the current weights: the share whose greedy option changed since
the previous evaluation is the *flip rate*. The training loop calls
:meth:`Diagnostics.end_cycle` once per cycle for the learning curve (mean
reward and mean |TD error| per ``every`` cycles).

It only reads the learner: training with and without it gives the same
model to the last bit (tests/test_diagnostics.py checks that).
"""

from __future__ import annotations

import dataclasses
import math
import random
from dataclasses import dataclass
from operator import itemgetter

import numpy as np

from .diagnostics_report import ChoiceRow, CurveRow, FlipRow, Report
from .saved_state import checked_random_state, listed, maybe_number, number, random_state, text, whole
from .values import Encoding

_value = itemgetter(1)


@dataclass(frozen=True)
class DiagnosticsSettings:
    """What the diagnostics record (the defaults are what ``icarus train`` uses)."""

    every: int = 1000  #: cycles per point of the learning curve, and between evaluations of the flip sample
    sample: int = 200  #: situations kept per choice point (a uniform reservoir sample) for the flip rate
    seed: int = 0  #: seeds the reservoir sampling (its own stream: the learner's is never touched)


class _Reservoir:
    """A uniform sample of ``size`` items of a stream (Li's Algorithm L): the caller offers the
    ``due``-th item only, so the items skipped cost one comparison each."""

    __slots__ = ("size", "items", "seen", "due", "_w", "_random")

    def __init__(self, size: int, rng: random.Random):
        self.size, self.items, self.seen, self.due, self._random = size, [], 0, 1, rng

    def _uniform(self) -> float:  # in (0, 1): the logarithms below need it
        u = 0.0
        while u == 0.0:
            u = self._random.random()
        return u

    def put(self, item) -> None:
        """Take the item numbered ``due`` (``seen == due``); set ``due`` to the next one to take."""
        k = self.size
        if len(self.items) < k:
            self.items.append(item)
            if len(self.items) < k:
                self.due = self.seen + 1
                return
            self._w = math.exp(math.log(self._uniform()) / k)
        else:
            self.items[self._random.randrange(k)] = item
            self._w *= math.exp(math.log(self._uniform()) / k)
        w = min(self._w, 1.0 - 1e-12)
        self.due = self.seen + 1 + int(math.log(self._uniform()) / math.log1p(-w))


def continues_run(saved: dict | None, window_from: int) -> bool:
    """Whether diagnostics a checkpoint holds (:meth:`Diagnostics.state`; None: none) go on as the resumed run's:
    counted from the run's first cycle (those of a run begun from a model are joined to the model's instead),
    with its final window from ``window_from``. KeyError or TypeError if they are malformed."""
    return saved is not None and saved["start"] == 0 and saved["window_from"] == window_from


def _next_event(cycles: int, window_from: int, every: int) -> int:
    """The cycle count after ``cycles`` at which the window starts or a bin of ``every`` cycles ends."""
    due = (cycles // every + 1) * every
    return min(due, window_from) if window_from > cycles else due


class _Situation:
    """A situation met at a choice point: each option offered, with the features it was valued by."""

    __slots__ = ("options", "last")

    def __init__(self, options: list[tuple[int, str | None, list[float]]]):
        self.options = options  # (option index, value function key or None for a constant 0, features)
        self.last = -1  # the greedy option at the previous evaluation (-1: not evaluated yet)


class _Point:
    __slots__ = ("point", "sites", "index", "met", "reservoir", "evaluated")

    def __init__(self, point, reservoir: _Reservoir):
        self.point, self.sites, self.met, self.reservoir = point, point.options, 0, reservoir
        self.index = {site: i for i, site in enumerate(point.options)}
        self.evaluated = False  # whether the sample has been evaluated once


class Diagnostics:
    """The chooser to give the interpreter in place of ``learner``; call :meth:`end_cycle` every cycle.

    ``points`` are the program's choice points (``Interpreter.choice_points.values()``);
    ``window_from``: the cycle of this run (0-based) where the final window starts.
    """

    def __init__(self, learner, points, window_from: int = 0, settings: DiagnosticsSettings | None = None):
        self.learner = learner
        self.settings = settings or DiagnosticsSettings()
        rng = self._random = random.Random(self.settings.seed)  # one stream for every point's sample
        self._points = {p: _Point(p, _Reservoir(self.settings.sample, rng)) for p in points if len(p.options) > 1}
        self._counts = {site: [0, 0, 0] for p in self._points for site in p.options}  # applicable, greedy, exploring
        self._pending: list[tuple] = []  # commit-mode choices of this cycle, resolved at its end
        self.start = learner.cycle  # the model's cycles before this run
        self.cycles = 0  # cycles of this run
        self.window_from = max(0, window_from)
        self._window_base: tuple | None = None  # the counts when the window started
        self._curve: list[CurveRow] = []
        self._flips: list[FlipRow] = []
        self._rewards: list = []  # this bin's rewards (None where there was none)
        self._errors: list[float] = []  # this bin's TD errors
        self._bin_base = (0, 0)  # picks and exploring picks when the bin started
        if self.window_from == 0:
            self._window_base = self._snapshot()
        self._due = self._next_event()  # the next cycle count at which a window starts or a bin ends

    # -- the chooser interface: every choice goes to the learner ---------------------------------

    def choose(self, point, frame, candidates):
        learner = self.learner
        pick = learner.choose(point, frame, candidates)
        scored = learner.last_values[id(frame)]
        counts = self._counts
        for candidate in candidates:
            counts[candidate.site][0] += 1
        # Greedy: the option the learner's greedy rule takes, the first of the highest value.
        counts[pick.site][1 if max(scored, key=_value)[0] is pick else 2] += 1
        state = self._points[point]
        state.met += 1
        if state.met == state.reservoir.due:
            self._sample(state, frame, scored, False)
        return pick

    def rank(self, point, frame, candidates):
        learner = self.learner
        order = learner.rank(point, frame, candidates)
        scored = learner.last_values[id(frame)]
        self._pending.append((frame, scored))  # what applied is known once the options have run
        state = self._points[point]
        state.met += 1
        if state.met == state.reservoir.due:
            self._sample(state, frame, scored, True)
        return order

    def _resolve(self) -> None:
        """Commit mode: the first option in the ranking that applied was taken. It was greedy if every
        option the greedy ranking puts before it was tried and did not apply."""
        counts = self._counts
        for frame, scored in self._pending:
            failed = set()
            for candidate in frame.candidates:
                if candidate.value is False:
                    failed.add(candidate.site)
                else:
                    counts[candidate.site][0] += 1
            if frame.choice is None:
                continue
            greedy_order = sorted(range(len(scored)), key=lambda i: -scored[i][1])  # the learner's ranking
            sites = [scored[i][0].site for i in greedy_order]
            ahead = sites[:sites.index(frame.choice.site)]
            counts[frame.choice.site][1 if all(site in failed for site in ahead) else 2] += 1
        self._pending.clear()

    def _sample(self, state: _Point, frame, scored, commit: bool) -> None:
        state.reservoir.seen = state.met
        encoder = self.learner.encoder
        if commit:  # the learner valued each option by a probe frame made for the ranking
            probes = {probe.site: encoding for encoding, probe in encoder.cache.values() if probe.parent is frame}
            encodings = [probes.get(c.site) for c, _ in scored]
        else:  # a statement option is valued by the action it returned
            encodings = [encoder.encode(c.frame if c.frame is not None else c.value) for c, _ in scored]
        index = state.index
        options = [(index[c.site], None, []) if e is None else (index[c.site], e.vf.key, list(e.x))
                   for (c, _), e in zip(scored, encodings)]
        state.reservoir.put(_Situation(options))

    # -- once per cycle ---------------------------------------------------------------------------

    def end_cycle(self, reward: float | None) -> None:
        """After each cycle: ``reward`` is the reward that followed its action."""
        if self._pending:
            self._resolve()
        self._rewards.append(reward)  # summed when the bin closes: this runs every cycle
        learner = self.learner
        error = learner.td_error
        if error is not None:
            self._errors.append(error)
            learner.td_error = None  # counted: a cycle without an update must not count it again
        self.cycles += 1
        if self.cycles == self._due:
            if self.cycles == self.window_from:
                self._window_base = self._snapshot()
            if self.cycles % self.settings.every == 0:
                self._curve.append(self._curve_row())
                self._rewards, self._errors, self._bin_base = [], [], self._picks()
                self._evaluate()
            self._due = self._next_event()

    def _next_event(self) -> int:
        return _next_event(self.cycles, self.window_from, self.settings.every)

    def _picks(self) -> tuple[int, int]:
        return sum(c[1] + c[2] for c in self._counts.values()), sum(c[2] for c in self._counts.values())

    def _curve_row(self) -> CurveRow:
        rewards = [r for r in self._rewards if r is not None]
        errors = self._errors
        picks, exploring = self._picks()
        cycles = self.cycles % self.settings.every or self.settings.every
        return CurveRow(self.start + self.cycles, cycles, sum(rewards) / len(rewards) if rewards else None,
                        sum(map(abs, errors)) / len(errors) if errors else None, picks - self._bin_base[0],
                        exploring - self._bin_base[1])

    def _snapshot(self) -> tuple:
        return {p: s.met for p, s in self._points.items()}, {site: list(c) for site, c in self._counts.items()}

    # -- the flip rate ----------------------------------------------------------------------------

    def weights(self, key: str) -> np.ndarray:
        """The weights the learner values ``key``'s features by now (its pending trace terms included),
        read through Learner.value on unit vectors: values are linear in the features."""
        vf = self.learner.functions[key]
        n = vf.width
        probe = Encoding(vf, [])
        unit = [0.0] * n
        weights = np.empty(n)
        for i in range(n):
            unit[i] = 1.0
            probe.x = unit
            weights[i] = self.learner.value(probe)
            unit[i] = 0.0
        return weights

    def greedy_picks(self, situations: list[_Situation], weights) -> np.ndarray:
        """Each situation's greedy option (its index at the choice point), valued with ``weights(key)``."""
        width = 1 + max((i for s in situations for i, _, _ in s.options), default=0)
        values = np.full((len(situations), width), -np.inf)
        groups: dict[tuple, tuple[list, list]] = {}
        for row, situation in enumerate(situations):
            for option, key, x in situation.options:
                rows, xs = groups.setdefault((option, key), ([], []))
                rows.append(row)
                xs.append(x)
        for (option, key), (rows, xs) in groups.items():
            values[rows, option] = 0.0 if key is None else np.array(xs) @ weights(key)
        return values.argmax(axis=1)  # the first of the highest, as the learner picks

    def _evaluate(self) -> None:
        cache: dict[str, np.ndarray] = {}

        def weights(key):
            if key not in cache:
                cache[key] = self.weights(key)
            return cache[key]

        in_window = self.cycles - self.settings.every >= self.window_from
        for point, state in self._points.items():
            situations = state.reservoir.items
            if not situations:
                continue
            picks = self.greedy_picks(situations, weights).tolist()
            compared = flipped = 0
            for situation, pick in zip(situations, picks):
                if situation.last >= 0:
                    compared += 1
                    flipped += situation.last != pick
                situation.last = pick
            if state.evaluated:
                self._flips.append(FlipRow(self.start + self.cycles, point.plan, compared, flipped, int(in_window)))
            state.evaluated = True

    # -- checkpoints ------------------------------------------------------------------------------

    def state(self) -> dict:
        """Everything the diagnostics' future depends on, as JSON values, between two cycles
        (``icarus_lang/checkpoint.py``): a run restored from it reports what the run never stopped reports."""
        if self._pending:
            self._resolve()
        points = []
        for point, state in self._points.items():
            reservoir = state.reservoir
            points.append({"plan": point.plan, "options": [site.key for site in state.sites], "met": state.met,
                           "evaluated": state.evaluated, "seen": reservoir.seen, "due": reservoir.due,
                           "w": getattr(reservoir, "_w", None),
                           "sample": [{"last": item.last, "options": [[i, key, list(x)] for i, key, x in item.options]}
                                      for item in reservoir.items]})
        sites = list(self._counts)
        base = None if self._window_base is None else {
            "met": [self._window_base[0][p] for p in self._points], "counts": [self._window_base[1][s] for s in sites]}
        return {"random": random_state(self._random), "start": self.start, "cycles": self.cycles,
                "window_from": self.window_from, "due": self._due, "points": points,
                "counts": [self._counts[site] for site in sites], "window_base": base,
                "curve": [list(dataclasses.astuple(row)) for row in self._curve],
                "flips": [list(dataclasses.astuple(row)) for row in self._flips],
                "rewards": list(self._rewards), "errors": list(self._errors), "bin_base": list(self._bin_base)}

    def restore(self, state: dict, run_cycles: int | None = None) -> None:
        """Take the state :meth:`state` saved, of diagnostics of the same choice points, settings and learner
        (and, if given, of a run ``run_cycles`` in); ValueError (or KeyError, TypeError, IndexError) if it does not
        fit them, before anything is changed."""
        if run_cycles is not None and state["cycles"] != run_cycles:
            raise ValueError(f"diagnostics of {state['cycles']!r} cycles in a run of {run_cycles!r}")
        points = list(self._points.items())
        saved = state["points"]
        if [(p.plan, [s.key for s in st.sites]) for p, st in points] != [(d["plan"], d["options"]) for d in saved]:
            raise ValueError("the diagnostics are of other choice points")
        stream = checked_random_state(state["random"])
        functions = self.learner.functions
        restored = []
        for (point, st), data in zip(points, saved):
            sample = []
            for item in listed(data["sample"]):
                options = []
                for index, key, x in listed(item["options"]):
                    if not 0 <= whole(index) < len(st.sites):
                        raise ValueError(f"{point.plan}: option {index} of {len(st.sites)}")
                    if key is not None and (key not in functions or len(listed(x)) != functions[key].width):
                        raise ValueError(f"{point.plan}: a situation valued by a function the learner has not")
                    options.append((index, key, [number(v) for v in listed(x)]))
                situation = _Situation(options)
                situation.last = whole(item["last"], -1)
                if situation.last >= len(st.sites):
                    raise ValueError(f"{point.plan}: a greedy option {situation.last} of {len(st.sites)}")
                sample.append(situation)
            met, seen, due = whole(data["met"]), whole(data["seen"]), whole(data["due"])
            # Every situation met is offered to the sample until it is full, and the next one it takes lies ahead.
            if len(sample) != min(met, st.reservoir.size) or not seen <= met < due:
                raise ValueError(f"{point.plan}: a sample of {len(sample)} after {met} met, seen {seen}, due {due}")
            w = None if data["w"] is None else number(data["w"])
            # A full sample's weight falls about as size / situations met: below 1e-300 it could not be reached,
            # and the skip to the next situation taken would overflow.
            if (w is None) == (len(sample) == st.reservoir.size) or w is not None and not 1e-300 <= w < 1:
                raise ValueError(f"{point.plan}: a weight {w} for a sample of {len(sample)} "
                                 "(a full one's lies in [1e-300, 1))")
            restored.append((met, data["evaluated"] is True, seen, due, w, sample))
        sites = list(self._counts)
        counts = [[whole(c) for c in listed(row)] for row in listed(state["counts"])]
        if len(counts) != len(sites) or any(len(row) != 3 for row in counts):
            raise ValueError("the choice counts are of other options")
        base = state["window_base"]
        window_base = None if base is None else (
            {p: whole(m) for (p, _), m in zip(points, listed(base["met"]), strict=True)},
            {s: [whole(c) for c in listed(row)] for s, row in zip(sites, listed(base["counts"]), strict=True)})
        if window_base is not None and any(len(row) != 3 for row in window_base[1].values()):
            raise ValueError("the window's choice counts are of other options")
        curve = [CurveRow(whole(c), whole(n), maybe_number(r), maybe_number(e), whole(k), whole(x))
                 for c, n, r, e, k, x in listed(state["curve"])]
        flips = [FlipRow(whole(c), text(p), whole(n), whole(f), whole(w)) for c, p, n, f, w in listed(state["flips"])]
        rewards = [maybe_number(r) for r in listed(state["rewards"])]
        errors = [number(e) for e in listed(state["errors"])]
        picks, exploring = listed(state["bin_base"])
        numbers = [whole(state[key]) for key in ("start", "cycles", "window_from", "due")]
        _, cycles, window_from, due = numbers
        every = self.settings.every
        if due != _next_event(cycles, window_from, every) or (window_base is None) != (window_from > cycles):
            raise ValueError(f"the diagnostics' next event at cycle {due} or their window's counts do not fit "
                             f"cycle {cycles} of a window from {window_from}")
        if len(rewards) != cycles % every or len(errors) > len(rewards):
            raise ValueError(f"{len(rewards)} rewards and {len(errors)} errors in a bin of {cycles % every} cycles")
        # Checked whole: now take it.
        self._random.setstate(stream)
        for (_, st), (met, evaluated, seen, due, w, sample) in zip(points, restored):
            st.met, st.evaluated = met, evaluated
            reservoir = st.reservoir
            reservoir.seen, reservoir.due, reservoir.items = seen, due, sample
            if w is not None:
                reservoir._w = w
        self._counts = dict(zip(sites, counts))
        self._window_base = window_base
        self.start, self.cycles, self.window_from, self._due = numbers
        self._curve, self._flips, self._rewards, self._errors = curve, flips, rewards, errors
        self._bin_base = (whole(picks), whole(exploring))

    # -- the report -------------------------------------------------------------------------------

    def report(self) -> Report:
        """The diagnostics so far (training may go on afterwards)."""
        if self._pending:
            self._resolve()
        met_now, counts_now = self._snapshot()
        periods = [("training", self.start + 1, {p: 0 for p in met_now}, {s: [0, 0, 0] for s in counts_now})]
        if self._window_base is not None:
            periods.append(("window", self.start + self.window_from + 1, *self._window_base))
        rows = []
        for period, first, met_base, count_base in periods:
            for point, state in self._points.items():
                met = met_now[point] - met_base[point]
                for site in state.sites:
                    now, base = counts_now[site], count_base[site]
                    rows.append(ChoiceRow(period, first, self.start + self.cycles, point.plan, site.key, met,
                                          *(a - b for a, b in zip(now, base))))
        curve = list(self._curve)
        if self.cycles % self.settings.every:
            curve.append(self._curve_row())
        return Report(rows, curve, list(self._flips))

