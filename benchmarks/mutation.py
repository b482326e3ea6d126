"""Mutation testing: how many small faults put into the code the tests notice.

Each mutant is one change to one module's syntax tree (a comparison flipped,
``and`` for ``or``, ``+`` for ``-``, a constant changed, a condition or
operand negated, a statement deleted, ``return x`` made ``return None``).
A mutant is *killed* if the module's targeted tests fail or time out;
survivors are then run against the whole suite (unless --targeted-only),
and what still passes is listed. The score is killed / (sampled -
equivalent): the mutants listed in EQUIVALENT change no behaviour a test
could observe, and are excluded with the reason.

Mutants run in a copy of the checkout (PYTHONPATH points at it, so the
installed package is shadowed), one at a time, under ``nice``; the source
tree is never touched. The sample is drawn with a fixed seed from the
mutants of the unchanged source, so two runs on the same code test the same
mutants.

Run:  python benchmarks/mutation.py [--target compiler] [--sample 60] [--seed 11] [--targeted-only]
      python benchmarks/mutation.py --list --target check       (the mutants, without running them)
"""

from __future__ import annotations

import argparse
import ast
import copy
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Target -> (modules, the test files that exercise them). Test files that do not exist are skipped,
# so a target can name tests that are yet to be written. The fast files first: pytest -x stops at the
# first failure.
TARGETS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "learning": (("icarus_lang/learning/sharsha.py", "icarus_lang/learning/values.py",
                  "icarus_lang/learning/settings.py"),
                 ("tests/test_learning_rules.py", "tests/test_learning.py", "tests/test_learner_options.py",
                  "tests/test_feature_bins.py")),
    "compiler": (("icarus_lang/compiler.py", "icarus_lang/compiled_plans.py", "icarus_lang/compiled_means.py",
                  "icarus_lang/compiled_sensors.py"),
                 ("tests/test_compiler_rules.py", "tests/test_semantics.py", "tests/test_reference_evaluator.py")),
    "check": (("icarus_lang/check.py",),
              ("tests/test_check_rules.py", "tests/test_check.py")),
    "claims": (("icarus_lang/experiments/claims.py",),
               ("tests/test_claims_rules.py",
                "tests/test_experiments.py::test_every_claim_holds_on_results_made_to_hold",
                "tests/test_experiments.py::test_each_claim_fails_when_its_result_is_changed",
                "tests/test_experiments.py::test_orderings_across_densities_and_collisions_and_road_rage",
                "tests/test_experiments.py::test_a_tie_at_the_extreme_holds_whichever_driver_is_listed_first",
                "tests/test_experiments.py::test_missing_drivers_are_not_measured",
                "tests/test_experiments.py::test_statistics")),
    "features": (("icarus_lang/freeway/features.py",),
                 ("tests/test_metrics_rules.py", "tests/test_freeway.py::test_metrics_summary_from_known_records",
                  "tests/test_freeway.py::test_features_on_hand_made_scenes")),
}

