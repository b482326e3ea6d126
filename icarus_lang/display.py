"""Rich renderings of what the library computes: diagnostics, plan trees, calling stacks.

Library code never prints; these functions return renderables and the CLI
prints them on its one console.
"""

from __future__ import annotations

import functools

from rich.console import Group
from rich.table import Table
from rich.text import Text
from rich.tree import Tree

from . import collector
from . import nodes as n
from .check import CheckedProgram
from .errors import Diagnostic
from .learning.paths import option_label
from .runtime import UNBOUND, Action, Decision, Frame
from .stack import FRAMES_PER_PLAN, make_room, restore

_SEVERITY_STYLE = {"error": "bold red", "warning": "bold yellow"}


def diagnostic(d: Diagnostic) -> Text:
    """file:line:column, severity, message, the source line and a caret run."""
    text = Text()
    text.append(f"{d.span}: ", style="bold")
    text.append(f"{d.severity}: ", style=_SEVERITY_STYLE[d.severity])
    text.append(d.message, style="bold")
    for line in d.render().splitlines()[1:]:
        text.append("\n")
        if line.lstrip().startswith("= hint"):
            text.append(line, style="cyan")
        elif set(line.split("|", 1)[-1].strip()) == {"^"}:
            gutter, caret = line.split("|", 1)
            text.append(gutter + "|", style="blue")
            text.append(caret, style="bold red" if d.severity == "error" else "bold yellow")
        else:
            gutter, _, rest = line.partition("|")
            text.append(gutter + "|", style="blue")
            text.append(rest)
    return text


def diagnostics(items) -> Group:
    return Group(*(diagnostic(d) for d in items))


@functools.lru_cache(maxsize=4)
def _lines(source: str) -> list[str]:
    # One split per source, not per statement: a plan tree quotes every statement, and splitting a
    # 300 KB one-line file 60,000 times took 11 s (benchmarks/fuzz_campaign.py, case 57904).
    return source.splitlines()


def source_of(program: n.Program, span: n.Span) -> str:
    """The source text a span covers, whitespace runs folded to one space."""
    lines = _lines(program.source)
    if span.line == span.end_line:
        text = lines[span.line - 1][span.column - 1:span.end_column - 1]
    else:
        text = "\n".join([lines[span.line - 1][span.column - 1:], *lines[span.line:span.end_line - 1],
                          lines[span.end_line - 1][:span.end_column - 1]])
    return " ".join(text.split())


def plan_tree(checked: CheckedProgram, functions: dict | None = None) -> Tree:
    """The plan hierarchy from the top plan down; choice points and their options marked.

    Each plan is expanded once; a later call to it says where it was shown.
    With learned value ``functions``, each option shows its value function.
    """
    previous = make_room((len(checked.plans) + 1) * FRAMES_PER_PLAN)  # one level per plan of a chain
    try:
        with collector.paused():
            shown: set[str] = set()
            notes = {}
            for point, index, _, vf in choice_functions(checked, functions or {}):
                notes.setdefault((point, index), []).append(vf)
            root = Tree(_plan_label(checked.plans[checked.top]))
            _expand(root, checked.plans[checked.top], checked, shown, notes)
            unreached = [p for name, p in checked.plans.items() if name not in shown]
            for plan in unreached:
                branch = root.add(Text.assemble(_plan_label(plan), ("  (never called)", "dim")))
                _expand(branch, plan, checked, shown, notes)
            return root
    finally:
        restore(previous)


def value_formula(vf, terms: int = 4) -> str:
    """A value function as ``0.52 + 1.3 z(?tti) - 0.4 z(?rd) ...`` (z: normalised), largest terms first."""
    parts = [f"{vf.weights[0]:.3g}"]
    ranked = sorted(range(1, len(vf.weights)), key=lambda i: -abs(vf.weights[i]))
    labels = [f"[{name}]" if vf.bins else f"z({name})" for name, _ in vf.terms()]  # binned: an indicator
    for i in ranked[:terms]:
        if vf.weights[i]:
            sign = "-" if vf.weights[i] < 0 else "+"
            parts.append(f"{sign} {abs(vf.weights[i]):.3g} {labels[i]}")
    if len(ranked) > terms:
        parts.append("...")
    return " ".join(parts)


def _plan_label(plan: n.Plan) -> Text:
    params = ", ".join(p.name for p in plan.params)
    return Text.assemble((plan.name, "bold cyan"), f" ({params})", (f"  line {plan.name_span.line}", "dim"))


