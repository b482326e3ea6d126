"""The ``:means`` field compiled: a choice point's options as closures, investigated or committed.

Part of the compiler (``compiler.py`` mixes :class:`ChoicePoints` into its
plan compiler); the meaning it implements is ``reference.py``'s
``means``, ``investigate`` and ``commit``.
"""

from __future__ import annotations

from . import nodes as n
from .choice import Candidate, ChoicePoint, OptionSite, choice_point
from .runtime import UNBOUND, Action, Frame


class ChoicePoints:
    """The plan compiler's methods for a :means field."""

    def means(self, plan: n.Plan):
        point = choice_point(plan, self.checked.kind_of, self.plans)
        runners = [self.option(option, site, site.kind) for site, option in zip(point.options, plan.means.options)]
        sites = point.options
        self.target.point = point
        if len(sites) == 1:  # one option is no choice: no chooser, no candidates
            return self.statement(plan.means.options[0])
        choose = _commit(point, sites, runners, self.state) if point.commit else \
            _investigate(point, sites, runners, self.state, self.has_sequences)
        return choose

    def option(self, option, site: OptionSite, kind: str):
        """(arguments(frame), run(frame, args) -> (value, callee frame)) for one option."""
        if kind == "statement":
            statement = self.statement(option)
            return (lambda fr: ()), (lambda fr, args: (statement(fr), None))
        args = self.arguments(option)
        if kind == "action":
            name = option.name

            def act(fr, values):
                action = Action(name, values, site, fr)
                return action, action
            return args, act
        callee = self.plans[option.name]
        out_slots = self._copy_back(option)
        run = self.runner(callee, option.span)

        def call(fr, values):
            child = Frame(callee, site, values, fr)
            value = run(child) if run else callee.run(child)
            if value is not False:
                env = fr.env
                for i, slot in out_slots:
                    if env[slot] is UNBOUND:
                        env[slot] = child.env[i]
            return value, child
        return args, call


def _investigate(point: ChoicePoint, sites, runners, state, has_sequences: bool):
    """Evaluate every option; the chooser picks among those that return an action."""
    options = tuple((site, args, run) for site, (args, run) in zip(sites, runners))
    make = tuple.__new__  # a Candidate without the Python-level NamedTuple constructor
    if has_sequences:  # only then is there a sequence position to drop: a fast path, 7,765 (3.6%)
        return _investigate_with_sequences(point, options, state, make)

    def investigate(fr):
        found, done = [], False
        for site, args, run in options:
            values = args(fr)
            value, callee = run(fr, values)
            if value is False:
                continue
            if value is True:
                done = True
                continue
            found.append(make(Candidate, (site, values, value, callee)))
        if not found:
            return done
        pick = found[0] if len(found) == 1 else state.chooser.choose(point, fr, found)
        fr.choice, fr.candidates = pick, found
        return pick.value
    return investigate


def _investigate_with_sequences(point: ChoicePoint, options, state, make):
    """As investigate, but a rejected option's sequence positions are dropped, not committed."""

    def investigate(fr):
        found, done = [], False
        pending = state.pending_sequences
        spans = []  # per candidate, its slice of pending sequence positions
        for site, args, run in options:
            start = len(pending)
            values = args(fr)
            value, callee = run(fr, values)
            if value is False:
                del pending[start:]
                continue
            if value is True:
                done = True
                continue
            found.append(make(Candidate, (site, values, value, callee)))
            spans.append((start, len(pending)))
        if not found:
            return done
        pick = found[0] if len(found) == 1 else state.chooser.choose(point, fr, found)
        for candidate, (start, end) in reversed(list(zip(found, spans))):
            if candidate is not pick:
                del pending[start:end]
        fr.choice, fr.candidates = pick, found
        return pick.value
    return investigate


def _commit(point: ChoicePoint, sites, runners, state):
    """Order the options by the chooser before investigating; take the first that applies."""
    options = tuple(zip(sites, runners))
    run_of = {site: run for site, (_, run) in options}

    def commit(fr):
        candidates = [Candidate(site, args(fr)) for site, (args, _) in options]
        ordered = state.chooser.rank(point, fr, candidates) if len(candidates) > 1 else candidates
        tried = []
        for candidate in ordered:
            value, callee = run_of[candidate.site](fr, candidate.args)
            candidate = candidate._replace(value=value, frame=callee)
            tried.append(candidate)
            if candidate.value is not False:
                fr.choice, fr.candidates = candidate, tuple(tried)
                return candidate.value
        fr.candidates = tuple(tried)
        return False
    return commit