# Mutant.key() -> why no test can tell the mutant from the original.
_V, _R, _F = "icarus_lang/learning/values.py", "icarus_lang/runtime.py", "icarus_lang/freeway/features.py"
EQUIVALENT: dict[tuple, str] = {
    (_V, "ValueFunction.__init__", "self.mark = 0.0  # the learner's accumulator when the trace was last folded "
     "into the weights", "0.0", "1.0", 0):
        "a new function has no trace, and the mark is read only with a trace (the first update sets it)",
    (_V, "ValueFunction.__init__", "self._mean = [0.0] * n", "0.0", "1.0", 0):
        "the first merge moves the mean to the batch's mean whatever it started at (no earlier observations)",
    (_V, "ValueFunction._refresh", "self._centre[0] = 0.0", "self._centre[0] = 0.0", "(deleted)", 0):
        "_merge keeps the bias's mean at 0 already",
    (_V, "ValueFunction.observe", "if len(self._pending) >= REFRESH:  # bounded, even for a path that is observed "
     "but never valued", "if len(self._pending) >= REFRESH:", "if not len(self._pending) >= REFRESH:", 0):
        "merging every observation instead of batches of them gives the same statistics (the pairwise merge is "
        "exact), only slower",
    ("icarus_lang/learning/sharsha.py", "Learner.update", "vf.trace = None", "vf.trace = None", "(deleted)", 0):
        "with gamma lambda = 0 (this branch) the learner never makes a trace, so there is none to clear",
    ("icarus_lang/learning/sharsha.py", "Learner._rescale", "vf.trace = None", "vf.trace = None", "(deleted)", 0):
        "a trace under 1e-12 moves no weight measurably: dropping it only saves work",
    (_R, "CompiledPlan.__init__", "self.blank = (UNBOUND,) * (len(layout.slot_names) - len(plan.params))",
     "len(layout.slot_names) - len(plan.params)", "len(layout.slot_names) + len(plan.params)", 0):
        "the extra slots at the end of a frame's variables are never read: every slot comes from the layout",
    **{("icarus_lang/experiments/claims.py", "spearman.ranks", "out[order[k]] = (i + j) / 2 + 1", before, after, 0):
       "a rank correlation is unchanged when every rank is scaled or shifted alike: a * (i + j) + b for any a > 0"
       # not / 3: thirds are rounded, so a constant's ranks no longer have exactly zero spread
       for before, after in (("(i + j) / 2 + 1", "(i + j) / 2 - 1"), ("(i + j) / 2", "(i + j) * 2"), ("1", "2"))},
    (_F, "", '_SPEED_ACTIONS = {"accelerate": 1, "decelerate": -1, "hard-brake": -1}', "1", "2", 0):
        "only whether two cycles' speed actions differ counts, not the value that stands for accelerate",
}

_COMPARE_SWAPS = {
    ast.Lt: (ast.LtE, ast.GtE), ast.LtE: (ast.Lt, ast.Gt), ast.Gt: (ast.GtE, ast.LtE),
    ast.GtE: (ast.Gt, ast.Lt), ast.Eq: (ast.NotEq,), ast.NotEq: (ast.Eq,), ast.Is: (ast.IsNot,),
    ast.IsNot: (ast.Is,), ast.In: (ast.NotIn,), ast.NotIn: (ast.In,),
}
_BINOP_SWAPS = {
    ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.FloorDiv: ast.Div,
    ast.Mod: ast.FloorDiv, ast.Pow: ast.Mult, ast.BitAnd: ast.BitOr, ast.BitOr: ast.BitAnd,
}
_DELETABLE = (ast.Assign, ast.AugAssign, ast.AnnAssign, ast.Expr, ast.Raise, ast.Delete, ast.Continue, ast.Break)


@dataclass(frozen=True)
class Mutant:
    module: str
    function: str  # qualified name of the enclosing function or class, "" at module level
    line: int
    col: int
    end: tuple[int, int]
    node: str  # the mutated node's type, to find it again
    index: int  # which of the node's mutations
    original: str
    mutated: str
    context: str = ""  # the source line the mutated node starts on
    occurrence: int = 0  # how many identical (function, context, original, mutated) mutants come before it

    def key(self) -> tuple:
        """What names the mutant in EQUIVALENT: stable while its line is unchanged, wherever the line moves."""
        return (self.module, self.function, self.context, self.original, self.mutated, self.occurrence)

    def where(self) -> str:
        return f"{self.module}:{self.line} ({self.function or 'module'})"

    def show(self) -> str:
        change = f"{self.where()}: {self.original}  ->  {self.mutated}"
        return change if self.context.startswith(self.original) else f"{change}    in: {self.context[:80]}"


def _negate(expr: ast.expr) -> ast.expr:
    return ast.UnaryOp(ast.Not(), expr)


