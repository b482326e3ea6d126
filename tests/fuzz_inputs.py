"""Malformed inputs for the fuzz test and benchmarks/fuzz_campaign.py, and the one call that loads each.

Every generator takes a ``random.Random`` so that a case is reproducible from its
seed. :func:`run_case` loads an input the way the CLI would and returns the name
of the outcome: a documented error type, ``ok``, or ``escape:<type>`` for
anything else (a bug).
"""

from __future__ import annotations

import random
import re
import tempfile
from pathlib import Path

import icarus_lang
from icarus_lang import ConfigError, IcarusCheckError, IcarusRuntimeError, IcarusSyntaxError
from icarus_lang.errors import render_all

ROOT = Path(__file__).resolve().parent.parent
DOCUMENTED = (IcarusSyntaxError, IcarusCheckError, IcarusRuntimeError, ConfigError)

SMALL_PLANS = [
    "Drive () :requires [ bind (?t, time-to-impact()) ?t > 2 ] :means [ cruise() hard-brake() ]",
    "Top () :objective [ *not* (velocity() > 60) ] :means commit [ sequence [ accelerate() cruise() ] ]",
    "P (?x) :requires [ bind (?x, 3) ] :means [ Q(?x) ]\nQ (?y) :requires [ ?y > -1.5e3 ] :means [ cruise() ]",
    'T () :requires [ "s" = "s" true ] :means [ abs(-2) > 1 ]',
]
PLAN_TOKENS = [
    "Drive", "P", "Q", "(", ")", "[", "]", ",", ":objective", ":requires", ":means", ":bogus", "commit",
    "*not*", "bind", "sequence", "true", "false", "True", "False", "?x", "?y", "?tti", "velocity", "cruise",
    "abs", "-", "+", "*", "/", "<", ">=", "=", "!=", "3", "2.5", '"s"', "; c\n", "\n", " ", "\t",
    "time-to-impact", "hard-brake", "car-ahead-center", "#", "{", "?", "1e", "-x", "1e999", "0.0", "é", "\x00",
]
_TOKEN = re.compile(r'"[^"\n]*"|;[^\n]*|\*not\*|[A-Za-z_?:][\w?:-]*|\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\s+|.', re.S)
WRAPS = [("*not* (", ")"), ("-", ""), ("abs(", ")"), ("(", ")"), ("sequence [ ", " ]"), ("*not* ", "")]


def plan_seeds() -> list[str]:
    files = [*sorted((ROOT / "plans").glob("*.icarus")), *sorted((ROOT / "tests" / "golden").glob("*.icarus"))]
    return [f.read_text(encoding="utf-8") for f in files] + SMALL_PLANS


def table_seeds() -> list[tuple[str, str]]:
    rewards = [("reward", f.read_text(encoding="utf-8")) for f in sorted((ROOT / "rewards").glob("*.toml"))]
    configs = [("config", "[freeway]\ndensity = 12\nroad_length = 10560\n[freeway.idm]\ntime_headway = 1.2\n"),
               ("config", "[freeway]\nlanes = 3\ndt = 0.2\n[freeway.agent]\n"),
               ("config", "[freeway.mobil]\n")]
    return rewards + configs


# -- mutations of text ---------------------------------------------------------

def tokens(text: str) -> list[str]:
    return _TOKEN.findall(text)


def mutate_tokens(rng: random.Random, text: str, alphabet: list[str]) -> str:
    parts = tokens(text) or [""]
    for _ in range(rng.randint(1, 8)):
        i = rng.randrange(len(parts))
        move = rng.randrange(5)
        if move == 0:
            parts[i] = rng.choice(alphabet)
        elif move == 1:
            parts.insert(i, rng.choice(alphabet))
        elif move == 2 and len(parts) > 1:
            del parts[i]
        elif move == 3:
            parts.insert(i, parts[rng.randrange(len(parts))])
        else:
            j = rng.randrange(len(parts))
            parts[i], parts[j] = parts[j], parts[i]
    return "".join(parts)