def _expand(tree: Tree, plan: n.Plan, checked: CheckedProgram, shown: set, notes: dict) -> None:
    shown.add(plan.name)
    for label, clauses in ((":objective", plan.objective), (":requires", plan.requires)):
        if clauses is not None:
            field = tree.add(Text(label, style="magenta"))
            for clause in clauses:
                _statement(field, Text(), clause, checked, shown, notes)
    if plan.means is not None:
        options = plan.means.options
        if len(options) > 1:
            mode = "commit" if plan.means.commit else "investigate"
            field = tree.add(Text.assemble((":means", "magenta"), "  ", (f"◆ choice point ({mode})", "bold yellow")))
        else:
            field = tree.add(Text(":means", style="magenta"))
        for index, option in enumerate(options):
            prefix = Text(f"option {index + 1}: ", style="yellow") if len(options) > 1 else Text()
            values = notes.get((plan.name, index), []) if len(options) > 1 else []
            _statement(field, prefix, option, checked, shown, notes, values)


def _statement(tree: Tree, prefix: Text, stmt, checked: CheckedProgram, shown: set, notes: dict,
               values=()) -> None:
    """One statement; the plans it calls are expanded beneath it, the first time they appear."""
    from .outcomes import calls_in

    label = Text.assemble(prefix, source_of(checked.program, stmt.span))
    holder = n.Plan("", (), (stmt,), None, None, stmt.span, stmt.span)
    calls = [c for c in calls_in(holder) if checked.kind_of(c.name) in ("plan", "action")]
    if len(calls) == 1 and checked.kind_of(calls[0].name) == "action":
        label.append("  action", style="green")
    plans = [checked.plans[c.name] for c in calls if checked.kind_of(c.name) == "plan"]
    for plan in plans:
        seen = plan.name in shown
        label.append(f"  {plan.name}: " if len(plans) > 1 else "  ", style="dim")
        label.append("shown above" if seen else f"line {plan.name_span.line}", style="dim")
    branch = tree.add(label)
    for vf in values:
        branch.add(Text(f"value = {value_formula(vf)}   ({vf.count:,} visits)", style="bold blue"))
    for plan in plans:
        if plan.name not in shown:
            _expand(branch, plan, checked, shown, notes)


def value(v) -> str:
    if v is UNBOUND:
        return "_"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, (int, str)):
        return repr(v) if isinstance(v, str) else str(v)
    return type(v).__name__


def action(a: Action) -> str:
    """``heat-low(13.75, 10)``: arguments to four significant digits, without float noise."""
    return f"{a.name}({', '.join(value(v) for v in a.args)})"


TRACE_LEGEND = ("each line: the cycle, then the calling stack from the top plan down to the action; "
                "Plan(?x=1)[k/n] took option k of the n at Plan's choice point; "
                "{a b} lists the options that applied, {a=0.52 b=0.31} their learned values")


def stack_line(decision: Decision, values: dict | None = None) -> Text:
    """One cycle's calling stack on one line: Drive › Avoid-trouble-ahead[2/4]{...} › ... › cruise().

    ``values`` (id of choosing frame -> [(candidate, value)]) gives each option's value;
    without them the options that applied are listed.
    """
    text = Text(f"{decision.cycle:>6} ", style="dim")
    if decision.action is None:
        return text.append(f"no action ({decision.value})", style="italic")
    for entry in decision.stack:
        if isinstance(entry, Action):
            text.append(action(entry), style="bold green")
        else:
            text.append(entry.name, style="cyan")
            if entry.args:
                named = zip(entry.plan.params, entry.args)
                text.append("(" + ", ".join(f"{name}={value(a)}" for name, a in named) + ")")
            if entry.choice is not None:
                text.append(f"[{entry.choice.site.index + 1}/{len(entry.plan.point.options)}]", style="yellow")
                if values and id(entry) in values:
                    shown = " ".join(f"{c.site.callee}={v:.3g}" for c, v in values[id(entry)])
                else:
                    shown = " ".join(c.site.callee or "statement" for c in entry.candidates)
                if shown:
                    text.append(f"{{{shown}}}", style="dim yellow")
            text.append(" › ", style="dim")
    return text


def stack_tree(decision: Decision, values: dict | None = None) -> Tree:
    """The calling stack in full: each frame's bindings, its choice and the candidates (with values)."""
    tree = Tree(Text(f"cycle {decision.cycle}", style="bold"))
    node = tree
    for entry in decision.stack:
        if isinstance(entry, Action):
            node.add(Text(action(entry), style="bold green"))
            break
        node = node.add(_frame_label(entry, (values or {}).get(id(entry))))
    return tree