def _mutations(node: ast.AST) -> list[ast.AST]:
    """Every mutated copy of ``node`` this script makes (a Pass node deletes a statement)."""
    out: list[ast.AST] = []
    if isinstance(node, ast.Compare):
        for i, op in enumerate(node.ops):
            for swap in _COMPARE_SWAPS.get(type(op), ()):
                new = copy.deepcopy(node)
                new.ops[i] = swap()
                out.append(new)
    elif isinstance(node, ast.BoolOp):
        new = copy.deepcopy(node)
        new.op = ast.Or() if isinstance(node.op, ast.And) else ast.And()
        out.append(new)
    elif isinstance(node, (ast.BinOp, ast.AugAssign)) and type(node.op) in _BINOP_SWAPS:
        new = copy.deepcopy(node)
        new.op = _BINOP_SWAPS[type(node.op)]()
        out.append(new)
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.Not)):
        out.append(copy.deepcopy(node.operand))
    elif isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool):
            out.append(ast.Constant(not value))
        elif isinstance(value, int):
            out.append(ast.Constant(value + 1))
        elif isinstance(value, float):
            out.append(ast.Constant(value + 1.0 if abs(value) < 1 else value * 2))
    if isinstance(node, (ast.If, ast.While, ast.IfExp)):
        new = copy.deepcopy(node)
        new.test = _negate(new.test)
        out.append(new)
    if isinstance(node, ast.Return) and node.value is not None and not (
            isinstance(node.value, ast.Constant) and node.value.value is None):
        out.append(ast.Return(ast.Constant(None)))
    if isinstance(node, _DELETABLE):
        out.append(ast.Pass())
    return out


def _show(node: ast.AST) -> str:
    if isinstance(node, ast.Pass):
        return "(deleted)"
    if isinstance(node, (ast.If, ast.While)):
        return f"{'if' if isinstance(node, ast.If) else 'while'} {ast.unparse(node.test)}:"
    text = ast.unparse(node)
    return text if len(text) <= 100 else text[:97] + "..."


class _Walker:
    """Visits a module's nodes in a fixed order, with the enclosing function's name, skipping
    what no mutation should touch (docstrings, annotations, f-string text, __slots__, __all__)."""

    def __init__(self, tree: ast.Module):
        self.tree = tree

    def nodes(self):
        yield from self._walk(self.tree, "")

    def _walk(self, node: ast.AST, scope: str):
        for name, value in ast.iter_fields(node):
            if name in ("annotation", "returns", "decorator_list", "type_comment"):
                continue
            items = value if isinstance(value, list) else [value]
            for i, child in enumerate(items):
                if not isinstance(child, ast.AST):
                    continue
                if name == "body" and i == 0 and _is_docstring(child):
                    continue
                if isinstance(child, ast.JoinedStr) or _is_name_list(child):
                    continue
                if isinstance(child, ast.ImportFrom | ast.Import):
                    continue
                inner = scope
                if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                    inner = f"{scope}.{child.name}" if scope else child.name
                if hasattr(child, "lineno"):
                    yield child, inner if not isinstance(child, ast.ClassDef | ast.FunctionDef) else scope
                yield from self._walk(child, inner)


def _is_docstring(node: ast.AST) -> bool:
    return isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)


def _is_name_list(node: ast.AST) -> bool:
    return isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id in ("__slots__", "__all__")
                                                for t in node.targets)


def mutants_of(module: str) -> list[Mutant]:
    source = (ROOT / module).read_text(encoding="utf-8")
    lines = source.splitlines()
    out, seen = [], {}
    for node, scope in _Walker(ast.parse(source)).nodes():
        context = lines[node.lineno - 1].strip()
        for index, new in enumerate(_mutations(node)):
            original, mutated = _show(node), _show(new)
            same = (scope, context, original, mutated)
            seen[same] = seen.get(same, -1) + 1
            out.append(Mutant(module, scope, node.lineno, node.col_offset, (node.end_lineno, node.end_col_offset),
                              type(node).__name__, index, original, mutated, context, seen[same]))
    return out