def mutate_bytes(rng: random.Random, data: bytes) -> bytes:
    buffer = bytearray(data or b" ")
    for _ in range(rng.randint(1, 16)):
        i = rng.randrange(len(buffer))
        move = rng.randrange(4)
        if move == 0:
            buffer[i] = rng.randrange(256)
        elif move == 1:
            buffer.insert(i, rng.randrange(256))
        elif move == 2 and len(buffer) > 1:
            del buffer[i]
        else:
            buffer[i] ^= 1 << rng.randrange(8)
    return bytes(buffer)


def truncate(rng: random.Random, text: str) -> str:
    return text[:rng.randrange(len(text) + 1)]


def deep_nesting(rng: random.Random, text: str) -> str:
    depth = rng.choice([rng.randint(90, 110), rng.randint(1, 1000), rng.randint(1000, 50_000)])
    if rng.random() < 0.2:  # a flat chain: one level per operator
        body = f" {rng.choice('+-*/')} ".join(["1"] * depth) + " > 0"
    else:
        opening, closing = rng.choice(WRAPS)
        body = opening * depth + rng.choice(["true", "cruise()", "velocity() > 1", "?x"]) + closing * depth
    statement = f" :requires [ {body} ] "
    if rng.random() < 0.5:
        return "Deep ()" + statement + ":means [ cruise() ]"
    cut = rng.randrange(len(text) + 1)
    return text[:cut] + statement + text[cut:]


