"""``icarus train --against POLICIES``: after training, each fixed policy on the run's own world and seed.

The library drives them (``icarus_lang/against.py``); this adds the option,
its check before training starts, progress, and what is printed.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import click
from rich.markup import escape

from icarus_lang import display

from .app import console, say, tell, warn
from .progress import progress

against_option = click.option(
    "--against", metavar="POLICIES",
    help="After training, drive each of these fixed policies (comma-separated: first, the first applicable option; "
         "random, a uniform pick; prefer-K, option K whenever it applies, K counted from 0 as the choices table counts: prefer-0 is the first) on the same world and seed for as many "
         "cycles, and compare its reward per cycle over the window with the trained policy's.")


def checked(text: str | None, programs=None) -> tuple[str, ...]:
    """The --against policies, checked against the skill's choice points (``programs``; None: only their names,
    as the first thing a command does) before any training; a ConfigError otherwise."""
    if text is None:
        return ()
    from icarus_lang.against import policies_option

    return policies_option(text, None if programs is None else list(programs))


def compare(policies: tuple[str, ...], *, plan, new_world: Callable[[], object], seed: int, reward, cycles: int,
            window: int, trained: float, out, trained_return: float | None = None) -> None:
    """Drive each policy in ``new_world()`` (the trained run's world afresh) and print how the trained one compares.

    ``cycles``: how many the trained run's world ran in this process; ``window``: the last of them compared;
    ``trained_return``: the trained run's mean return per episode over the window, in a world whose episodes end.
    """
    if not policies:
        return
    from icarus_lang.against import Against, fixed_earnings

    fixed, returns = {}, {}
    try:
        with progress(named=True) as shown:  # which policy is driving, at any width
            for policy in policies:
                task = shown.add_task(f"driving {policy}", total=cycles, rate="")
                fixed[policy], returns[policy] = fixed_earnings(
                    plan, new_world(), policy, seed, reward, cycles, window,
                    lambda done, task=task: shown.update(task, completed=done))
    except KeyboardInterrupt:
        tell(f"[yellow]interrupted while driving the fixed policies: the model is saved in {escape(str(out))}[/]")
        sys.exit(130)
    found = Against(trained, fixed, window, seed, trained_return, returns)
    console.print(display.against_table(found, reward.name))
    losses, ties = found.losses(), found.ties()
    wins = [name for name in fixed if name not in losses and name not in ties]
    if losses:
        warn(f"on seed {seed} the trained policy earns less than {_names(losses)}: training did not beat "
             f"{'it' if len(losses) == 1 else 'them'} here. One seed is one sample; icarus experiment compares "
             "over seeds (docs/learning.md, \"Diagnostics\")")
    said = ([f"more than {_names(wins)}"] if wins else []) + (
        [f"exactly as much as {_names(ties)} (a tie, not a win)"] if ties else [])
    if said:
        say(escape(f"on seed {seed} the trained policy earns " + "; ".join(said)))
    per_cycle, per_episode = found.per_cycle(), found.per_episode()
    if any(per_cycle[name] != verdict for name, verdict in per_episode.items()):  # said where it reads otherwise
        by = {v: [name for name, w in per_episode.items() if w == v] for v in ("more", "less", "tie")}
        read = [f"{phrase} {_names(by[v])}" for v, phrase in (("more", "more than"), ("less", "less than"),
                                                              ("tie", "exactly as much as")) if by[v]]
        say(escape(f"per episode ended in the window it returns {'; '.join(read)}"))


def _names(names: list[str]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