def mutated_source(mutant: Mutant) -> str:
    """The module's source with the mutant applied (unparsed: comments and layout are lost)."""
    tree = ast.parse((ROOT / mutant.module).read_text(encoding="utf-8"))

    class Apply(ast.NodeTransformer):
        def generic_visit(self, node):
            if (type(node).__name__ == mutant.node and getattr(node, "lineno", None) == mutant.line
                    and node.col_offset == mutant.col and (node.end_lineno, node.end_col_offset) == mutant.end):
                return _mutations(node)[mutant.index]
            return super().generic_visit(node)

    new = ast.fix_missing_locations(Apply().visit(tree))
    return ast.unparse(new) + "\n"


def _copy_checkout(into: Path) -> Path:
    ignore = shutil.ignore_patterns(".venv", ".git", "results", "models", ".pytest_cache", ".hypothesis", "*.egg-info")
    shutil.copytree(ROOT, into, ignore=ignore, symlinks=True)
    return into


def _pytest(copy_root: Path, tests: list[str], timeout: float, whole: bool = False) -> tuple[str, float]:
    """Run pytest in the copy: 'killed', 'timeout' or 'survived', and the seconds taken."""
    env = {**os.environ, "PYTHONPATH": str(copy_root), "PYTHONDONTWRITEBYTECODE": "1", "PYTHONHASHSEED": "0"}
    command = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "--no-header",
               "-W", "ignore::pytest.PytestUnraisableExceptionWarning", *(tests if not whole else ["tests"])]
    start = time.perf_counter()
    # A session of its own, so that a timeout or an interruption ends pytest and whatever it started.
    process = subprocess.Popen(command, cwd=copy_root, env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        returncode = process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        _end(process)
        return "timeout", time.perf_counter() - start
    except BaseException:
        _end(process)
        raise
    seconds = time.perf_counter() - start
    # 4 (usage: a test file is missing) and 5 (no tests collected) would count every mutant as killed
    # or as surviving; any other non-zero code is a failure (2: a mutant broke collection).
    if returncode in (4, 5):
        raise SystemExit(f"pytest exited with {returncode} on {' '.join(tests)}")
    return ("survived" if returncode == 0 else "killed"), seconds


def _end(process: subprocess.Popen) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()


def _tests(target: str, root: Path = ROOT, exclude=()) -> list[str]:
    return [t for t in TARGETS[target][1] if (root / t.split("::")[0]).exists() and t.split("::")[0] not in exclude]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--target", action="append", choices=sorted(TARGETS),
                        help="a group of modules (repeatable; default: all)")
    parser.add_argument("--sample", type=int, default=60, help="mutants drawn per target (0: all)")
    parser.add_argument("--seed", type=int, default=11, help="seed of the sample")
    parser.add_argument("--timeout", type=float, default=3.0, help="a mutant's time limit, in baseline runs (+10 s)")
    parser.add_argument("--targeted-only", action="store_true", help="do not re-run survivors against the whole suite")
    parser.add_argument("--exclude", action="append", default=[], metavar="FILE",
                        help="a test file not to run (repeatable): measure the tests without it")
    parser.add_argument("--list", action="store_true", help="list the sampled mutants and stop")
    parser.add_argument("--json", type=Path, help="write every result to this file")
    args = parser.parse_args(argv)
    # SIGTERM unwinds like Ctrl-C: the running pytest is ended and the copy of the checkout removed.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    if hasattr(os, "nice"):
        os.nice(10)  # the tests are CPU-bound; let everything else on the machine go first

    targets = args.target or list(TARGETS)
    samples = {}
    for target in targets:
        pool = [m for module in TARGETS[target][0] for m in mutants_of(module)]
        stale = {k for k in EQUIVALENT if k[0] in TARGETS[target][0]} - {m.key() for m in pool}
        for key in sorted(stale):  # its line was edited: look at the mutant again
            print(f"{target}: EQUIVALENT names no mutant any more: {key}")
        rng = random.Random(f"{args.seed}:{target}")
        chosen = pool if not args.sample or args.sample >= len(pool) else rng.sample(pool, args.sample)
        samples[target] = sorted(chosen, key=lambda m: (m.module, m.line, m.col, m.index))
        tests = " ".join(_tests(target, exclude=args.exclude))
        print(f"{target}: {len(samples[target])} of {len(pool)} mutants; tests: {tests}")
    if args.list:
        for target, chosen in samples.items():
            for m in chosen:
                print(f"  {m.show()}")
        return 0

    results = []
    whole_suite = None  # the whole suite's outcome on the unmutated copy, once a survivor needs it
    with tempfile.TemporaryDirectory(prefix="icarus-mutation-") as tmp:
        root = _copy_checkout(Path(tmp) / "checkout")
        for target, chosen in samples.items():
            tests = _tests(target, root, args.exclude)  # the copy's: test files written since it was made do not count
            # The baseline runs every module unparsed, as the mutants are: the tests must pass on it.
            for module in TARGETS[target][0]:
                tree = ast.parse((ROOT / module).read_text(encoding="utf-8"))
                (root / module).write_text(ast.unparse(tree) + "\n", encoding="utf-8")
            outcome, baseline = _pytest(root, tests, timeout=600)
            if outcome != "survived":
                raise SystemExit(f"{target}: the tests fail on the unmutated code ({' '.join(tests)})")
            limit = args.timeout * baseline + 10
            counts = {"killed": 0, "timeout": 0, "survived": 0, "equivalent": 0}
            survivors = []
            for i, mutant in enumerate(chosen, 1):
                path = root / mutant.module
                original = path.read_text(encoding="utf-8")
                mutated = mutated_source(mutant)
                path.write_text(mutated, encoding="utf-8")
                try:
                    outcome, seconds = _pytest(root, tests, limit)
                    if outcome == "survived" and not args.targeted_only:
                        if whole_suite is None:  # a suite that fails in the copy anyway would kill every survivor
                            path.write_text(original, encoding="utf-8")
                            whole_suite = _pytest(root, tests, 1800, whole=True)[0]
                            path.write_text(mutated, encoding="utf-8")
                            if whole_suite != "survived":
                                raise SystemExit("the whole suite fails in the copy without a mutant: use "
                                                 "--targeted-only, or find the test that needs the checkout")
                        outcome, seconds = _pytest(root, tests, 1800, whole=True)
                finally:
                    path.write_text(original, encoding="utf-8")
                if mutant.key() in EQUIVALENT:
                    if outcome == "survived":
                        outcome = "equivalent"
                    else:  # the reason given for it is wrong: some test does tell it apart
                        print(f"  listed as equivalent, but {outcome}: {mutant.show()}")
                counts[outcome] += 1
                if outcome == "survived":
                    survivors.append(mutant)
                results.append({**asdict(mutant), "target": target, "outcome": outcome, "seconds": round(seconds, 2)})
                print(f"  [{i}/{len(chosen)}] {outcome:10} {mutant.show()}", flush=True)
            scored = len(chosen) - counts["equivalent"]
            score = (counts["killed"] + counts["timeout"]) / scored if scored else 1.0
            print(f"{target}: score {score:.0%} ({counts['killed'] + counts['timeout']} killed of {scored}; "
                  f"{counts['timeout']} by timeout; {counts['equivalent']} equivalent excluded)")
            for m in survivors:
                print(f"  survived {m.show()}")
            for m in chosen:
                if m.key() in EQUIVALENT and results[-len(chosen) + chosen.index(m)]["outcome"] == "equivalent":
                    print(f"  equivalent {m.show()}\n      because {EQUIVALENT[m.key()]}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