def huge_line(rng: random.Random, text: str) -> str:
    piece = rng.choice(["cruise() ", "P () ", "?x ", "[ ", "*not* ", "true ", "1 + ", rng.choice(tokens(text) or ["x"])])
    count = rng.choice([rng.randint(100, 2000), rng.randint(10_000, 1_000_000 // max(1, len(piece)))])
    line = piece * count
    where = rng.randrange(3)
    if where == 0:
        return line
    if where == 1:
        return "Drive () :means [ " + line + " ]"
    cut = rng.randrange(len(text) + 1)
    return text[:cut] + line + text[cut:]


def huge_number(rng: random.Random, text: str) -> str:
    numbers = [m for m in re.finditer(r"\d+(\.\d*)?", text)] or [None]
    digits = rng.choice([16, 308, 309, 400, 4300, 4301, 10_000, 100_000])
    big = rng.choice(["9" * digits, "1" + "0" * digits, f"1e{digits}", "0." + "0" * digits + "1", "1e-999"])
    match = rng.choice(numbers)
    if match is None:
        return f"P () :requires [ {big} > 1 ] :means [ cruise() ]"
    return text[:match.start()] + big + text[match.end():]


def random_bytes(rng: random.Random) -> bytes:
    size = rng.choice([rng.randint(0, 200), rng.randint(0, 20_000), rng.randint(0, 1_000_000)])
    return rng.randbytes(size)


def splice(rng: random.Random, a: str, b: str) -> str:
    return a[:rng.randrange(len(a) + 1)] + b[rng.randrange(len(b) + 1):]


# -- mutations of reward and settings tables ------------------------------------

TABLE_TOKENS = ["=", "[", "]", "{", "}", ",", ".", '"', "\n", "weights", "freeway", "idm", "nan", "inf", "-inf",
                "true", "1e999", "9" * 400, "nearby_cars", "nearby-cars", "tti-ahead", "density", "lanes",
                "[weights]", "[freeway]", '"x"', "[1, 2]", "{ a = 1 }", "1979-05-27", "0x7f", "1_000", "#"]


def mutate_table(rng: random.Random, text: str) -> str:
    move = rng.randrange(6)
    if move == 0:
        return mutate_tokens(rng, text, TABLE_TOKENS)
    if move == 1:
        return truncate(rng, text)
    if move == 2:  # a value replaced by something of the wrong kind or size
        values = list(re.finditer(r"=\s*([^\n#]+)", text)) or [None]
        new = rng.choice(["9" * rng.choice([19, 309, 400, 4300, 5000]), "nan", "inf", '"fast"', "[1]",
                          "{ x = 1 }", "true", "-0.0", "1e308", "2e308", str(2**63), str(-2**63 - 1)])
        match = rng.choice(values)
        return text + f"\nx = {new}\n" if match is None else text[:match.start(1)] + new + text[match.end(1):]
    if move == 3:  # nesting past tomllib's recursion
        depth = rng.choice([10, 500, 5000, 50_000])
        opening, closing = rng.choice([("[", "]"), ("{ a = ", " }")])
        return text + f"\ndeep = {opening * depth}1{closing * depth}\n"
    if move == 4:  # keys spelt with '_' or in another case
        return re.sub(r"^([a-z-]+)(?=\s*=)", lambda m: rng.choice([m.group(1).replace("-", "_"), m.group(1).upper(),
                                                                 m.group(1)]), text, flags=re.M)
    return text + ("\nk = 1" * rng.randint(1, 50_000))


# -- one case ------------------------------------------------------------------

def make_case(rng: random.Random, plans: list[str], tables: list[tuple[str, str]]) -> tuple[str, str, str | bytes]:
    """(target, mutation, input): target is plan, reward or config; input is text or bytes."""
    if rng.random() < 0.25:
        target, text = rng.choice(tables)
        if rng.random() < 0.15:
            return target, "bytes", mutate_bytes(rng, text.encode())
        if rng.random() < 0.05:
            return target, "random-bytes", random_bytes(rng)
        return target, "table", mutate_table(rng, text)
    text = rng.choice(plans)
    # The huge inputs within the token limit cost up to a second each: one case in twenty-five of each is plenty.
    mutation = rng.choices(["tokens", "bytes", "truncate", "nesting", "huge-line", "huge-number", "random-bytes",
                            "splice"], weights=[40, 12, 10, 4, 4, 10, 8, 12])[0]
    if mutation == "tokens":
        return "plan", mutation, mutate_tokens(rng, text, PLAN_TOKENS)
    if mutation == "bytes":
        return "plan", mutation, mutate_bytes(rng, text.encode())
    if mutation == "truncate":
        return "plan", mutation, truncate(rng, text)
    if mutation == "nesting":
        return "plan", mutation, deep_nesting(rng, text)
    if mutation == "huge-line":
        return "plan", mutation, huge_line(rng, text)
    if mutation == "huge-number":
        return "plan", mutation, huge_number(rng, text)
    if mutation == "random-bytes":
        return "plan", mutation, random_bytes(rng)
    return "plan", mutation, splice(rng, text, rng.choice(plans))


_world = None


def _freeway_world():
    global _world
    if _world is None:
        from icarus_lang.freeway.params import FreewaySettings
        from icarus_lang.freeway.world import FreewayWorld

        _world = FreewayWorld(FreewaySettings(), 0)
    return _world


def run_case(target: str, data: str | bytes, directory: Path, cycles: int = 3) -> str:
    """Load ``data`` as the CLI would (from a file) and, for a plan that loads, run a few cycles."""
    from icarus_lang import display
    from icarus_lang.freeway.features import FEATURES
    from icarus_lang.rewards import load_reward
    from icarus_lang.settings import load_settings

    path = directory / {"plan": "case.icarus", "reward": "case.toml", "config": "case.toml"}[target]
    path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8", "surrogatepass"))
    try:
        if target == "reward":
            load_reward(path, FEATURES)
        elif target == "config":
            load_settings(path, ("freeway",)).freeway_at()
        else:
            world = _freeway_world()
            program = icarus_lang.load(path, world.vocabulary)
            display.plan_tree(program)
            interpreter = icarus_lang.Interpreter(program, world)
            for _ in range(cycles):
                interpreter.decide()
        return "ok"
    except DOCUMENTED as error:
        # What the CLI prints must itself be producible: the message and the diagnostics shown.
        str(error)
        shown, _ = render_all(getattr(error, "diagnostics", ()))
        for d in shown:
            display.diagnostic(d)
        return type(error).__name__
    except Exception as error:  # noqa: BLE001 - anything else is the bug being looked for
        return f"escape:{type(error).__name__}"


def scratch() -> tempfile.TemporaryDirectory:
    return tempfile.TemporaryDirectory(prefix="icarus-fuzz-")