def _frame_label(frame: Frame, values: list | None) -> Text:
    text = Text(frame.name, style="bold cyan")
    bindings = frame.bindings
    if bindings:
        text.append("  " + "  ".join(f"{k}={value(v)}" for k, v in bindings.items()), style="dim")
    if frame.choice is not None:
        if values:
            names = ", ".join(f"{c.site.callee}={v:.3g}" for c, v in values)
        else:
            names = ", ".join(c.site.callee or "statement" for c in frame.candidates)
        text.append(f"\n  chose {frame.choice.site.callee} among [{names}]", style="yellow")
    return text


def metrics_table(summary: dict[str, float], definitions: dict[str, str], title: str = "behaviour") -> Table:
    """Behaviour metrics with their definitions."""
    table = Table(title=title, title_justify="default")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("definition", style="dim")
    for name, value in summary.items():
        shown = "-" if value is None else f"{value:.3f}" if isinstance(value, float) else f"{value:,}"
        table.add_row(name, shown, definitions.get(name, ""))
    return table


def choice_functions(checked: CheckedProgram, functions: dict) -> list[tuple[str, int, str, object]]:
    """(choice point plan, option index, option name, value function) for every option with a learned value.

    The name is the callee's, with its index (``0:Push-toward``) where two options of the point call the same.
    """
    rows = []
    for plan in checked.plans.values():
        if not plan.means or len(plan.means.options) < 2:
            continue
        callees = [option.name if isinstance(option, n.Call) else "statement" for option in plan.means.options]
        for index, callee in enumerate(callees):
            label = option_label(callee, index)
            name = f"{index}:{callee}" if callees.count(callee) > 1 else callee
            for key, vf in sorted(functions.items()):
                parts = key.split(">")
                if len(parts) >= 2 and parts[-1] == label and parts[-2].split("@")[0] == plan.name:
                    rows.append((plan.name, index, name, vf))
    return rows


def coefficients_table(checked: CheckedProgram, functions: dict, top: int = 0) -> Table:
    """Learned coefficients per choice point and option, with the normalisation statistics.

    Coefficients multiply normalised features ((x - mean) / std), or with ``feature_bins`` the
    indicators of their bins; ``top`` > 0
    keeps each option's largest ones by magnitude. Each option heads its own
    rows, so that the feature names get the width (and wrap rather than being cut).
    """
    what = "feature's bins" if any(vf.bins for vf in functions.values()) else "feature"
    table = Table(title=f"learned values: coefficient of each normalised {what}", title_justify="default")
    table.add_column("choice point › option: feature", overflow="fold", ratio=1)
    for column in ("coefficient", "mean", "std"):
        table.add_column(column, justify="right", no_wrap=True)
    cut = False
    for point, _, option, vf in choice_functions(checked, functions):
        std, terms = vf.std(), vf.terms()
        rows = list(enumerate(vf.weights))
        if top and len(rows) > top:
            rows, cut = [rows[0]] + sorted(rows[1:], key=lambda r: -abs(r[1]))[:top - 1], True
        table.add_row(Text.assemble((point, "bold cyan"), " › ", (option, "yellow")), end_section=False)
        for i, w in rows:
            name, feature = terms[i]
            stats = ("", "") if feature == 0 else (f"{vf.mean[feature]:.3g}", f"{std[feature]:.3g}")
            table.add_row(Text("  " + name), f"{w:+.4f}", *stats)
    if cut:
        table.title += f" (the bias and the {top - 1} largest of each option; icarus show --model lists all)"
    return table


def summary_table(summary: dict) -> Table:
    """Means (± 95% CI) of the profile metrics per study, density and driver."""
    metrics = ("speed_deviation", "following_distance", "lane_changes", "speed_changes", "cutoffs",
               "collisions", "lane_left", "lane_center", "lane_right")
    table = Table(title="summary: mean ± 95% confidence interval across runs", title_justify="default")
    for column in ("study", "density", "driver", "n"):
        table.add_column(column)
    for metric in metrics:
        table.add_column(metric.replace("_", " "), justify="right")
    for study, densities in summary.items():
        for density, drivers in densities.items():
            for driver, cells in drivers.items():
                row = [study, density, driver, str(cells.get("speed_deviation", {}).get("n", ""))]
                for metric in metrics:
                    cell = cells.get(metric)
                    if cell is None:
                        row.append("-")
                    else:
                        ci = f" ±{cell['ci95']:.2g}" if cell.get("ci95") is not None else ""
                        row.append(f"{cell['mean']:.3g}{ci}")
                table.add_row(*row)
    return table


