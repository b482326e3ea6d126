"""Sensor and fact calls compiled: measured at most once per cycle, checked against their declared kinds.

Part of the compiler (``compiler.py`` mixes :class:`WorldReads` into its
plan compiler); the meaning it implements is ``reference.py``'s ``sensor``
and ``facts``.
"""

from __future__ import annotations

from numbers import Real

import numpy as np

from . import nodes as n
from .runtime import UNBOUND

_MISSING = object()
# Types accepted as they are, per declared sensor return kind; others go through _CONVERT.
_FAST_TYPES = {"number": (float, int), "boolean": (bool,), "string": (str,), "object": (), "any": ()}


def _as_number(value):
    """A numpy or other Real number as a Python float, so comparisons give Python bools; else None."""
    if isinstance(value, Real) and not isinstance(value, (bool, np.bool_)):
        return float(value)
    return None


def _as_boolean(value):
    return bool(value) if isinstance(value, np.bool_) else None


def _as_string(value):
    return None


_CONVERT = {"number": _as_number, "boolean": _as_boolean, "string": _as_string}


class WorldReads:
    """The plan compiler's methods for what the world supplies: sensors and facts."""

    def sensor(self, call: n.Call):
        spec = self.checked.vocabulary.sensors[call.name]
        function, cache, name = self.world.sensor_functions[call.name], self.state.sensor_cache, call.name
        fast, convert = _FAST_TYPES[spec.returns], _CONVERT.get(spec.returns)
        checks = bool(fast)  # object and any sensors accept every value

        def measure(fr, key, values):
            try:
                value = raw = function(*values)
            except Exception as error:  # a sensor is user code: any failure is reported as an Icarus error
                raise self.error(f"sensor {name} raised {type(error).__name__}: {error}", fr, call.span) from error
            if checks and value is not None and type(value) not in fast:
                value = convert(value)
                if value is None:
                    raise self.error(f"sensor {name} returned {raw!r}, expected a {spec.returns}", fr, call.span)
            if key is not None:
                cache[key] = value
            return value

        if not call.args:
            # The hot path, measure() inlined: most sensors are read once or twice a cycle, so the first read,
            # which measures, is as common as the cached ones. A fast path: 20,896 (9.6%).
            def sensor0(fr):
                value = cache.get(name, _MISSING)
                if value is not _MISSING:
                    return value
                try:
                    value = raw = function()
                except Exception as error:  # a sensor is user code: any failure is reported as an Icarus error
                    raise self.error(f"sensor {name} raised {type(error).__name__}: {error}", fr, call.span) from error
                if checks and value is not None and type(value) not in fast:
                    value = convert(value)
                    if value is None:
                        raise self.error(f"sensor {name} returned {raw!r}, expected a {spec.returns}", fr, call.span)
                cache[name] = value
                return value
            return sensor0
        slot = self._plain_slot(call.args[0]) if len(call.args) == 1 else None
        if slot is not None:
            def sensor1(fr):  # ``velocity(?c)``: one argument read straight from its slot; 1,027 (0.5%)
                arg = fr.env[slot]
                if arg is None:
                    return None
                key = (name, arg)
                try:
                    value = cache.get(key, _MISSING)
                except TypeError:
                    return measure(fr, None, (arg,))
                return measure(fr, key, (arg,)) if value is _MISSING else value
            return sensor1
        args = self.arguments(call)

        def sensor(fr):
            values = args(fr)
            if any(v is None for v in values):  # a missing argument: the reading is missing too, as for a built-in
                return None
            key = (name, *values)
            try:
                value = cache.get(key, _MISSING)
            except TypeError:  # an unhashable argument: measure without caching
                return measure(fr, None, values)
            return measure(fr, key, values) if value is _MISSING else value
        return sensor

    def fact_solutions(self, call: n.Call):
        """A generator function: for each matching fact, bind the pattern's variables and yield."""
        name, arity = call.name, len(call.args)
        binds = self.layout.fact_binds[id(call)]
        slots = tuple(self.layout.var_slots[id(a)] if b else None for a, b in zip(call.args, binds))
        tests = tuple(None if b else self.expr(a) for a, b in zip(call.args, binds))
        function, cache = self.world.fact_functions[name], self.state.sensor_cache
        key = ("facts", name)
        first = {}
        repeats = []  # (position, earlier position) for a variable bound twice by this pattern
        for i, slot in enumerate(slots):
            if slot is not None:
                if slot in first:
                    repeats.append((i, first[slot]))
                else:
                    first[slot] = i

        def solutions(fr):
            facts = cache.get(key)
            if facts is None:
                try:
                    facts = cache[key] = [tuple(f) for f in function()]
                except Exception as error:
                    raise self.error(f"facts {name} raised {type(error).__name__}: {error}", fr, call.span) from error
            wanted = [t(fr) if t else None for t in tests]
            env = fr.env
            for fact in facts:
                if len(fact) != arity:
                    raise self.error(f"fact {name}{fact!r} has {len(fact)} fields, expected {arity}", fr, call.span)
                if all(t is None or fact[i] == wanted[i] for i, t in enumerate(tests)) and \
                        all(fact[i] == fact[j] for i, j in repeats):
                    for i, slot in enumerate(slots):
                        if slot is not None:
                            env[slot] = fact[i]
                    yield True
            for slot in slots:
                if slot is not None:
                    env[slot] = UNBOUND
        return solutions