def claims_table(claims) -> Table:
    table = Table(title="the paper's claims", title_justify="default", show_lines=False)
    table.add_column("§")
    table.add_column("claim")
    table.add_column("result")
    table.add_column("evidence", style="dim")
    for c in claims:
        verdict = Text("not measured", style="dim") if c.holds is None else \
            Text("holds", style="bold green") if c.holds else Text("does not hold", style="bold red")
        table.add_row(c.section, c.statement, verdict, c.evidence)
    return table


CHOICES_CAPTION = ("met: the learner's choices at the point, where two or more options applied (in commit mode, its "
                   "rankings); applicable, greedy, exploring: counted at those. An option that applied alone ran and "
                   "learned its value uncounted here.")


def choices_table(report) -> Table:
    """Per choice point and option, the diagnostics' counts: each cell training / final window."""
    from .learning.diagnostics_report import flip_rate, rows_by_point

    training, window = rows_by_point(report, "training"), rows_by_point(report, "window")
    span = ""
    if window:
        first = next(iter(window.values()))[0]
        span = f" / final window (cycles {first.first_cycle:,}-{first.last_cycle:,})"
    table = Table(title=f"choices: training{span}", title_justify="default",
                  caption=CHOICES_CAPTION if training else "no choice points: no plan's :means has two options",
                  caption_justify="default")
    for column in ("choice point", "met", "option", "applicable", "greedy", "exploring"):
        table.add_column(column, justify="left" if column in ("choice point", "option") else "right")
    table.add_column("flips in window", justify="right")
    for point, rows in training.items():
        late = window.get(point, [None] * len(rows))
        rate, evaluations = flip_rate(report, point)
        flips = "-" if rate is None else f"{rate:.0%} of {evaluations} evaluation{'s' * (evaluations != 1)}"
        for index, (row, w) in enumerate(zip(rows, late)):
            def cell(name, row=row, w=w):
                value = f"{getattr(row, name):,}"
                return value + (f" / {getattr(w, name):,}" if w is not None else "")
            style = "yellow" if row.greedy + row.exploring == 0 else None
            first = index == 0
            option = row.option.removeprefix(f"{point}/")  # the key without its choice point: index:callee
            table.add_row(point if first else "", cell("met") if first else "", Text(option, style=style or ""),
                          cell("applicable"), cell("greedy"), cell("exploring"), flips if first else "")
    return table


def against_table(found, name: str) -> Table:
    """The trained policy's reward per cycle over the window beside each fixed policy's (``against.Against``)."""
    table = Table(title=f"{name} against fixed policies, seed {found.seed}", title_justify="default")
    table.add_column("policy")
    table.add_column(f"reward per cycle, last {found.window:,} cycles", justify="right")
    table.add_column("trained minus it", justify="right")
    episodic = found.episodic  # where episodes end, a constant cost per step ties every policy per cycle
    if episodic:
        table.add_column("return per episode", justify="right")
    returned = lambda r: "-" if r is None else f"{r:+.4g}"  # noqa: E731
    table.add_row("trained", f"{found.trained:+.4f}", "", *([returned(found.trained_return)] if episodic else []))
    for policy, reward in found.fixed.items():
        table.add_row(policy, f"{reward:+.4f}", f"{found.trained - reward:+.4f}",
                      *([returned(found.fixed_returns.get(policy))] if episodic else []))
    return table


def learning_curve(report) -> Text:
    """The learning curve in one line: the first and last bins' mean reward and mean |TD error|."""
    curve = report.curve
    if not curve:
        return Text("learning curve: no cycles recorded", style="dim")
    first, last = curve[0], curve[-1]

    def span(row):
        return f"{row.cycle - row.cycles + 1:,}-{row.cycle:,}"

    def number(v, signed=False):
        return "-" if v is None else f"{v:+.3g}" if signed else f"{v:.3g}"

    if len(curve) == 1:
        return Text(f"learning curve, one point (cycles {span(first)}): mean reward {number(first.mean_reward, True)}, "
                    f"mean |TD error| {number(first.mean_abs_td_error)}")
    return Text(f"learning curve, first and last of {len(curve)} points (cycles {span(first)} -> {span(last)}): "
                f"mean reward {number(first.mean_reward, True)} -> {number(last.mean_reward, True)}, "
                f"mean |TD error| {number(first.mean_abs_td_error)} -> {number(last.mean_abs_td_error)}")
